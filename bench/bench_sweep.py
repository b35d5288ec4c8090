"""Benchmark: scenarios per second of a sweep, 1 and 2 workers, with and without instance reuse.

Usage: ``python bench/bench_sweep.py FMU_DIR [SCENARIOS] [ROUNDS]`` (default 16 scenarios of
30 s starts per configuration, best of 3 rounds).

The reference runs the scenarios in this process, one after the other, without Dask (before
any cluster starts). Both local clusters (``cosim.cluster.local_cluster``, 1 and 2 workers)
are then started (timed) and warmed up, and a one-worker cluster with Dask's default
settings for comparison, so the rates are those of a long sweep; the rounds
go through every configuration in turn, so that load from other processes on a shared
machine spreads over all of them. Besides the wall rate (best round), each configuration
reports figures that other processes on the machine hardly change:

- CPU seconds per scenario in the workers and in this process (client and scheduler),
  from psutil;
- the workers' utilization: the sum of the runs' wall times over (workers x sweep wall
  time); 1.0 means Dask never leaves a worker idle;
- the rate on dedicated cores it implies: workers x utilization / (worker CPU seconds per
  scenario), as a CPU-bound run takes its CPU time when nothing else runs.

It also times 30 short (2 s) starts in process with and without reuse, where loading the
FMUs is a larger part of a run.
"""

import os
import sys
import time

import psutil

from cosim.cluster import local_cluster
from cosim.pool import InstancePool
from cosim.study import find_fmus, run_start
from cosim.sweep import SweepSpec, run_sweep

__all__ = ["main"]


def _spec(count: int, stop_time_s: float | None = None) -> SweepSpec:
    drawbar = f"plant.vehicle_drawbar_force=23000:29000:{count}"
    return SweepSpec.from_options(params=[drawbar], stop_time_s=stop_time_s)


def _in_process(fmus, spec: SweepSpec, reuse: bool) -> dict[str, float]:
    me = psutil.Process()
    cpu, start = sum(me.cpu_times()[:2]), time.perf_counter()
    with InstancePool() as pool:
        for s in spec.scenarios():
            overrides = dict(s.overrides)
            run_start(
                fmus, s.pedal, spec.settings, overrides=overrides, pool=pool if reuse else None
            )
    wall = time.perf_counter() - start
    return {"wall": wall, "worker_cpu": sum(me.cpu_times()[:2]) - cpu, "client_cpu": 0.0}


def _on_cluster(cluster, fmu_dir: str, spec: SweepSpec, reuse: bool) -> dict[str, float]:
    from distributed import Client

    with Client(cluster) as client:
        workers = [psutil.Process(pid) for pid in client.run(os.getpid).values()]
    me = psutil.Process()

    def cpu() -> tuple[float, float]:
        return sum(sum(w.cpu_times()[:2]) for w in workers), sum(me.cpu_times()[:2])

    (worker0, client0), start = cpu(), time.perf_counter()
    table = run_sweep(spec, fmu_dir=fmu_dir, scheduler=cluster.scheduler_address, reuse=reuse)
    wall = time.perf_counter() - start
    worker1, client1 = cpu()
    if (table["error"] != "").any():
        raise RuntimeError(f"a benchmark run failed: {table['error'].tolist()}")
    return {
        "wall": wall,
        "worker_cpu": worker1 - worker0,
        "client_cpu": client1 - client0,
        "utilization": table["wall_time_s"].sum() / (len(workers) * wall),
    }


