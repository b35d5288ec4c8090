"""Benchmark: scenarios per second of a sweep, 1 and 2 workers, with and without instance reuse.

Usage: ``python bench/bench_sweep.py FMU_DIR [SCENARIOS]`` (default 24 scenarios of 30 s
starts per configuration). Each Dask configuration runs on a local cluster started
beforehand and warmed up (cluster start-up is timed separately), so the rates are those
of a long sweep. The reference rows run the same scenarios in this process, one after
the other, without Dask.
"""

import os
import sys
import time

from cosim.batch import PEDAL, Scenario
from cosim.pool import InstancePool
from cosim.study import StudySettings, find_fmus, run_start
from cosim.sweep import SweepSpec, run_sweep

__all__ = ["main"]


def _spec(count: int, stop_time_s: float) -> SweepSpec:
    return SweepSpec.from_options(
        params=[f"plant.vehicle_drawbar_force=23000:30000:{count}"], stop_time_s=stop_time_s
    )


def _in_process(fmus, scenarios: list[Scenario], settings: StudySettings, reuse: bool) -> float:
    start = time.perf_counter()
    with InstancePool() as pool:
        for s in scenarios:
            run_start(
                fmus, s.pedal, settings, overrides=dict(s.overrides), pool=pool if reuse else None
            )
    return time.perf_counter() - start


def main(argv: list[str]) -> None:
    """Print the rates; ``argv[1]`` is the FMU folder, ``argv[2]`` the scenario count."""
    from distributed import LocalCluster

    fmu_dir = argv[1] if len(argv) > 1 else "fmus"
    count = int(argv[2]) if len(argv) > 2 else 24
    fmus = find_fmus(fmu_dir)
    spec = _spec(count, StudySettings().stop_time_s)
    scenarios = spec.scenarios()
    print(
        f"{count} scenarios of {spec.settings.stop_time_s:g} s starts ({PEDAL} 0.5), "
        f"{os.cpu_count()} CPUs"
    )
    rates = {}
    for reuse in (False, True):
        wall = _in_process(fmus, scenarios, spec.settings, reuse)
        rates["in process", reuse] = count / wall
        print(
            f"in process, no Dask, reuse={reuse!s:5}: {wall:6.2f} s, {count / wall:.3f} scenarios/s"
        )
    for workers in (1, 2):
        start = time.perf_counter()
        with LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster:
            started = time.perf_counter() - start
            run_sweep(_spec(2 * workers, 1.0), fmu_dir=fmu_dir, scheduler=cluster.scheduler_address)
            print(f"{workers} workers: cluster start {started:.2f} s")
            for reuse in (False, True):
                begin = time.perf_counter()
                table = run_sweep(
                    spec, fmu_dir=fmu_dir, scheduler=cluster.scheduler_address, reuse=reuse
                )
                wall = time.perf_counter() - begin
                assert (table["error"] == "").all(), table["error"]
                rates[workers, reuse] = count / wall
                print(
                    f"{workers} workers, reuse={reuse!s:5}: {wall:6.2f} s, "
                    f"{count / wall:.3f} scenarios/s, mean run {table['wall_time_s'].mean():.3f} s"
                )
    for reuse in (False, True):
        print(
            f"reuse={reuse!s:5}: 2 workers / 1 worker = {rates[2, reuse] / rates[1, reuse]:.2f}; "
            f"1 worker / in process = {rates[1, reuse] / rates['in process', reuse]:.2f}"
        )
    for label in ("in process", 1, 2):
        print(f"{label}: reuse / reload = {rates[label, True] / rates[label, False]:.3f}")
    print(f"1000 scenarios on 2 workers at this rate: {1000 / rates[2, True] / 60:.1f} min")


if __name__ == "__main__":  # needed: the local cluster's workers are spawned processes
    main(sys.argv)
