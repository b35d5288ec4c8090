"""Bench step tests of the plant library, identified with cosim.identify (paper section 3.2).

Usage: ``python examples/bench_identification.py [OUT_DIR]``. The plant
(``hmcvt_plant.Plant``, in this process) is put on a test bench (docs/identify.md): the
vehicle is replaced by a load torque and a flywheel at the output shaft, and the engine is
either held at its governed speed (``engine_bench_mode`` 1, as a dynamometer would) or free
on its governor. Steps of sigma_cmd at 50 % pedal (two for estimation, one held out for
validation) are identified and compared with eq. 9, for the default parameters and for two
recalibrations of V0 and C_bleed. OUT_DIR, if given, receives the data (CSV), the results
(JSON) and the figures (PNG).
"""

import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cosim.identify import (
    IdentificationResult,
    StepTest,
    Structure,
    identify,
    plot_identification,
    remove_offsets,
)
from cosim.metrics import engine_speed_drop, start_time
from cosim.recorder import write_csv
from cosim.study import PAPER_PEDALS, PEDAL_STEP_TIME_S, StudySettings
from fuzzy_ctrl import StartController, default_controller_params
from hmcvt_plant import InitialParams, Plant, PlantError, PlantParams, default_params
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_plant.units import rad_s_to_rpm

SAMPLE_S = 0.005
"""Bench sample interval = plant communication step [s]."""

STEPS = (
    (0.5, 0.5, 0.6, "sigma 0.5 -> 0.6"),
    (0.5, 0.3, 0.45, "sigma 0.3 -> 0.45"),
    (0.5, 0.4, 0.52, "sigma 0.4 -> 0.52"),
)
"""(pedal, sigma before, sigma after, name): two estimation steps, then the validation step.
Amplitudes of 0.1-0.15 keep the pressure transient below the relief setting."""

CALIBRATIONS = {
    "default": {},
    "engine-free fit": {"hydraulic_volume": 1.61e-3, "hydraulic_bleed_coefficient": 5.74e-12},
    "compromise": {"hydraulic_volume": 1.41e-3, "hydraulic_bleed_coefficient": 6.6e-12},
}
"""V0 and C_bleed (the two numbers fitted to eq. 9, docs/plant.md section 5): the default
(engine-held linearisation = eq. 9), refitted so that the engine-free bench identification
gives eq. 9, and a compromise with both within 10 % (docs/identify.md)."""

_BENCH_MASS_KG = 1e-6  # the vehicle is removed; PlantParams needs a positive mass


def with_changes(p: PlantParams, changes: dict[str, float]) -> PlantParams:
    """Return p with flat parameters (e.g. ``hydraulic_volume``) replaced."""
    groups: dict[str, dict[str, float]] = {}
    for name, value in changes.items():
        group, field = name.split("_", 1)
        groups.setdefault(group, {})[field] = value
    return dataclasses.replace(
        p, **{g: dataclasses.replace(getattr(p, g), **f) for g, f in groups.items()}
    )


def bench_params(
    p: PlantParams, engine_held: bool, bench_inertia_kgm2: float | None = None
) -> PlantParams:
    """Return the plant on the bench.

    The vehicle is replaced at the output shaft by a constant load torque equal to the
    tractor's start load (rolling resistance and drawbar pull referred to the output
    shaft) and by a flywheel, by default of the tractor's equivalent inertia
    J_o + m r^2 / (i_f^2 eta), so that J_eq at the motor shaft is unchanged.

    Parameters
    ----------
    p : PlantParams
        The tractor's parameters.
    engine_held : bool
        True: ``engine_bench_mode`` 1 (held at the governed speed); False: free.
    bench_inertia_kgm2 : float or None
        Flywheel at the output shaft [kg*m^2]; None: the tractor's equivalent.

    Returns
    -------
    PlantParams
    """
    v, d = p.vehicle, p.driveline
    wheel = v.wheel_radius / (d.final_drive_ratio * d.efficiency)
    load = (v.rolling_resistance * v.mass * v.gravity + v.drawbar_force) * wheel + v.bench_torque
    per_kg = v.wheel_radius**2 / (d.final_drive_ratio**2 * d.efficiency)
    inertia = (
        d.output_inertia + v.mass * per_kg if bench_inertia_kgm2 is None else bench_inertia_kgm2
    )
    return with_changes(
        p,
        {
            "vehicle_mass": _BENCH_MASS_KG,
            "vehicle_rolling_resistance": 0.0,
            "vehicle_drawbar_force": 0.0,
            "vehicle_bench_torque": load,
            "driveline_output_inertia": inertia - _BENCH_MASS_KG * per_kg,
            "engine_bench_mode": 1 if engine_held else 0,
        },
    )


