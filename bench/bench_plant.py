"""Benchmark: wall time of a 30 s physical start and an identified start."""

import time

from hmcvt_plant import Plant, default_params

__all__ = ["main"]


def _run(model: str, h_s: float, t_end_s: float) -> float:
    plant = Plant(default_params(), model=model)
    n = round(t_end_s / h_s)
    start = time.perf_counter()
    for k in range(n):
        t = k * h_s
        plant.step(t, h_s, {"pedal": 0.5, "sigma_cmd": min(1.0, t / 10.6)})
        plant.outputs()
    return time.perf_counter() - start


def main() -> None:
    """Print the wall time per simulated 30 s for a few communication steps."""
    for model in ("physical", "identified"):
        for h_s in (0.005, 0.055, 0.5):
            wall = _run(model, h_s, 30.0)
            print(f"{model:10s} h = {h_s:6.3f} s: {wall:7.3f} s wall per 30 s simulated")


if __name__ == "__main__":
    main()
