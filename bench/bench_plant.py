"""Benchmark: wall time of a 30 s start of the physical and identified plant."""

import time

from hmcvt_plant import Plant, default_params

__all__ = ["main"]

T_END_S = 30.0
STEPS_S = (0.005, 0.055, 0.5)


def _run(model: str, h_s: float, t_end_s: float) -> float:
    """Return the wall time [s] of one start (sigma ramp 0 -> 1 over 10.6 s, pedal 0.5)."""
    plant = Plant(default_params(), model=model)
    n = round(t_end_s / h_s)
    start = time.perf_counter()
    for k in range(n):
        t = k * h_s
        plant.step(t, h_s, {"pedal": 0.5, "sigma_cmd": min(1.0, t / 10.6)})
        plant.outputs()
    return time.perf_counter() - start


def main() -> None:
    """Print wall time per 30 s start, real-time factor and ratios."""
    walls = {}
    for model in ("physical", "identified"):
        for h_s in STEPS_S:
            wall = min(_run(model, h_s, T_END_S) for _ in range(3))
            walls[model, h_s] = wall
            print(
                f"{model:10s} h = {h_s:6.3f} s: {wall:7.4f} s wall per {T_END_S:g} s simulated"
                f" = {T_END_S / wall:8.0f} x real time"
            )
    ref = walls["physical", 0.005]
    print(
        f"physical, 5 ms steps vs 0.5 s steps (same 5 ms sub-steps): "
        f"{ref / walls['physical', 0.5]:.2f}"
    )
    print(f"physical vs identified at 5 ms steps: {ref / walls['identified', 0.005]:.1f}")


if __name__ == "__main__":
    main()
