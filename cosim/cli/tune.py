"""``hmcvt tune``: multi-objective tuning of a start controller (optuna NSGA-II on Dask)."""

import argparse
import json
import sys
from pathlib import Path

from cosim.cli.common import DONE, RUN_FAILED, add_cluster, add_fmu_dir

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt tune --strategy S --trials N --out DIR [...]``."""
    parser = subparsers.add_parser(
        "tune",
        help="tune a controller strategy on a scenario set: Pareto front and a compromise",
        description=(
            "Search a strategy's tunable parameters (within the bounds kept with it) with "
            "optuna's NSGA-II: each trial runs every case of the scenario set on a Dask "
            "cluster as `hmcvt sweep` does (the coupling step, each run ending when its start "
            "completes, within 60 s); objectives start-time error against the target, its "
            "spread over the loads, worst engine speed drop and worst peak jerk; every case "
            "must complete without a stall. The study is kept in DIR/study.journal: run again "
            "with a larger --trials to go on. docs/tune.md."
        ),
        options=_options,
    )
    parser.set_defaults(handler=run)


def _options(parser: argparse.ArgumentParser) -> None:
    from fuzzy_ctrl.strategies import STRATEGIES  # lazy: start-up time

    parser.add_argument("--strategy", choices=[s.name for s in STRATEGIES], required=True)
    parser.add_argument(
        "--trials", type=int, required=True, metavar="N", help="trials in the study in all"
    )
    parser.add_argument(
        "--out", type=Path, required=True, metavar="DIR", help="folder of the study and results"
    )
    parser.add_argument(
        "--cases",
        type=Path,
        default=None,
        metavar="FILE",
        help="TOML scenario set: pedal, drawbar, mass (factors), target, stop_time, "
        "population, seed (default: 27 cases, the paper's target)",
    )
    parser.add_argument(
        "--population", type=int, default=None, metavar="N", help="NSGA-II population (16)"
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the sampler (0)")
    parser.add_argument(
        "--max-start-error",
        type=float,
        default=None,
        metavar="E",
        help="choose the compromise among the front's trials whose start-time error is at most "
        "E (relative RMS; default 0.05), when there are any",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    add_cluster(parser)
    parser.add_argument("--no-progress", action="store_true", help="no line per generation")
    add_fmu_dir(parser)


def run(args: argparse.Namespace) -> int:
    """Tune; print the chosen compromise (or JSON); exit 1 without a feasible trial."""
    from cosim.batch.options import BatchOptions  # lazy: start-up time
    from cosim.batch.tune import TuneSpec, load_cases, run_tuning  # lazy: start-up time
    from cosim.batch.tune_report import OBJECTIVES  # lazy: start-up time

    fields = load_cases(args.cases) if args.cases is not None else {}
    given = {
        "population": args.population,
        "seed": args.seed,
        "max_start_error": args.max_start_error,
    }
    fields |= {k: v for k, v in given.items() if v is not None}
    spec = TuneSpec(args.strategy, **fields)
    options = BatchOptions(fmu_dir=args.fmu_dir, workers=args.workers, scheduler=args.scheduler)

    def line(text: str) -> None:
        print(f"hmcvt tune: {text}", file=sys.stderr, flush=True)

    result = run_tuning(
        spec, args.trials, args.out, options, progress=None if args.no_progress else line
    )
    chosen = result.chosen
    parameter_file = result.files.get("parameter_file")
    if args.json:
        print(
            json.dumps(
                {
                    "schema_version": 1,
                    "strategy": spec.strategy,
                    "pareto": result.pareto,
                    "chosen": chosen,
                    "parameter_file": None
                    if parameter_file is None
                    else str(parameter_file.resolve()),
                    "trials": len(result.trials),
                    "seconds": result.seconds,
                },
                indent=2,
            )
        )
    elif chosen is not None:
        print(f"{len(result.trials)} trials, {len(result.pareto)} on the feasible Pareto front")
        print(f"chosen: trial {chosen['trial']}")
        for name, value in chosen["parameters"].items():
            print(f"  {name} = {value:.6g}")
        for name in OBJECTIVES:
            print(f"  {name}: {chosen['objectives'][name]:.4g}")
        print(f"parameter file (--set-file): {parameter_file}")
    if chosen is None:
        errors = dict.fromkeys(e for t in result.trials for e in t["errors"])
        for error in list(errors)[:5]:  # runs that failed, not just starts that did not complete
            print(f"hmcvt tune: a case failed: {error}", file=sys.stderr)
        print(
            f"hmcvt tune: no trial completed every case without a stall ({len(result.trials)} "
            "trials); widen the search or raise --trials",
            file=sys.stderr,
        )
        return RUN_FAILED
    return DONE