def step_test(
    p: PlantParams,
    pedal: float,
    sigma_before: float,
    sigma_after: float,
    name: str,
    settle_s: float = 8.0,
    pre_s: float = 0.5,
    post_s: float = 3.0,
) -> StepTest:
    """Return one bench step test of sigma_cmd (input) to speed ratio (output).

    The plant starts at rest at the no-load speed of ``pedal``, sigma_cmd is ramped to
    ``sigma_before`` over 3 s and held until ``settle_s``; the record covers ``pre_s``
    before and ``post_s`` after the step. The input sample at t is the command held
    over [t, t + h), the output sample the plant output at t.

    Returns
    -------
    StepTest
        Raw (offsets not removed), sampled every SAMPLE_S.
    """
    plant = Plant(dataclasses.replace(p, initial=InitialParams(pedal=pedal)))
    step_at = settle_s + pre_s
    n_settle, n_total = round(settle_s / SAMPLE_S), round((settle_s + pre_s + post_s) / SAMPLE_S)

    def command(t: float) -> float:
        return sigma_before * min(1.0, t / 3.0) if t < step_at - 1e-9 else sigma_after

    rows = []
    for k in range(n_total):
        t = k * SAMPLE_S
        if k >= n_settle:
            rows.append((t, command(t), plant.outputs()["speed_ratio"]))
        plant.step(t, SAMPLE_S, {"pedal": pedal, "sigma_cmd": command(t)})
    a = np.array(rows)
    return StepTest(a[:, 0], a[:, 1], a[:, 2], name)


def identify_bench(
    p: PlantParams, steps: tuple = STEPS, structures: Sequence[Structure] | None = None
) -> tuple[IdentificationResult, list[StepTest], list[StepTest]]:
    """Run the step tests on the bench plant p and identify them.

    The last step is held out for validation; ``structures`` as for
    :func:`cosim.identify.identify` (None: all 12 candidates).
    """
    tests = [remove_offsets(step_test(p, *s)) for s in steps]
    return identify(tests[:-1], tests[-1:], structures), tests[:-1], tests[-1:]


def eq9_errors(result: IdentificationResult) -> dict[str, float]:
    """Return the largest pole error |p - p_eq9| / |p_eq9| and the DC-gain error [1]."""
    poles = sorted(result.poles, key=lambda z: (z.imag, z.real))
    ref = sorted(np.roots(EQ9_DENOMINATOR), key=lambda z: (z.imag, z.real))
    return {
        "pole": max(abs(a - b) / abs(b) for a, b in zip(poles, ref, strict=True)),
        "dc_gain": result.K / EQ9_GAIN - 1.0,
    }


