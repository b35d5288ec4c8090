"""``hmcvt sensitivity``: Sobol or Morris indices of the start's metrics (SALib, Dask)."""

import argparse
import sys
from pathlib import Path

from cosim.cli.common import DONE, RUN_FAILED, UsageError, add_execution, add_param, progress_bar

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt sensitivity --param NAME=LO:HI ... --samples N [--method M] ...``."""
    parser = subparsers.add_parser(
        "sensitivity",
        help="global sensitivity (Sobol, Morris) of start time, engine speed drop, peak jerk",
        description=(
            "Draw runs over the parameter ranges with SALib, co-simulate them on a Dask "
            "cluster as `hmcvt sweep` does, and print the Sobol first- and total-order "
            "indices (or Morris mu* and sigma) of the start time, the engine speed drop "
            "and the peak jerk. docs/sweep.md."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.batch.sensitivity import SENSITIVITY_METHODS  # lazy: start-up time

    add_param(
        parser,
        "a parameter to analyse (SI units) or the pedal: NAME=LO:HI uniform, NAME=A,B,.. "
        "a uniform choice, NAME=V fixed; repeatable",
    )
    parser.add_argument(
        "--pedal", type=float, default=None, metavar="P", help="fixed pedal opening (default 0.5)"
    )
    parser.add_argument(
        "--samples",
        type=int,
        required=True,
        metavar="N",
        help="sobol: base samples N, a power of 2 (N (D + 2) runs); morris: trajectories "
        "(N (D + 1) runs)",
    )
    parser.add_argument(
        "--method", choices=SENSITIVITY_METHODS, default="sobol", help="default: sobol"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    parser.add_argument("--json", action="store_true", help="print the indices as JSON")
    parser.add_argument("--plot", type=Path, default=None, help="write the bar chart (PNG)")
    parser.add_argument(
        "--out", type=Path, default=None, help="keep the runs' table (.csv or .parquet)"
    )
    add_execution(parser)


def run(args: argparse.Namespace) -> int:
    """Run the analysis; print the indices (and each note to stderr)."""
    from cosim.batch.options import BatchOptions  # lazy: start-up time
    from cosim.batch.report import sensitivity_report  # lazy: start-up time
    from cosim.batch.scenarios import PEDAL  # lazy: start-up time
    from cosim.batch.sweep import Dimension, parse_param  # lazy: start-up time
    from cosim.study.settings import StudySettings  # lazy: start-up time

    dimensions = [parse_param(item) for item in args.param]
    if args.pedal is not None:
        if any(d.name == PEDAL for d in dimensions):
            raise UsageError("give the pedal once: --pedal or --param pedal=...")
        dimensions.insert(0, Dimension(PEDAL, (args.pedal,)))
    options = BatchOptions(
        fmu_dir=args.fmu_dir,
        out=args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=progress_bar(args),
    )
    text, notes = sensitivity_report(
        dimensions,
        samples=args.samples,
        method=args.method,
        seed=args.seed,
        settings=StudySettings.coupled(
            stop_time_s=args.stop_time, step_size_s=args.step, until=args.until
        ),
        options=options,
        as_json=args.json,
        plot=args.plot,
    )
    print(text)
    for note in notes:
        print(f"hmcvt sensitivity: {note}", file=sys.stderr)
    return RUN_FAILED if notes else DONE
