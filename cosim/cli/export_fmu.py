"""``hmcvt export-fmu``: the study's closed loop as one FMI 2.0 FMU (FMU Container)."""

import argparse
from pathlib import Path

from cosim.cli.common import add_experiment, add_set, add_strategy, overrides

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt export-fmu --out FILE.fmu [--pedal P] ...``."""
    parser = subparsers.add_parser(
        "export-fmu",
        help="write the study's closed loop as one FMI 2.0 FMU (FMU Container)",
        description=(
            "Write PedalSource -> FuzzyStartController -> HmcvtPlant as one FMI 2.0 "
            "co-simulation FMU (fmu-manipulation-toolbox's FMU Container, sequential at the "
            "macro step) for third-party simulators; needs hmcvt-cosim[export] "
            "(docs/fmus.md)."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.study.settings import EXPORT_PEDAL  # lazy: start-up time

    parser.add_argument("--out", type=Path, required=True, help="the .fmu file to write")
    parser.add_argument(
        "--pedal",
        type=float,
        default=None,
        help=f"start value of pedal_opening within [0, 1] (default: {EXPORT_PEDAL:g})",
    )
    parser.add_argument(
        "--fmu-dir",
        type=Path,
        default=None,
        help="folder with the three FMI 2.0 FMUs (default: fmus/ if it holds them, else built "
        "once into the user cache)",
    )
    add_experiment(parser, coupled=True)
    add_set(parser)
    add_strategy(parser)


def run(args: argparse.Namespace) -> int:
    """Write the container FMU; print its path."""
    from cosim.study.export import export_study_fmu  # lazy: start-up time
    from cosim.study.settings import StudySettings  # lazy: start-up time

    settings = StudySettings.coupled(stop_time_s=args.stop_time, step_size_s=args.step)
    path = export_study_fmu(
        args.out,
        pedal=args.pedal,
        fmu_dir=args.fmu_dir,
        settings=settings,
        overrides=overrides(args),
    )
    print(path)
    return 0
