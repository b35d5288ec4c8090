"""``hmcvt compare``: fuzzy vs ramp vs PI over drawbar pull, vehicle mass and pedal."""

import argparse
import json
import sys
from pathlib import Path

from cosim.cli.common import (
    DONE,
    RUN_FAILED,
    UsageError,
    add_cluster,
    add_experiment,
    add_fmu_dir,
    add_until,
    progress,
)

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt compare``: fuzzy vs ramp vs PI over drawbar pull, mass and pedal."""
    parser = subparsers.add_parser(
        "compare",
        help="compare the controller strategies over drawbar pull, vehicle mass, pedal",
        description=(
            "Run every strategy on every case (drawbar pull and vehicle mass relative to the "
            "defaults, pedal opening) through the FMUs; write compare.json and compare.png "
            "into --out and print the summary (docs/controller.md). With --held-out N: run "
            "the strategies' defaults and the --tuned parameter files on N drawn scenarios "
            "(load, mass, pedal steps, ramps and tip-ins, a rising draft) on a Dask cluster; "
            "write held_out.csv and held_out.json (docs/tune.md)."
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
        default=None,
        help=f"drawbar pull factors [1] (default: {list(DRAWBAR_FACTORS)})",
    )
    parser.add_argument(
        "--mass",
        type=float,
        nargs="+",
        default=None,
        help=f"vehicle mass factors [1] (default: {list(MASS_FACTORS)})",
    )
    parser.add_argument(
        "--pedal",
        type=float,
        nargs="+",
        default=None,
        help=f"pedal openings (default: {list(PAPER_PEDALS)})",
    )
    parser.add_argument(
        "--held-out",
        type=int,
        default=None,
        metavar="N",
        help="compare on N drawn held-out scenarios instead of the grid (docs/tune.md)",
    )
    parser.add_argument(
        "--tuned",
        type=Path,
        nargs="+",
        default=[],
        metavar="FILE",
        help="with --held-out: tuned parameter files (hmcvt tune's chosen.txt), run beside "
        "the strategies' defaults",
    )
    parser.add_argument(
        "--seed", type=int, default=1, help="with --held-out: seed of the draw (default: 1)"
    )
    add_cluster(parser)
    add_experiment(parser, coupled=True)
    add_until(parser, settled=True)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--no-plots", action="store_true", help="skip compare.png")


def run(args: argparse.Namespace) -> int:
    """Check the factors, run the comparison; print its summary."""
    from cosim.study.compare import DRAWBAR_FACTORS, MASS_FACTORS  # lazy: start-up time
    from cosim.study.settings import PAPER_PEDALS, StudySettings  # lazy: start-up time

    settings = StudySettings.settled(
        stop_time_s=args.stop_time, step_size_s=args.step, until=args.until
    )
    if args.held_out is not None:
        return _held_out(args, settings)
    given = [name for name in ("tuned", "workers", "scheduler") if getattr(args, name)]
    if given:
        raise UsageError(f"--{given[0]} needs --held-out N")
    grid = {
        "--drawbar": args.drawbar or list(DRAWBAR_FACTORS),
        "--mass": args.mass or list(MASS_FACTORS),
    }
    for name, values in grid.items():
        bad = [v for v in values if not (v > 0 and v < 100)]
        if bad:
            raise UsageError(f"{name} factors must be within (0, 100), got {bad}")
    from cosim.study.compare import comparison_report  # lazy: start-up time

    print(
        comparison_report(
            out_dir=args.out,
            fmu_dir=args.fmu_dir,
            strategy_names=args.strategy,
            drawbar_factors=grid["--drawbar"],
            mass_factors=grid["--mass"],
            pedals=args.pedal or list(PAPER_PEDALS),
            settings=settings,
            plots=not args.no_plots,
            as_json=args.json,
            progress=progress,
        )
    )
    return 0


def _held_out(args: argparse.Namespace, settings: object) -> int:
    """``hmcvt compare --held-out N``: the defaults and the tuned laws on drawn scenarios."""
    # lazy: start-up time
    from cosim.batch.held_out import Law, held_out_report, law_of_file, summary_table
    from cosim.batch.options import BatchOptions  # lazy: start-up time
    from cosim.study.strategies import strategies  # lazy: start-up time

    grid = [name for name in ("drawbar", "mass", "pedal") if getattr(args, name) is not None]
    if grid:
        raise UsageError(f"--{grid[0]} sets the grid; --held-out draws its scenarios")
    laws = [Law(name, name) for name in args.strategy or strategies()]
    laws += [law_of_file(path) for path in args.tuned]
    labels = [law.label for law in laws]
    twice = sorted({x for x in labels if labels.count(x) > 1})
    if twice:
        raise UsageError(f"--tuned: one parameter file per strategy, got two for {twice[0]!r}")
    options = BatchOptions(fmu_dir=args.fmu_dir, workers=args.workers, scheduler=args.scheduler)
    result = held_out_report(
        laws, args.held_out, args.out, seed=args.seed, settings=settings, options=options
    )
    print(json.dumps(result, indent=2) if args.json else summary_table(result["summary"]))
    for error in result["errors"][:5]:
        print(f"hmcvt compare: a run failed: {error}", file=sys.stderr)
    return RUN_FAILED if result["errors"] else DONE
