"""``hmcvt build-fmus``: build the three FMUs, FMI 2.0 and/or 3.0."""

import argparse
from pathlib import Path

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt build-fmus [--fmi {2,3} ...] [--out DIR] [--update-reference]``."""
    parser = subparsers.add_parser(
        "build-fmus",
        help="build HmcvtPlant, FuzzyStartController and PedalSource FMUs",
        description=(
            "Build the three co-simulation FMUs: FMI 2.0 with pythonfmu (default) into "
            "--out, FMI 3.0 with pythonfmu3 into --out/fmi3/, from the same declarations "
            "(docs/fmus.md)."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fmi",
        type=int,
        nargs="+",
        choices=(2, 3),
        default=[2],
        help="FMI versions, e.g. --fmi 2 3 for both (default: 2)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("fmus"),
        help="output folder: FMI 2.0 FMUs in it, FMI 3.0 in its fmi3/ (default: fmus/)",
    )
    parser.add_argument(
        "--update-reference",
        action="store_true",
        help="regenerate fmus/reference/<Model>/ from a fresh build (review the diff)",
    )


def run(args: argparse.Namespace) -> int:
    """Build the FMUs of each ``--fmi`` version; print each one's path."""
    from cosim.study.reference import write_closed_loop_reference  # lazy: start-up time
    from fmus.build import build_all  # lazy: start-up time
    from fmus.models import version_folder  # lazy: start-up time

    for k, fmi in enumerate(sorted(set(args.fmi))):
        folder = version_folder(args.out, fmi)
        update = args.update_reference and k == 0
        built = build_all(folder, update_reference=update, fmi=fmi)
        if update:  # the FMUs' own references first (build_all), then the closed loop's
            write_closed_loop_reference(built)
        for name, path in built.items():
            print(f"{name} (FMI {fmi}.0): {path}")
    return 0
