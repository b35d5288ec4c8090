"""``hmcvt identify``: the model sigma_cmd -> speed ratio from step tests (paper 3.2)."""

import argparse
from pathlib import Path

from cosim.cli.common import UsageError, add_fmu_dir, add_set, overrides

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt identify [--bench held|free] ... | --data FILE ...``."""
    parser = subparsers.add_parser(
        "identify",
        help="identify the model sigma_cmd -> speed ratio from step tests (paper section 3.2)",
        description=(
            "The paper's five identification steps: step tests of the plant FMU on a "
            "simulated bench (two estimation steps, one held-out validation step), or a "
            "user's CSV files with --data; pre-treatment, structure selection, estimation, "
            "checking. Prints the paper structure K / (a3 s^3 + a2 s^2 + a1 s + 1) next to "
            "eq. 9; --out writes the data, the model, a parameter file for "
            "`hmcvt simulate --set-file` and the figure. Procedure: docs/identify.md."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.identify import BenchConditions  # lazy: start-up time

    defaults = BenchConditions()
    parser.add_argument(
        "--bench",
        choices=("held", "free"),
        default=None,
        help=f"engine held at its governed speed by the bench, or free on its governor "
        f"(default: {defaults.engine})",
    )
    parser.add_argument(
        "--pedal",
        type=float,
        default=None,
        help=f"constant pedal opening on the bench, within [0, 1] (default: {defaults.pedal:g})",
    )
    add_fmu_dir(parser)
    add_set(parser)
    parser.add_argument(
        "--data",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a step test as CSV with a header line (repeatable); the last one is held out "
        "for validation unless --validation is given",
    )
    parser.add_argument(
        "--validation",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a held-out validation CSV file (repeatable; then every --data file estimates)",
    )
    parser.add_argument("--time", default=None, metavar="COL", help="time column [s] of --data")
    parser.add_argument("--input", default=None, metavar="COL", help="input column of --data")
    parser.add_argument("--output", default=None, metavar="COL", help="output column of --data")
    parser.add_argument(
        "--resample",
        type=float,
        default=None,
        metavar="S",
        help="resample --data to this interval [s] (default: only if the files are not on "
        "one uniform grid, then to the largest mean interval)",
    )
    parser.add_argument(
        "--lowpass",
        type=float,
        default=None,
        metavar="HZ",
        help="zero-phase low-pass of --data input and output [Hz] (default: none)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="write data, model, parameter file, figure here"
    )
    parser.add_argument("--json", action="store_true", help="print a JSON object instead")


def run(args: argparse.Namespace) -> int:
    """Check the options, identify on the bench or from ``--data``; print the report."""
    from cosim.identify import BenchConditions, identify_report  # lazy: start-up time

    columns = {"--time": args.time, "--input": args.input, "--output": args.output}
    bench = {
        "--bench": args.bench,
        "--pedal": args.pedal,
        "--fmu-dir": args.fmu_dir,
        "--set": args.set or None,
        "--set-file": args.set_file,
    }
    data = {"--validation": args.validation or None, "--resample": args.resample}
    data |= {"--lowpass": args.lowpass, **columns}
    clash = [option for option, v in (bench if args.data else data).items() if v is not None]
    if clash:
        what = "is a bench option, not one of --data" if args.data else "needs --data FILE"
        raise UsageError(f"{clash[0]} {what}")
    missing = [option for option, v in columns.items() if v is None]
    if args.data and missing:
        raise UsageError(f"--data needs the column names {', '.join(missing)}")
    print(
        identify_report(
            conditions=BenchConditions.from_options(engine=args.bench, pedal=args.pedal),
            fmu_dir=args.fmu_dir,
            overrides=overrides(args),
            data=args.data,
            validation=args.validation,
            columns=(args.time, args.input, args.output),
            resample_s=args.resample,
            lowpass_hz=args.lowpass,
            out_dir=args.out,
            as_json=args.json,
        )
    )
    return 0
