"""Benchmark: communicating at the coupling step (60 ms) against the study's 5 ms."""

import json
import time

import numpy as np
from _report import Aim, Context, Section, repository_module, table
from _timing import BenchError, command, interleave, median

__all__ = ["TITLE", "run"]

TITLE = "Communication step: 5 ms against the coupling step (`bench/bench_coupling.py`)"

PEDAL = 0.5
SWEEP_SCENARIOS = 1000
"""Scenarios of the large sweep (drawbar pull x vehicle mass, Latin hypercube, 30 s each)."""
AIM_SWEEP_S = 180.0
"""Issue 20: 1000 scenarios on 2 workers in under 3 minutes with the FMU engine."""


def _calls(fmus, settings) -> tuple[int, int, object]:
    """Return (FMI calls, macro steps, metrics) of one start, every call counted."""
    from cosim.engine.instance import FmuInstance
    from cosim.study.runs import run_start

    count = [0]
    original = FmuInstance.call

    def counting(self, t, fn, *args):
        count[0] += 1
        return original(self, t, fn, *args)

    FmuInstance.call = counting
    try:
        result = run_start(fmus, PEDAL, settings)
    finally:
        FmuInstance.call = original
    return count[0], len(result.recording) - 1, result.metrics


def _libcosim_archives(ctx: Context) -> dict[str, object]:
    """Export the study's archive at each step; return step label -> .ssp path."""
    from cosim.study.export import export_study_ssp
    from cosim.study.settings import COUPLING, StudySettings

    return {
        label: export_study_ssp(
            ctx.work_dir / f"study_{label}.ssp",
            pedal=PEDAL,
            fmu_dir=ctx.fmu_dir,
            settings=StudySettings(step_size_s=step),
        )
        for label, step in (("5 ms", 0.005), ("60 ms", COUPLING))
    }


def _sweep(ctx: Context) -> dict[str, float]:
    """Run the large sweep on a local cluster of 2 workers; return its figures."""
    import logging

    from cosim.batch.cluster import local_cluster
    from cosim.batch.options import BatchOptions
    from cosim.batch.sweep import SweepSpec, run_sweep

    spec = SweepSpec.from_options(
        params=["plant.vehicle_drawbar_force=21000:32000", "plant.vehicle_mass=5000:7500"],
        samples=SWEEP_SCENARIOS,
        seed=20,
    )
    logging.getLogger("distributed").setLevel(logging.ERROR)
    with local_cluster(2) as cluster:
        options = BatchOptions(fmu_dir=ctx.fmu_dir, scheduler=cluster.scheduler_address)
        began = time.perf_counter()
        found = run_sweep(spec, options)
        wall = time.perf_counter() - began
    failed = int((found["error"] != "").sum())
    if failed or len(found) != SWEEP_SCENARIOS:
        raise BenchError(f"the sweep has {len(found)} rows, {failed} failed")
    return {
        "wall": wall,
        "per scenario": float(found["wall_time_s"].median()),
        "complete": float(found["start_complete"].sum()),
        "step": float(found["plant_step_size_s"].iloc[0]),
    }


