"""``hmcvt export-pedal-fmu``: a PedalSource FMU that plays a recorded pedal trace."""

import argparse
from pathlib import Path

from cosim.cli.common import add_fmi, add_fmu_dir

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt export-pedal-fmu --trace FILE.csv --out FILE.fmu [--fmi 2|3]``."""
    parser = subparsers.add_parser(
        "export-pedal-fmu",
        help="write a PedalSource FMU that plays a recorded pedal trace (CSV)",
        description=(
            "Write a copy of the study's PedalSource FMU that carries the trace as "
            "resources/pedal_trace.csv and starts with profile = 4 (trace), so any FMI host "
            "(fmusim, FMPy, libcosim, ...) plays it. The CSV: a header naming the columns "
            "time and pedal, then time [s] and opening within [0, 1] per row, times strictly "
            "increasing (docs/fmus.md)."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from hmcvt_plant.trace import TRACE_COLUMNS  # lazy: start-up time

    parser.add_argument(
        "--trace",
        type=Path,
        required=True,
        metavar="FILE.csv",
        help=f"the recorded pedal trace: a CSV whose header names {' and '.join(TRACE_COLUMNS)}",
    )
    parser.add_argument("--out", type=Path, required=True, help="the .fmu file to write")
    add_fmu_dir(parser)
    add_fmi(parser)


def run(args: argparse.Namespace) -> int:
    """Write the pedal FMU; print its path."""
    from cosim.study.export import export_pedal_fmu  # lazy: start-up time

    print(export_pedal_fmu(args.trace, args.out, fmu_dir=args.fmu_dir, fmi=args.fmi))
    return 0
