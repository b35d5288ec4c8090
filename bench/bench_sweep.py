"""Benchmark: scenarios per second of a sweep, 1 and 2 workers, with and without instance reuse.

Usage: ``python bench/bench_sweep.py FMU_DIR [SCENARIOS] [ROUNDS]`` (default 16 scenarios of
30 s starts per configuration, best of 3 rounds). Both local clusters (1 and 2 workers) are
started first (their start-up is timed separately) and warmed up, so the rates are those of
a long sweep; the rounds go through every configuration in turn, so that load from other
processes on a shared machine spreads over all of them. The reference rows run the same
scenarios in this process, one after the other, without Dask. The load average before each
round is printed.
"""

import os
import sys
import time

from cosim.cluster import local_cluster
from cosim.pool import InstancePool
from cosim.study import find_fmus, run_start
from cosim.sweep import SweepSpec, run_sweep

__all__ = ["main"]


def _spec(count: int, stop_time_s: float | None = None) -> SweepSpec:
    drawbar = f"plant.vehicle_drawbar_force=23000:29000:{count}"
    return SweepSpec.from_options(params=[drawbar], stop_time_s=stop_time_s)


def _in_process(fmus, spec: SweepSpec, reuse: bool) -> float:
    start = time.perf_counter()
    with InstancePool() as pool:
        for s in spec.scenarios():
            overrides = dict(s.overrides)
            run_start(
                fmus, s.pedal, spec.settings, overrides=overrides, pool=pool if reuse else None
            )
    return time.perf_counter() - start


def _on_cluster(address: str, fmu_dir: str, spec: SweepSpec, reuse: bool) -> float:
    start = time.perf_counter()
    table = run_sweep(spec, fmu_dir=fmu_dir, scheduler=address, reuse=reuse)
    wall = time.perf_counter() - start
    if (table["error"] != "").any():
        raise RuntimeError(f"a benchmark run failed: {table['error'].tolist()}")
    return wall


def main(argv: list[str]) -> None:
    """Print the rates; ``argv[1]`` FMU folder, ``argv[2]`` scenarios, ``argv[3]`` rounds."""
    fmu_dir = argv[1] if len(argv) > 1 else "fmus"
    count = int(argv[2]) if len(argv) > 2 else 16
    rounds = int(argv[3]) if len(argv) > 3 else 3
    fmus = find_fmus(fmu_dir)
    spec = _spec(count)
    print(f"{count} scenarios of {spec.settings.stop_time_s:g} s starts, {os.cpu_count()} CPUs")
    walls: dict[tuple, list[float]] = {}
    for r in range(rounds):  # before any cluster: no scheduler threads in this process
        print(f"in process, round {r + 1}: load average {os.getloadavg()[0]:.2f}")
        for reuse in (False, True):
            walls.setdefault(("in process", reuse), []).append(_in_process(fmus, spec, reuse))
    clusters = {}
    for workers in (1, 2):
        start = time.perf_counter()
        clusters[workers] = local_cluster(workers)
        print(f"{workers} workers: cluster start {time.perf_counter() - start:.2f} s")
        _on_cluster(clusters[workers].scheduler_address, fmu_dir, _spec(2 * workers, 1.0), True)
    for r in range(rounds):
        print(f"on Dask, round {r + 1}: load average {os.getloadavg()[0]:.2f}")
        for reuse in (False, True):
            for workers, cluster in clusters.items():
                wall = _on_cluster(cluster.scheduler_address, fmu_dir, spec, reuse)
                walls.setdefault((workers, reuse), []).append(wall)
    for cluster in clusters.values():
        cluster.close()
    rates = {key: count / min(values) for key, values in walls.items()}
    for (where, reuse), rate in rates.items():
        label = "in process, no Dask" if where == "in process" else f"{where} workers"
        spread = ", ".join(f"{w:.2f}" for w in walls[where, reuse])
        print(f"{label:20s} reuse={reuse!s:5}: {rate:.3f} scenarios/s (walls {spread} s)")
    for reuse in (False, True):
        print(
            f"reuse={reuse!s:5}: 2 workers / 1 worker = {rates[2, reuse] / rates[1, reuse]:.2f}; "
            f"1 worker / in process = {rates[1, reuse] / rates['in process', reuse]:.2f}"
        )
    for where in ("in process", 1, 2):
        print(f"{where}: reuse / reload = {rates[where, True] / rates[where, False]:.3f}")
    print(f"1000 such scenarios on 2 workers at this rate: {1000 / rates[2, True] / 60:.1f} min")


if __name__ == "__main__":  # needed: the local cluster's workers are spawned processes
    main(sys.argv)
