"""Benchmark the fuzzy engine, the query-table lookup and the controller."""

import time
from collections.abc import Callable

import numpy as np

from fuzzy_ctrl import (
    QueryTable,
    StartController,
    default_controller_params,
    intention_fis,
    params_from_flat,
    query_table,
    rate_fis,
)

__all__ = ["main"]


def _best_us(fn: Callable[[], object], calls: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` time per call [us] of ``calls`` calls of ``fn``."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - start) / calls)
    return best * 1e6


def main() -> None:
    """Print time per call [us] and throughput."""
    fis = rate_fis()
    table = QueryTable(query_table(fis), 0, -5)
    print(f"table nearest   : {_best_us(lambda: table.nearest(3.7, -1.2), 100_000):8.3f} us/call")
    print(f"table bilinear  : {_best_us(lambda: table.bilinear(3.7, -1.2), 100_000):8.3f} us/call")
    print(f"inference 1 pt  : {_best_us(lambda: fis.evaluate(3.7, -1.2), 2_000):8.1f} us/call")
    rng = np.random.default_rng(0)
    i, e = rng.uniform(0, 8, 100_000), rng.uniform(-5, 5, 100_000)
    for mode in ("exact", "discrete"):
        per = _best_us(lambda mode=mode: fis.evaluate(i, e, centroid=mode), 1, repeat=3)
        print(f"inference 1e5 {mode:8s}: {per / 1e6:6.3f} s ({per / 1e5:.2f} us/point)")
    g = intention_fis()
    p, r = rng.uniform(0, 1, 100_000), rng.uniform(-2, 2, 100_000)
    per = _best_us(lambda: g.evaluate(p, r), 1, repeat=3)
    print(f"intention 1e5 exact   : {per / 1e6:6.3f} s")
    period = default_controller_params().control.sample_period
    u = {"pedal": 0.5, "engine_speed": 160.0, "engine_speed_target": 171.7, "speed_ratio": 0.0}
    for mode in (0, 1, 2):
        c = StartController(params_from_flat({"control_lookup_mode": mode}))
        steps = iter(range(10**9))
        us = _best_us(lambda c=c, steps=steps: c.step(next(steps) * period, period, u), 2_000)
        print(f"controller sample (lookup mode {mode}): {us:8.1f} us")


if __name__ == "__main__":
    main()
