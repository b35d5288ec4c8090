"""``hmcvt compare``: fuzzy vs ramp vs PI over drawbar pull, vehicle mass and pedal."""

import argparse
from pathlib import Path

from cosim.cli.common import UsageError, add_experiment, add_fmu_dir, add_until, progress

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt compare``: fuzzy vs ramp vs PI over drawbar pull, mass and pedal."""
    parser = subparsers.add_parser(
        "compare",
        help="compare the controller strategies over drawbar pull, vehicle mass, pedal",
        description=(
            "Run every strategy on every case (drawbar pull and vehicle mass relative to the "
            "defaults, pedal opening) through the FMUs; write compare.json and compare.png "
            "into --out and print the summary (docs/controller.md)."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from cosim.study.compare import DRAWBAR_FACTORS, MASS_FACTORS  # lazy: start-up time
    from cosim.study.settings import PAPER_PEDALS  # lazy: start-up time
    from cosim.study.strategies import strategies  # lazy: start-up time

    parser.add_argument("--out", type=Path, default=Path("results/compare"))
    add_fmu_dir(parser)
    parser.add_argument("--strategy", nargs="+", choices=strategies(), default=None)
    parser.add_argument(
        "--drawbar",
        type=float,
        nargs="+",
        default=list(DRAWBAR_FACTORS),
        help="drawbar pull factors [1] (default: %(default)s)",
    )
    parser.add_argument(
        "--mass",
        type=float,
        nargs="+",
        default=list(MASS_FACTORS),
        help="vehicle mass factors [1] (default: %(default)s)",
    )
    parser.add_argument(
        "--pedal",
        type=float,
        nargs="+",
        default=list(PAPER_PEDALS),
        help="pedal openings (default: %(default)s)",
    )
    add_experiment(parser, coupled=True)
    add_until(parser, settled=True)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--no-plots", action="store_true", help="skip compare.png")


def run(args: argparse.Namespace) -> int:
    """Check the factors, run the comparison; print its summary."""
    from cosim.study.compare import comparison_report  # lazy: start-up time
    from cosim.study.settings import StudySettings  # lazy: start-up time

    for name, values in (("--drawbar", args.drawbar), ("--mass", args.mass)):
        bad = [v for v in values if not (v > 0 and v < 100)]
        if bad:
            raise UsageError(f"{name} factors must be within (0, 100), got {bad}")
    settings = StudySettings.settled(
        stop_time_s=args.stop_time, step_size_s=args.step, until=args.until
    )
    print(
        comparison_report(
            out_dir=args.out,
            fmu_dir=args.fmu_dir,
            strategy_names=args.strategy,
            drawbar_factors=args.drawbar,
            mass_factors=args.mass,
            pedals=args.pedal,
            settings=settings,
            plots=not args.no_plots,
            as_json=args.json,
            progress=progress,
        )
    )
    return 0
