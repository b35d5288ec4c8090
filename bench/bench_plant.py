"""Benchmark: a 30 s start of the physical and identified plant, stepped from Python."""

from _report import Context, Section, table
from _timing import interleave, median

__all__ = ["TITLE", "run"]

TITLE = "Plant libraries (`bench/bench_plant.py`)"

T_END_S = 30.0
STEPS_S = (0.005, 0.055, 0.5)
MODELS = ("physical", "identified")


def _start(model: str, h_s: float) -> None:
    """One start: pedal 0.5, sigma_cmd ramp 0 -> 1 over 10.6 s, outputs read every step."""
    from hmcvt_plant import Plant, default_params
    from hmcvt_plant.plant_ports import CLUTCH_START

    plant = Plant(default_params(), model=model)
    pedal, sigma_cmd = Plant.ports.pedal.name, Plant.ports.sigma_cmd.name
    for k in range(round(T_END_S / h_s)):
        t = k * h_s
        plant.step(t, h_s, {pedal: 0.5, sigma_cmd: min(1.0, t / 10.6), **CLUTCH_START})
        plant.outputs()


def run(ctx: Context) -> Section:
    """Time every (model, step) pair side by side; return the section."""
    contenders = {(m, h): (lambda m=m, h=h: _start(m, h)) for m in MODELS for h in STEPS_S}
    walls = median(interleave(contenders, ctx.rounds, warmup=1))
    rows = [
        [
            m if m == "physical" else "identified (eq. 9, exact ZOH)",
            f"{1000 * h:g} ms",
            f"{walls[m, h]:.4f} s",
            f"{T_END_S / walls[m, h]:.0f} x",
            f"{walls[m, h] / walls['physical', 0.005]:.3f}",
        ]
        for m in MODELS
        for h in STEPS_S
    ]
    figures = {
        "physical 5 ms steps / 0.5 s steps": walls["physical", 0.005] / walls["physical", 0.5],
        "physical / identified at 5 ms steps": (
            walls["physical", 0.005] / walls["identified", 0.005]
        ),
    }
    body = f"""
A {T_END_S:g} s start (pedal 0.5, sigma_cmd ramp 0 -> 1 over 10.6 s), stepped from Python
with `Plant.step` + `Plant.outputs` at communication step h; the physical model always
integrates with RK4 sub-steps of at most 5 ms (`numerics_max_step`). Medians of
{ctx.rounds} interleaved rounds after one warm-up round.

{table(["model", "h", "wall per 30 s", "faster than real time", "/ physical at 5 ms"], rows)}

Ratios: physical at 5 ms steps / at 0.5 s steps (the same 5 ms sub-steps, less per-step
overhead) = {figures["physical 5 ms steps / 0.5 s steps"]:.2f}; physical / identified at
5 ms steps = {figures["physical / identified at 5 ms steps"]:.2f}.
"""
    return Section(TITLE, body, figures)