def main(argv: list[str]) -> None:
    """Print the figures; ``argv[1]`` FMU folder, ``argv[2]`` scenarios, ``argv[3]`` rounds."""
    fmu_dir = argv[1] if len(argv) > 1 else "fmus"
    count = int(argv[2]) if len(argv) > 2 else 16
    rounds = int(argv[3]) if len(argv) > 3 else 3
    fmus = find_fmus(fmu_dir)
    spec = _spec(count)
    print(f"{count} scenarios of {spec.settings.stop_time_s:g} s starts, {os.cpu_count()} CPUs")
    runs: dict[tuple, list[dict[str, float]]] = {}
    for r in range(rounds):
        print(f"in process, round {r + 1}: load average {os.getloadavg()[0]:.2f}")
        for reuse in (False, True):
            runs.setdefault(("in process", reuse), []).append(_in_process(fmus, spec, reuse))
    short = _spec(30, 2.0)  # short starts: loading the FMUs weighs more
    for reuse in (False, True):
        best = min(_in_process(fmus, short, reuse)["wall"] for _ in range(rounds)) / 30
        print(f"2 s starts in process, reuse={reuse!s:5}: {best:.4f} s per scenario")
    clusters = {}
    for workers in (1, 2):
        start = time.perf_counter()
        clusters[workers] = local_cluster(workers)
        print(f"{workers} workers: cluster start {time.perf_counter() - start:.2f} s")
        _on_cluster(clusters[workers], fmu_dir, _spec(2 * workers, 1.0), True)
    from distributed import LocalCluster

    defaults = LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0")
    _on_cluster(defaults, fmu_dir, _spec(2, 1.0), True)
    for r in range(rounds):
        print(f"on Dask, round {r + 1}: load average {os.getloadavg()[0]:.2f}")
        for reuse in (False, True):
            for workers, cluster in clusters.items():
                runs.setdefault((workers, reuse), []).append(
                    _on_cluster(cluster, fmu_dir, spec, reuse)
                )
        runs.setdefault(("1, Dask defaults", True), []).append(
            _on_cluster(defaults, fmu_dir, spec, True)
        )
    for cluster in (*clusters.values(), defaults):
        cluster.close()
    rates, dedicated = {}, {}
    for (where, reuse), found in runs.items():
        best = min(found, key=lambda m: m["wall"])
        rates[where, reuse] = count / best["wall"]
        worker_cpu = min(m["worker_cpu"] for m in found) / count
        client_cpu = min(m["client_cpu"] for m in found) / count
        n = where if isinstance(where, int) else 1
        use = max(m.get("utilization", 1.0) for m in found)
        dedicated[where, reuse] = n * use / worker_cpu
        label = "in process, no Dask" if where == "in process" else f"{where} worker(s)"
        walls = ", ".join(f"{m['wall']:.2f}" for m in found)
        print(
            f"{label:20s} reuse={reuse!s:5}: {rates[where, reuse]:.3f} scenarios/s (walls {walls}"
            f" s); CPU per scenario: workers {worker_cpu:.3f} s, this process {client_cpu:.3f} s;"
            f" utilization {use:.3f}; on dedicated cores {dedicated[where, reuse]:.3f}/s"
        )
    for name, table in (("wall", rates), ("dedicated cores", dedicated)):
        for reuse in (False, True):
            print(
                f"{name}, reuse={reuse!s:5}: 2 workers / 1 worker = "
                f"{table[2, reuse] / table[1, reuse]:.2f}; 1 worker / in process = "
                f"{table[1, reuse] / table['in process', reuse]:.2f}"
            )
        for where in ("in process", 1, 2):
            print(
                f"{name}, {where}: reuse / reload = {table[where, True] / table[where, False]:.3f}"
            )
    for name, table in (("wall", rates), ("dedicated cores", dedicated)):
        gain = table[1, True] / table["1, Dask defaults", True]
        print(f"{name}: 1 worker, cosim.cluster.WORKER_CONFIG / Dask's defaults = {gain:.3f}")
    for name, table in (("wall", rates), ("dedicated cores", dedicated)):
        print(
            f"1000 such scenarios on 2 workers at the {name} rate: "
            f"{1000 / table[2, True] / 60:.1f} min"
        )


if __name__ == "__main__":  # needed: the local cluster's workers are spawned processes
    main(sys.argv)
