"""Benchmark: scenarios per second of a sweep, in process and on 1 and 2 Dask workers."""

import logging
import os
import time

from _report import Aim, Context, Section, table
from _timing import BenchError

__all__ = ["TITLE", "run"]

TITLE = "Batch studies on Dask (`bench/bench_sweep.py`)"

SCENARIOS = 12
"""Scenarios (30 s starts, drawbar pull 23-29 kN) per configuration and round."""
ROUNDS = 3
"""Rounds at most (a round runs every configuration once: about 35 s here)."""
COLUMNS = (
    "configuration",
    "wall rate",
    "worker CPU per scenario",
    "utilization",
    "rate on dedicated cores",
)
AIM_SCALING = 1.8
"""Issue 11: two workers run at least 1.8 times the scenarios of one (dedicated cores)."""


def _spec(count: int, stop_time_s: float | None = None):
    from cosim.batch.sweep import SweepSpec

    drawbar = f"plant.vehicle_drawbar_force=23000:29000:{count}"
    return SweepSpec.from_options(params=[drawbar], stop_time_s=stop_time_s)


def _cpu(processes) -> float:
    return sum(sum(p.cpu_times()[:2]) for p in processes)


def _in_process(fmus, spec, reuse: bool) -> dict[str, float]:
    import psutil

    from cosim.engine.pool import InstancePool
    from cosim.study.runs import run_start

    me = [psutil.Process()]
    cpu, began = _cpu(me), time.perf_counter()
    with InstancePool() as pool:
        for s in spec.scenarios():
            run_start(
                fmus,
                s.pedal,
                spec.settings,
                overrides=dict(s.overrides),
                pool=pool if reuse else None,
            )
    return {"wall": time.perf_counter() - began, "cpu": _cpu(me) - cpu, "utilization": 1.0}


def _on_cluster(cluster, fmu_dir, spec, reuse: bool) -> dict[str, float]:
    import psutil
    from distributed import Client

    from cosim.batch.options import BatchOptions
    from cosim.batch.sweep import run_sweep

    with Client(cluster) as client:
        workers = [psutil.Process(pid) for pid in client.run(os.getpid).values()]
    options = BatchOptions(fmu_dir=fmu_dir, scheduler=cluster.scheduler_address, reuse=reuse)
    cpu, began = _cpu(workers), time.perf_counter()
    found = run_sweep(spec, options)
    wall = time.perf_counter() - began
    if (found["error"] != "").any():
        raise BenchError(f"a sweep scenario failed: {found['error'].tolist()}")
    return {
        "wall": wall,
        "cpu": _cpu(workers) - cpu,
        "utilization": found["wall_time_s"].sum() / (len(workers) * wall),
    }


def run(ctx: Context) -> Section:
    """Time the same sweep in process and on local clusters, configurations interleaved."""
    from distributed import LocalCluster

    from cosim.batch.cluster import local_cluster
    from cosim.study.locate import find_fmus

    fmus = find_fmus(ctx.fmu_dir, 2)
    spec, rounds = _spec(SCENARIOS), min(ctx.rounds, ROUNDS)
    clusters = {"1 worker": local_cluster(1), "2 workers": local_cluster(2)}
    clusters["1 worker, Dask's default settings"] = LocalCluster(
        n_workers=1, threads_per_worker=1, dashboard_address=":0", silence_logs=logging.ERROR
    )
    try:
        for cluster in clusters.values():  # warm up: plugin shipping, first loads
            _on_cluster(cluster, ctx.fmu_dir, _spec(2, 1.0), True)
        configs = {("in process", r): (lambda r=r: _in_process(fmus, spec, r)) for r in (0, 1)}
        for name, cluster in clusters.items():
            for reuse in (0, 1) if "default" not in name else (1,):
                configs[name, reuse] = lambda c=cluster, r=reuse: _on_cluster(
                    c, ctx.fmu_dir, spec, bool(r)
                )
        runs: dict[tuple[str, int], list[dict[str, float]]] = {key: [] for key in configs}
        for r in range(rounds):
            keys = list(configs)
            for key in keys[r % len(keys) :] + keys[: r % len(keys)]:
                runs[key].append(configs[key]())
        short = _spec(20, 2.0)  # 2 s starts: loading the FMUs weighs more
        short_s = {
            r: min(_in_process(fmus, short, r)["wall"] for _ in range(rounds)) / 20 for r in (0, 1)
        }
    finally:
        for cluster in clusters.values():
            cluster.close()
    rate, dedicated, rows = {}, {}, []
    for (name, reuse), found in runs.items():
        workers = 2 if name.startswith("2") else 1
        fastest = min(found, key=lambda m: m["wall"])
        cpu = min(m["cpu"] for m in found) / SCENARIOS
        use = max(m["utilization"] for m in found)
        rate[name, reuse] = SCENARIOS / fastest["wall"]
        dedicated[name, reuse] = workers * use / cpu
        rows.append(
            [
                f"{name}, {'reuse (`InstancePool`)' if reuse else 'reload per run'}",
                f"{rate[name, reuse]:.2f} /s",
                f"{cpu:.3f} s",
                f"{use:.3f}",
                f"{dedicated[name, reuse]:.2f} /s",
            ]
        )
    scaling = dedicated["2 workers", 1] / dedicated["1 worker", 1]
    figures = {
        "2 workers / 1 worker, reuse (dedicated cores)": scaling,
        "2 workers / 1 worker, reuse (wall)": rate["2 workers", 1] / rate["1 worker", 1],
        "1 worker / in process, reuse (dedicated cores)": dedicated["1 worker", 1]
        / dedicated["in process", 1],
        "reuse / reload, 2 s starts in process": short_s[0] / short_s[1],
        "WORKER_CONFIG / Dask's defaults, 1 worker (dedicated cores)": dedicated["1 worker", 1]
        / dedicated["1 worker, Dask's default settings", 1],
    }
    per_1000_min = 1000 / dedicated["2 workers", 1] / 60
    body = f"""
The same sweep ({SCENARIOS} scenarios: 30 s starts at pedal 0.5, drawbar pull 23-29 kN) in
this process without Dask (`cosim.study.runs.run_start`, one after the other) and through
`cosim.batch.sweep.run_sweep` on local clusters of 1 and 2 workers
(`cosim.batch.cluster.local_cluster`,
started and warmed up before the timing) and on a 1-worker cluster with Dask's default
worker settings; each with the FMUs reloaded per run or reused (`InstancePool`). Best of
{rounds} interleaved rounds. Besides the wall rate, columns that other jobs on a shared machine
hardly change: CPU seconds per scenario in the workers (psutil), the workers' utilization
(sum of the runs' wall times / (workers x sweep wall)) and the rate they imply on dedicated
cores (workers x utilization / CPU seconds per scenario).

{table(COLUMNS, rows)}

{table(["ratio", "value"], [[k, f"{v:.2f}"] for k, v in figures.items()])}

2 s starts in process: {short_s[0]:.4f} s per scenario reloading the FMUs, {short_s[1]:.4f} s
reusing them. At the dedicated-core rate of 2 workers with reuse, 1000 such scenarios take
{per_1000_min:.1f} min (docs/sweep.md records a measured 1000-scenario run).
"""
    aim = Aim(
        f"2 workers run >= {AIM_SCALING:g} x the scenarios of 1 (dedicated cores, issue 11)",
        f"{scaling:.2f}",
        scaling >= AIM_SCALING,
    )
    return Section(TITLE, body, figures, (aim,))
