"""``hmcvt sweep``: a batch study (grid or Monte Carlo) of starts on a Dask cluster."""

import argparse
import sys
from pathlib import Path

from cosim.cli.common import DONE, RUN_FAILED, add_execution, add_param, progress_bar

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt sweep [STUDY] [--pedal P ...] [--strategy S ...] [--param ...] ...``."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a batch study (grid or Monte Carlo) of starts on a Dask cluster",
        description=(
            "Co-simulate one start per scenario (every combination of the listed values, "
            "each with --samples draws of the ranges) on dask.distributed and write one "
            "row per scenario (parameters, the metrics of `hmcvt simulate --json`, wall "
            "time, error) to --out as it finishes. docs/sweep.md."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.batch.sweep import METHODS  # lazy: start-up time
    from cosim.study.strategies import STRATEGY_PARAMETER, strategies  # lazy: start-up time

    parser.add_argument(
        "study", nargs="?", type=Path, default=None, help="TOML study file (options win)"
    )
    parser.add_argument(
        "--pedal", type=float, nargs="+", default=None, metavar="P", help="pedal openings"
    )
    parser.add_argument(
        "--strategy",
        nargs="+",
        choices=strategies(),
        default=None,
        help=f"controller strategies to compare (the dimension {STRATEGY_PARAMETER})",
    )
    add_param(
        parser,
        "vary an FMU parameter (SI units) or the pedal: NAME=LO:HI:N grid, NAME=A,B,.. "
        "values, NAME=LO:HI range to sample, NAME=V fixed; repeatable",
    )
    parser.add_argument(
        "--samples", type=int, default=None, metavar="N", help="Monte Carlo draws of the ranges"
    )
    parser.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help="draws: independent (random) or a Latin hypercube (lhs, the default)",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the draws (default 0)")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/sweep.csv"),
        help="result file, .csv or .parquet (default: results/sweep.csv)",
    )
    parser.add_argument(
        "--allow-failures",
        action="store_true",
        help="exit with status 0 even if scenarios failed (their rows hold the error)",
    )
    add_execution(parser)


def run(args: argparse.Namespace) -> int:
    """Run the sweep; print its summary (and each failed scenario to stderr)."""
    from cosim.batch.options import BatchOptions  # lazy: start-up time
    from cosim.batch.report import sweep_report  # lazy: start-up time
    from cosim.batch.sweep import SweepSpec  # lazy: start-up time

    spec = SweepSpec.from_options(
        args.study,
        pedals=args.pedal,
        strategies=args.strategy,
        params=args.param,
        samples=args.samples,
        method=args.method,
        seed=args.seed,
        stop_time_s=args.stop_time,
        step_size_s=args.step,
        until=args.until,
    )
    options = BatchOptions(
        fmu_dir=args.fmu_dir,
        out=args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=progress_bar(args),
    )
    summary, failures = sweep_report(spec, options)
    for line in failures:
        print(f"hmcvt sweep: {line}", file=sys.stderr)
    print(summary)
    return RUN_FAILED if failures and not args.allow_failures else DONE
