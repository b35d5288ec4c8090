"""Bench identification of the plant FMU for three calibrations, and their start study.

Usage: ``python examples/bench_identification.py``. For each calibration of V0 and C_bleed
(the two numbers fitted to eq. 9, docs/plant.md section 5) it identifies the plant FMU on
the simulated bench with the engine held and free (:func:`cosim.identify.identify_bench`,
what ``hmcvt identify --bench held|free --set ...`` runs) and runs the paper's start study
(:func:`cosim.study.runs.run_study`); it prints the tables of docs/identify.md section 5.
"""

import math

from cosim import BenchConditions, find_fmus, identify_bench, run_study
from hmcvt_plant.units import rad_s_to_rpm

CALIBRATIONS = {
    "default": {},
    "engine-held fit (former default)": {
        "plant.hydraulic_volume": 1.22e-3,
        "plant.hydraulic_bleed_coefficient": 7.0e-12,
    },
    "engine-free fit": {
        "plant.hydraulic_volume": 1.61e-3,
        "plant.hydraulic_bleed_coefficient": 5.74e-12,
    },
}
"""V0 [m^3] and C_bleed [m^3/(s Pa)] by name; {} keeps the plant's defaults."""


def main() -> None:
    """Print the bench table, then the start-study table, one row per calibration."""
    fmus = find_fmus()
    print("| calibration | bench | selected | K | a3 [s^3] | a2 [s^2] | a1 [s] | max pole err "
          "| DC gain err | fit est. / val. [%] | overshoot | 5 % settling |")  # fmt: skip
    print("|---" * 12 + "|")
    for label, overrides in CALIBRATIONS.items():
        for engine in ("held", "free"):
            ident = identify_bench(BenchConditions(engine=engine), overrides=overrides)
            r, err = ident.result, ident.eq9_errors()
            step = r.paper.model.step_metrics()
            print(
                f"| {label} | engine {engine} | {r.structure} | {r.K:.4f} | {r.a3:.3e} "
                f"| {r.a2:.4f} | {r.a1:.4f} | {100 * err['max_pole_error']:.1f} % "
                f"| {100 * err['dc_gain_error']:+.1f} % "
                f"| {r.fit_percent:.2f} / {r.validation_fit_percent:.2f} "
                f"| {step.overshoot_percent:.1f} % | {step.settling_time_s:.3f} s |",
                flush=True,
            )
    print("\n| calibration | start time 25 / 50 / 75 % [s] | drop 25 / 50 / 75 % [r/min] "
          "| peak jerk 25 / 50 / 75 % [m/s^3] |")  # fmt: skip
    print("|---|---|---|---|")
    for label, overrides in CALIBRATIONS.items():
        metrics = [r.metrics for r in run_study(fmus, overrides=overrides)]
        times = " / ".join(
            "-" if math.isnan(m.start_time_s) else f"{m.start_time_s:.2f}" for m in metrics
        )
        drops = " / ".join(f"{rad_s_to_rpm(m.engine_speed_drop_rad_s):.1f}" for m in metrics)
        jerks = " / ".join(f"{m.max_jerk_mps3:.2f}" for m in metrics)
        print(f"| {label} | {times} | {drops} | {jerks} |", flush=True)


if __name__ == "__main__":
    main()
