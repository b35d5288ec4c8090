"""``hmcvt simulate``: the paper's start-up study, or an SSP archive, with our master."""

import argparse
from pathlib import Path

from cosim.cli.common import (
    UsageError,
    add_experiment,
    add_fmi,
    add_fmu_dir,
    add_set,
    add_strategy,
    add_until,
    overrides,
    progress,
)

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt simulate [--pedal P ...] [--out DIR] [--json] ...``."""
    parser = subparsers.add_parser(
        "simulate",
        help="run the paper's start-up study (pedal 25/50/75 %%) and compare with the paper",
        description=(
            "Co-simulate the start at each pedal opening (PedalSource -> "
            "FuzzyStartController -> HmcvtPlant), write CSV time series and figures "
            "into --out and print start time, engine speed drop and start-quality "
            "metrics next to the paper's values. Definitions: docs/cosim.md."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.engine.master import ALGORITHMS  # lazy: start-up time
    from cosim.study.settings import PAPER_PEDALS, StudySettings  # lazy: start-up time

    parser.add_argument(
        "--pedal",
        type=float,
        nargs="+",
        default=None,
        metavar="P",
        help="pedal openings within [0, 1] (default: the paper's "
        f"{' '.join(f'{p:g}' for p in PAPER_PEDALS)})",
    )
    parser.add_argument(
        "--ssp",
        type=Path,
        default=None,
        help="run this .ssp archive (or .ssd) with our master instead of the study",
    )
    parser.add_argument(
        "--pedal-trace",
        type=Path,
        default=None,
        metavar="FILE.csv",
        help="play this recorded pedal (CSV: header time,pedal; time [s], opening within [0, 1]; "
        "docs/cosim.md) instead of the study's step",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results"), help="results folder (default: results/)"
    )
    add_fmu_dir(parser)
    add_fmi(parser)
    parser.add_argument("--json", action="store_true", help="print a JSON list instead")
    add_experiment(parser)
    add_until(parser)
    add_set(parser)
    add_strategy(parser)
    parser.add_argument(
        "--algorithm",
        choices=ALGORITHMS,
        default=None,
        help=f"master algorithm (default: {StudySettings.algorithm})",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")


def run(args: argparse.Namespace) -> int:
    """Run the study (or ``--ssp``'s archive) and print its report."""
    if args.ssp is not None:
        return _simulate_ssp(args)
    from cosim.study.report import study_report  # lazy: start-up time
    from cosim.study.settings import StudySettings  # lazy: start-up time

    settings = StudySettings.from_options(
        stop_time_s=args.stop_time,
        step_size_s=args.step,
        algorithm=args.algorithm,
        fmi_version=args.fmi,
        until=args.until,
        pedal_trace=args.pedal_trace,
    )
    print(
        study_report(
            args.pedal,
            out_dir=args.out,
            fmu_dir=args.fmu_dir,
            settings=settings,
            plots=not args.no_plots,
            as_json=args.json,
            overrides=overrides(args),
            progress=progress if args.pedal is None or len(args.pedal) > 1 else None,
        )
    )
    return 0


def _simulate_ssp(args: argparse.Namespace) -> int:
    """``hmcvt simulate --ssp FILE``: an archive with our master (``report_archive``)."""
    from cosim.study.report import report_archive  # lazy: start-up time

    refused = {"--pedal": args.pedal is not None, "--set": bool(args.set)}
    refused["--set-file"] = args.set_file is not None
    refused["--strategy"] = args.strategy is not None
    refused["--fmu-dir"] = args.fmu_dir is not None
    refused["--fmi"] = args.fmi is not None
    refused["--until"] = args.until is not None
    refused["--pedal-trace"] = args.pedal_trace is not None
    for option, given in refused.items():
        if given:
            raise UsageError(f"{option} and --ssp exclude each other (the archive fixes it)")
    print(
        report_archive(
            args.ssp,
            args.out,
            stop_time_s=args.stop_time,
            step_size_s=args.step,
            algorithm=args.algorithm,
            plots=not args.no_plots,
            as_json=args.json,
        )
    )
    return 0
