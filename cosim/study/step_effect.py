"""How much the communication step moves the metrics when the plant's inputs move between
controller samples (docs/cosim.md, "Metrics and the communication step").

``python -m cosim.study.step_effect [--fmu-dir DIR]`` prints the table that page shows: the
pedal 50 % start with a step, a ramp and a tip-in pedal at the steps that divide the
controller period.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from cosim.study.locate import find_fmus
from cosim.study.metrics import StartMetrics
from cosim.study.runs import run_start
from cosim.study.settings import StudySettings
from hmcvt_plant.driver import RAMP, STEP, TIP_IN
from hmcvt_plant.units import rad_s_to_rpm

__all__ = ["PROFILES", "STEPS_S", "step_effect_table"]

PEDAL = 0.5
STEPS_S = (0.005, 0.01, 0.02, 0.03, 0.06)
"""The communication steps compared: the divisors of the 60 ms controller period [s]."""

PROFILES: Mapping[str, Mapping[str, float | int]] = {
    "step": {"pedal.profile": STEP.value},
    "ramp": {
        "pedal.profile": RAMP.value,
        "pedal.ramp_opening": PEDAL,
        "pedal.ramp_start_time": 0.0,
        "pedal.ramp_rise_time": 2.0,
    },
    "tip-in": {
        "pedal.profile": TIP_IN.value,
        "pedal.tipin_opening": 0.8,
        "pedal.tipin_start_time": 0.0,
        "pedal.tipin_rise_time": 0.3,
        "pedal.tipin_hold_time": 2.0,
        "pedal.tipin_release_opening": 0.5,
        "pedal.tipin_release_time": 0.5,
    },
}
"""The pedal profiles, as overrides of the study's pedal source: each from 0 at t = 0 to
:data:`PEDAL` (the tip-in through 0.8); the plant starts, as in the study, at the governed
engine speed of :data:`PEDAL`."""


def _worst(got: StartMetrics, reference: StartMetrics) -> tuple[float, str]:
    """Return the largest relative difference of a float metric and its name."""
    worst, name = 0.0, "-"
    ref = reference.as_dict()
    for key, value in got.as_dict().items():
        base = ref[key]
        if not isinstance(value, float) or (math.isnan(value) and math.isnan(base)):
            continue
        diff = abs(value - base) / abs(base) if base != 0.0 else abs(value)
        if not diff <= worst:
            worst, name = diff, key
    return worst, name


def step_effect_table(fmus: Mapping[str, Path], steps_s: Sequence[float] = STEPS_S) -> str:
    """Return the Markdown table of the metrics per pedal profile and communication step."""
    lines = [
        "| pedal | step [ms] | start time [s] | drop [r/min] | peak jerk [m/s^3] "
        "| shift peak jerk [m/s^3] | largest relative difference from 5 ms |",
        "|---|---|---|---|---|---|---|",
    ]
    for profile, overrides in PROFILES.items():
        reference = None
        for h in steps_s:
            m = run_start(fmus, PEDAL, StudySettings(step_size_s=h), overrides=overrides).metrics
            reference = reference or m
            worst, name = _worst(m, reference)
            lines.append(
                f"| {profile} | {1000 * h:g} | {m.start_time_s:.3f} "
                f"| {rad_s_to_rpm(m.engine_speed_drop_rad_s):.2f} | {m.max_jerk_mps3:.3f} "
                f"| {m.shift_peak_jerk_mps3:.2f} | "
                + ("-" if worst == 0.0 else f"{worst:.1e} (`{name}`)")
                + " |"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table of docs/cosim.md, "Metrics and the communication step"."""
    parser = argparse.ArgumentParser(
        prog="python -m cosim.study.step_effect", description=main.__doc__
    )
    parser.add_argument("--fmu-dir", type=Path, default=None, help="folder of the three FMUs")
    args = parser.parse_args(argv)
    print(step_effect_table(find_fmus(args.fmu_dir)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
