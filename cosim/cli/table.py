"""``hmcvt table``: the fuzzy query table, or the controller as .fis / FCL."""

import argparse
import sys
from pathlib import Path

from cosim.cli.common import UsageError

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt table [--csv] [--format F] [--centroid C] [--out FILE]``."""
    parser = subparsers.add_parser(
        "table",
        help="print the fuzzy query table or write the controller as .fis / FCL",
        description=(
            "Query table of the displacement-ratio-rate controller (rows I = 0..8, "
            "columns E = -5..5, output-universe units 0..10), or its MATLAB .fis / "
            "IEC 61131-7 FCL definition."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--csv", action="store_true", help="CSV instead of an aligned table")
    parser.add_argument(
        "--format",
        choices=("text", "csv", "fis", "fcl"),
        default=None,
        help="output format (default: text, or csv with --csv)",
    )
    parser.add_argument(
        "--centroid",
        choices=("exact", "discrete"),
        default="exact",
        help="exact centroid or MATLAB's 101-point discrete centroid (default: exact)",
    )
    parser.add_argument("--out", default=None, help="write to FILE instead of stdout")


def run(args: argparse.Namespace) -> int:
    """Print the table (or write it to ``--out``)."""
    from fuzzy_ctrl import table_text  # lazy: start-up time

    if args.csv and args.format not in (None, "csv"):
        raise UsageError(f"--csv conflicts with --format {args.format}")
    text = table_text(args.format or ("csv" if args.csv else "text"), centroid=args.centroid)
    if args.out is None:
        sys.stdout.write(text)
    else:
        from hmcvt_ports.files import replace_atomically  # lazy: start-up time

        replace_atomically(Path(args.out), lambda path: path.write_text(text, encoding="utf-8"))
    return 0