def start_study(p: PlantParams) -> list[tuple[float, float, float]]:
    """Return (pedal, start time [s], engine drop [r/min]) of the closed-loop start.

    The library loop of tests/cosim/test_robustness.py (controller defaults, study
    settings, one-step delay of docs/conventions.md); nan start time if it stalls.
    """
    out = []
    settings = StudySettings()
    for pedal in PAPER_PEDALS:
        plant = Plant(dataclasses.replace(p, initial=InitialParams(pedal=pedal)))
        ctrl = StartController(default_controller_params())
        h = settings.step_size_s
        every = round(ctrl.sample_time_s / h)
        y = plant.outputs()
        rows = [(0.0, y["engine_speed"], ctrl.outputs()["sigma_cmd"], y["speed_ratio"])]
        for k in range(round(settings.stop_time_s / h)):
            t = k * h
            if k % every == 0:
                feedback = {n: y[n] for n in ("engine_speed", "engine_speed_target", "speed_ratio")}
                ctrl.step(t, ctrl.sample_time_s, {"pedal": pedal, **feedback})
            sigma_cmd = ctrl.outputs()["sigma_cmd"]
            try:
                plant.step(t, h, {"pedal": pedal, "sigma_cmd": sigma_cmd})
            except PlantError:
                break
            y = plant.outputs()
            rows.append((t + h, y["engine_speed"], sigma_cmd, y["speed_ratio"]))
        a = np.array(rows)
        drop, _, _ = engine_speed_drop(a[:, 0], a[:, 1], PEDAL_STEP_TIME_S)
        ts = start_time(a[:, 0], a[:, 2], a[:, 3], PEDAL_STEP_TIME_S)
        out.append((pedal, ts, rad_s_to_rpm(drop)))
    return out


def _row(label: str, r: IdentificationResult) -> str:
    err = eq9_errors(r)
    step = r.paper.model.step_metrics()
    poles = ", ".join(f"{z.real:.2f}{z.imag:+.2f}j" for z in r.poles if z.imag >= 0)
    return (
        f"| {label} | {r.structure} | {r.K:.4f} | {r.a3:.3e} | {r.a2:.4f} | {r.a1:.4f} | {poles} "
        f"| {100 * err['pole']:.1f} % | {100 * err['dc_gain']:+.1f} % "
        f"| {r.fit_percent:.2f} / {r.validation_fit_percent:.2f} "
        f"| {step.overshoot_percent:.1f} % | {step.settling_time_s:.3f} s |"
    )


def main(argv: list[str]) -> int:
    """Print the bench results and the start study; write files into OUT_DIR if given."""
    out_dir = Path(argv[1]) if len(argv) > 1 else None
    if out_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
    header = (
        "| bench | selected | K | a3 [s^3] | a2 [s^2] | a1 [s] | poles [1/s] | max pole err "
        "| DC gain err | fit est. / val. [%] | overshoot | 5 % settling |\n"
        + "|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    print(header)
    print(
        "| eq. 9 | P3 | 0.2530 | 7.200e-04 | 0.0134 | 0.1665 | -9.60+0.00j, -4.51+11.15j "
        "| | | | 11.6 % | 0.497 s |"
    )
    results = {}
    for cal, changes in CALIBRATIONS.items():
        for held in (True, False):
            label = f"{cal}, engine {'held' if held else 'free'}"
            r, est, val = identify_bench(
                bench_params(with_changes(default_params(), changes), held)
            )
            results[label] = r.as_dict()
            print(_row(label, r), flush=True)
            if out_dir:
                stem = label.replace(", ", "_").replace(" ", "-")
                plot_identification(
                    r,
                    est,
                    val,
                    out_dir / f"identify_{stem}.png",
                    np.roots(EQ9_DENOMINATOR),
                    "eq. 9",
                )
                for k, test in enumerate((*est, *val), start=1):
                    rec = np.zeros(test.time_s.size, [("time", float), ("u", float), ("y", float)])
                    rec["time"], rec["u"], rec["y"] = test.time_s, test.u, test.y
                    write_csv(out_dir / f"{stem}_step{k}.csv", rec)
    print("\n| calibration | start time 25 / 50 / 75 % [s] | drop 25 / 50 / 75 % [r/min] |")
    print("|---|---|---|")
    for cal, changes in CALIBRATIONS.items():
        rows = start_study(with_changes(default_params(), changes))
        times = " / ".join("stall" if math.isnan(ts) else f"{ts:.2f}" for _, ts, _ in rows)
        drops = " / ".join(f"{d:.1f}" for _, _, d in rows)
        print(f"| {cal} | {times} | {drops} |", flush=True)
    if out_dir:
        (out_dir / "identify_bench.json").write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