def run(ctx: Context) -> Section:
    """Time one start at both steps in our master and libcosim, the study, a large sweep."""
    from cosim.study.locate import find_fmus
    from cosim.study.settings import COUPLING, PAPER_PEDALS, StudySettings

    fmus = find_fmus(ctx.fmu_dir, 2)
    steps = {"5 ms": StudySettings(), "60 ms": StudySettings(step_size_s=COUPLING)}
    counted = {label: _calls(fmus, s) for label, s in steps.items()}
    metrics = [m.as_dict() for _, _, m in counted.values()]
    same = all(
        (a == b)
        or (isinstance(a, float) and np.isclose(a, b, rtol=1e-9, atol=1e-9, equal_nan=True))
        for a, b in zip(metrics[0].values(), metrics[1].values(), strict=True)
    )
    if not same:
        raise BenchError("the metrics of one start differ between 5 ms and 60 ms")

    from cosim.engine.pool import InstancePool
    from cosim.study.runs import run_start

    libcosim = repository_module("examples/libcosim_ssp.py")
    archives = _libcosim_archives(ctx)
    record = ["plant.engine_speed", "controller.sigma_cmd"]
    with InstancePool() as pool:
        contenders = {
            f"ours {label}": (lambda s=s: run_start(fmus, PEDAL, s, pool=pool))
            for label, s in steps.items()
        }
        contenders |= {
            f"libcosim {label}": (lambda p=p: libcosim.run_ssp(p, record))
            for label, p in archives.items()
        }
        start = median(interleave(contenders, ctx.rounds, warmup=1))

    hmcvt, out = ctx.tool("hmcvt"), ctx.work_dir / "results"
    study = {
        label: command(
            hmcvt, "simulate", "--no-plots", "--fmu-dir", ctx.fmu_dir, "--out", out, "--step", arg
        )
        for label, arg in (("5 ms", "0.005"), ("60 ms", COUPLING))
    }
    study_walls = median(interleave(study, ctx.rounds))
    rows = json.loads((out / "metrics.json").read_text())
    if [r["pedal"] for r in rows] != list(PAPER_PEDALS) or not all(
        r["start_complete"] for r in rows
    ):
        raise BenchError(f"hmcvt simulate did not complete the paper's starts: {rows}")

    sweep = _sweep(ctx)
    figures = {
        "one start, ours: 60 ms / 5 ms": start["ours 60 ms"] / start["ours 5 ms"],
        "one start, libcosim: 60 ms / 5 ms": start["libcosim 60 ms"] / start["libcosim 5 ms"],
        "one start at 60 ms: ours / libcosim": start["ours 60 ms"] / start["libcosim 60 ms"],
        "study at 60 ms / at 5 ms (whole process)": study_walls["60 ms"] / study_walls["5 ms"],
        "1000-scenario sweep on 2 workers [s]": sweep["wall"],
    }
    aims = (
        Aim(
            f"{SWEEP_SCENARIOS} scenarios on 2 workers in under {AIM_SWEEP_S:g} s (issue 20)",
            f"{sweep['wall']:.0f} s",
            sweep["wall"] < AIM_SWEEP_S,
        ),
    )
    start_rows = []
    for label in steps:
        calls, macro, _ = counted[label]
        start_rows.append([f"ours, {label}", macro, calls, f"{start[f'ours {label}']:.3f} s"])
    for label in archives:
        macro = round(30.0 / (0.005 if label == "5 ms" else 0.06))
        start_rows.append(
            [
                f"libcosim, {label}",
                macro,
                f"{3 * macro} doSteps + gets/sets",
                f"{start[f'libcosim {label}']:.3f} s",
            ]
        )
    body = f"""
One 30 s start at pedal {PEDAL:g} communicating every 5 ms (the study's default, for its
figures) and every 60 ms (`--step coupling`: the controller period; the plant integrates
the same 5 ms RK4 sub-steps inside). Every metric of the start is the same at both
(checked here within 1e-9). FMI calls counted on our master's one call path
(`FmuInstance.call`); libcosim's are its own (three doSteps per macro step and its
variable transfers). Wall per start in process, FMUs loaded once (our `InstancePool`,
libcosim reloading per run as its example does), medians of {ctx.rounds} interleaved rounds.

{table(["master, step", "macro steps", "FMI calls", "wall per start"], start_rows)}

The paper's 3-start study as a whole process (`hmcvt simulate --no-plots`, FMU loading and
files included), medians of {ctx.rounds} interleaved rounds:

{table(["step", "wall"], [[k, f"{v:.2f} s"] for k, v in study_walls.items()])}

A {SWEEP_SCENARIOS}-scenario sweep (`hmcvt sweep`'s engine, `run_sweep`: drawbar pull 21-32 kN x
vehicle mass 5000-7500 kg, Latin hypercube, 30 s each, at its default coupling step,
{1000 * sweep["step"]:g} ms) on a local Dask cluster of 2 workers: {sweep["wall"]:.0f} s wall
({sweep["per scenario"]:.2f} s per scenario on a worker, median; {sweep["complete"]:.0f}
complete starts).
"""
    return Section(TITLE, body, figures, aims)
