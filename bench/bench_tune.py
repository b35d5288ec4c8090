"""Benchmark: a tuning trial against a sweep of its cases, on the same 2-worker cluster."""

import tempfile
import time
from pathlib import Path

from _report import Aim, Context, Section, table
from _timing import BenchError

__all__ = ["TITLE", "run"]

TITLE = "Controller tuning on Dask (`bench/bench_tune.py`)"

POPULATION = 4
"""NSGA-II population of the timed tuning: trials per generation (one batch)."""
GENERATIONS = 2
"""Generations of the timed tuning."""
AIM_TRIALS, AIM_MINUTES = 300, 15.0
"""Issue 22: 300 trials over the default 27 cases in under 15 minutes on 2 workers."""


def _sweep_s(spec, options) -> float:
    """Wall of one trial's runs as a plain batch: the defaults on every case of `spec`."""
    from cosim.batch.runner import run_scenarios
    from cosim.batch.scenarios import PEDAL, check_scenarios
    from cosim.study.strategies import strategy_override

    law = strategy_override(spec.strategy)
    points = [{PEDAL: c.pedal, **c.overrides(), **law} for c in spec.cases]
    began = time.perf_counter()
    table_, _ = run_scenarios(
        check_scenarios(points), spec.settings, names=list(points[0]), options=options
    )
    if (table_["error"] != "").any():
        raise BenchError(f"a case failed: {sorted(set(table_['error']) - {''})}")
    return time.perf_counter() - began


def _tuning_s(spec, options) -> float:
    """Wall of a fresh tuning of POPULATION x GENERATIONS trials."""
    from cosim.batch.tune import run_tuning

    with tempfile.TemporaryDirectory(prefix="bench_tune_") as out:
        began = time.perf_counter()
        result = run_tuning(spec, POPULATION * GENERATIONS, Path(out), options)
        wall = time.perf_counter() - began
    if len(result.trials) != POPULATION * GENERATIONS:
        raise BenchError(f"the tuning finished {len(result.trials)} trials")
    return wall


def run(ctx: Context) -> Section:
    """Time a small fuzzy tuning and the plain batch of its cases, interleaved."""
    from cosim.batch.cluster import local_cluster
    from cosim.batch.options import BatchOptions
    from cosim.batch.tune import TuneCase, TuneSpec

    spec = TuneSpec("fuzzy", population=POPULATION)
    trials = POPULATION * GENERATIONS
    cluster = local_cluster(2)
    try:
        options = BatchOptions(fmu_dir=ctx.fmu_dir, scheduler=cluster.scheduler_address)
        _sweep_s(TuneSpec("fuzzy", cases=(TuneCase(0.75),)), options)  # warm up the workers
        sweeps = [_sweep_s(spec, options)]
        tuning = _tuning_s(spec, options)
        sweeps.append(_sweep_s(spec, options))
    finally:
        cluster.close()
    sweep = min(sweeps)
    per_trial = tuning / trials
    projected_min = AIM_TRIALS * per_trial / 60.0
    figures = {
        "tuning trial / batch of its cases": per_trial / sweep,
        f"{AIM_TRIALS} trials, projected [min]": projected_min,
    }
    cases = len(spec.cases)
    body = f"""
A fresh `hmcvt tune --strategy fuzzy` of {trials} trials (NSGA-II, population
{POPULATION}, {GENERATIONS} generations) over the default {cases} cases, each run at the
coupling step until its start completes within 60 s, on a local cluster of 2 workers; against
the plain batch of the same {cases} runs with the defaults (`run_scenarios`, the engine
both use) on that cluster, before and after the tuning (the faster kept).

{
        table(
            ["run", "wall", "per trial"],
            [
                [f"the tuning, {trials} trials", f"{tuning:.1f} s", f"{per_trial:.2f} s"],
                [f"the batch of {cases} cases", f"{sweep:.1f} s", f"{sweep:.2f} s"],
            ],
        )
    }

A trial costs {per_trial / sweep:.2f} times the batch of its cases with the defaults: the
trials' other parameters give slower starts, which run longer (up to the 60 s limit), and
optuna asks and tells once per generation. At that rate {AIM_TRIALS} trials take
{projected_min:.0f} min.

Aim (issue 22): {AIM_TRIALS} trials in under {AIM_MINUTES:g} min on 2 workers; projected
{projected_min:.0f} min ({"met" if projected_min < AIM_MINUTES else "missed"}: each case is one
FMU co-simulation; the lanes engine of issue 21 is the planned remedy).
"""
    aim = Aim(
        f"{AIM_TRIALS} tuning trials over {cases} cases < {AIM_MINUTES:g} min on 2 workers",
        f"{projected_min:.0f} min (projected)",
        projected_min < AIM_MINUTES,
    )
    return Section(TITLE, body, figures, (aim,))
