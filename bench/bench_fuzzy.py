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

N_POINTS = 100_000
LOOKUP_LIMIT_US = 5.0  # issue 3: single-point lookup well under 5 us
VECTOR_LIMIT_S = 1.0  # issue 3: 1e5 points well under 1 s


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
    """Print times per call [us], throughput and their ratios."""
    fis = rate_fis()
    table = QueryTable(query_table(fis), 0, -5)
    near = _best_us(lambda: table.nearest(3.7, -1.2), 100_000)
    bil = _best_us(lambda: table.bilinear(3.7, -1.2), 100_000)
    single = _best_us(lambda: fis.evaluate(3.7, -1.2), 2_000)
    print(f"table nearest   : {near:8.3f} us/call ({LOOKUP_LIMIT_US / near:.0f} x under 5 us)")
    print(f"table bilinear  : {bil:8.3f} us/call ({LOOKUP_LIMIT_US / bil:.0f} x under 5 us)")
    print(f"inference 1 pt  : {single:8.1f} us/call")
    rng = np.random.default_rng(0)
    i, e = rng.uniform(0, 8, N_POINTS), rng.uniform(-5, 5, N_POINTS)
    vec = {}
    for mode in ("exact", "discrete"):
        vec[mode] = _best_us(lambda mode=mode: fis.evaluate(i, e, centroid=mode), 1, 3) / 1e6
        print(
            f"inference 1e5 {mode:8s}: {vec[mode]:6.3f} s ({vec[mode] / N_POINTS * 1e6:.2f} "
            f"us/point, {VECTOR_LIMIT_S / vec[mode]:.1f} x under 1 s)"
        )
    g = intention_fis()
    p, r = rng.uniform(0, 1, N_POINTS), rng.uniform(-2, 2, N_POINTS)
    print(f"intention 1e5 exact   : {_best_us(lambda: g.evaluate(p, r), 1, 3) / 1e6:6.3f} s")
    period = default_controller_params().control.sample_period
    u = {"pedal": 0.5, "engine_speed": 160.0, "engine_speed_target": 171.7, "speed_ratio": 0.0}
    sample = {}
    for mode in (0, 1, 2):
        c = StartController(params_from_flat({"control_lookup_mode": mode}))
        steps = iter(range(10**9))
        sample[mode] = _best_us(lambda c=c, s=steps: c.step(next(s) * period, period, u), 2_000)
        print(f"controller sample (lookup mode {mode}): {sample[mode]:8.1f} us")
    print("ratios:")
    print(f"  full inference 1 pt / table nearest      : {single / near:8.0f}")
    print(f"  full inference 1 pt / table bilinear     : {single / bil:8.0f}")
    print(f"  table bilinear / table nearest           : {bil / near:8.1f}")
    print(f"  1e5 points: 101-point / exact centroid   : {vec['discrete'] / vec['exact']:8.2f}")
    print(f"  1 pt alone / 1 pt within 1e5 (vectorized): {single / (vec['exact'] * 10):8.0f}")
    print(f"  controller sample inference / nearest    : {sample[2] / sample[0]:8.2f}")
    print(f"  controller period / sample (nearest)     : {period * 1e6 / sample[0]:8.0f}")


if __name__ == "__main__":
    main()
