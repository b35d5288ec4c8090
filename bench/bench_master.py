"""Benchmark: wall time of the study's starts through the master."""

import sys
import time

from cosim.study import PAPER_PEDALS, find_fmus, run_start, run_study

__all__ = ["main"]


def main(argv: list[str]) -> None:
    """Print wall times; ``argv[1]`` is the FMU folder (default ``fmus``)."""
    fmus = find_fmus(argv[1] if len(argv) > 1 else "fmus")
    start = time.perf_counter()
    run_start(fmus, 0.5)  # once in this process: 6000 macro steps of 5 ms
    print(f"one 30 s start in this process:         {time.perf_counter() - start:6.2f} s wall")
    start = time.perf_counter()
    run_study(fmus, PAPER_PEDALS)
    print(f"three starts in spawned worker processes: {time.perf_counter() - start:6.2f} s wall")


if __name__ == "__main__":
    main(sys.argv)
