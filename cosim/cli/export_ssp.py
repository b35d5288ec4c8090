"""``hmcvt export-ssp``: the study's system as an SSP 1.0 archive."""

import argparse
from pathlib import Path

from cosim.cli.common import add_experiment, add_fmi, add_fmu_dir, add_set, add_strategy, overrides

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt export-ssp --out FILE.ssp [--pedal P] ...``."""
    parser = subparsers.add_parser(
        "export-ssp",
        help="write the study's system as an SSP 1.0 archive (.ssd + FMUs)",
        description=(
            "Write SystemStructure.ssd and the three FMUs (under resources/) as one .ssp "
            "archive that libcosim, FMPy and other SSP tools open."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.study.settings import EXPORT_PEDAL  # lazy: start-up time

    parser.add_argument("--out", type=Path, required=True, help="the .ssp file to write")
    parser.add_argument(
        "--pedal",
        type=float,
        default=EXPORT_PEDAL,
        help=f"pedal opening within [0, 1] (default: {EXPORT_PEDAL:g})",
    )
    add_fmu_dir(parser)
    add_fmi(parser)
    add_experiment(parser, coupled=True)
    add_set(parser)
    add_strategy(parser)


def run(args: argparse.Namespace) -> int:
    """Write the archive; print its path."""
    from cosim.study.export import export_study_ssp  # lazy: start-up time
    from cosim.study.settings import StudySettings  # lazy: start-up time

    settings = StudySettings.coupled(
        stop_time_s=args.stop_time, step_size_s=args.step, fmi_version=args.fmi
    )
    path = export_study_ssp(
        args.out,
        pedal=args.pedal,
        fmu_dir=args.fmu_dir,
        settings=settings,
        overrides=overrides(args),
    )
    print(path)
    return 0
