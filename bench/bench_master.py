"""Benchmark: wall time of the study's starts, in process and on worker processes."""

import os
import sys
import time

from cosim.study import PAPER_PEDALS, find_fmus, run_start, run_study

__all__ = ["main"]


def main(argv: list[str]) -> None:
    """Print wall times; ``argv[1]`` is the FMU folder (default ``fmus``)."""
    fmus = find_fmus(argv[1] if len(argv) > 1 else "fmus")
    start = time.perf_counter()
    run_start(fmus, 0.5)  # 6000 macro steps of 5 ms
    print(f"one 30 s start in this process: {time.perf_counter() - start:6.2f} s wall")
    workers = min(4, os.cpu_count() or 1)
    for pedals in (PAPER_PEDALS, [0.25 + 0.05 * i for i in range(12)]):
        for count in sorted({1, workers}):
            start = time.perf_counter()
            run_study(fmus, pedals, workers=count)
            wall = time.perf_counter() - start
            print(f"{len(pedals):2d} starts, workers={count}: {wall:6.2f} s wall")


if __name__ == "__main__":  # needed for workers > 1 (spawned processes)
    main(sys.argv)
