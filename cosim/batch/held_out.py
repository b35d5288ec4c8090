"""Tuned laws compared on held-out scenarios (``hmcvt compare --held-out N``, docs/tune.md).

The scenarios are drawn, not gridded, and lie around and beyond the tuning's cases: a Latin
hypercube (:class:`scipy.stats.qmc.LatinHypercube`, seeded) over pedal 25-75 %, drawbar pull
and vehicle mass 0.8-1.2 x the defaults, and a draft that rises after breakaway (0-2 kN over
2-10 m from the start, docs/plant.md 12); a third of them each take a pedal step, a ramp
(0.5-3 s to the opening) or a tip-in (pressed 15-30 % further 2-6 s into the start, held
1-3 s, released back). Every law runs every scenario through the batch engine of ``hmcvt
sweep`` (:func:`cosim.batch.runner.run_scenarios`), each run ending when its start completes
or stalls within the stop time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.batch.options import BatchOptions
from cosim.batch.runner import run_scenarios
from cosim.batch.scenarios import PEDAL, check_scenarios
from cosim.batch.tune import PAPER_TARGET, target_start_s
from cosim.errors import ConfigurationError
from cosim.study.compare import least, load_overrides, worst
from cosim.study.overrides import read_overrides
from cosim.study.results import ResultsFolder
from cosim.study.settings import StudySettings
from cosim.study.strategies import STRATEGY_PARAMETER, strategy_override
from cosim.study.tables import aligned
from fuzzy_ctrl.strategies import STRATEGIES
from hmcvt_plant import default_params
from hmcvt_plant.driver import PROFILE_NAMES, RAMP, STEP, TIP_IN, Profile
from hmcvt_plant.units import rad_s_to_rpm

__all__ = [
    "HELD_OUT_SETTINGS",
    "PROFILES",
    "Law",
    "held_out_points",
    "held_out_report",
    "held_out_summary",
    "law_of_file",
    "run",
    "summary_table",
]

HELD_OUT_SETTINGS = StudySettings.settled()
"""Each run communicates at the coupling step and ends when its start completes or stalls,
within 60 s."""

PROFILES = ("step", "ramp", "tipin")
"""The pedal profiles of the scenarios, in turn."""


@dataclass(frozen=True)
class Law:
    """A strategy and the parameters it runs with (a tuned parameter file's, or none)."""

    label: str  #: its name in the results (``fuzzy tuned``)
    strategy: str  #: ``fuzzy``, ``ramp`` or ``pi``
    parameters: tuple[tuple[str, Any], ...] = ()  #: ``("controller.name", value)``

    def overrides(self) -> dict[str, Any]:
        """Return the law's FMU parameters: the strategy's code, then its parameters."""
        return {**strategy_override(self.strategy), **dict(self.parameters)}


def law_of_file(path: str | Path) -> Law:
    """Return the law of a tuned parameter file (``hmcvt tune``'s ``chosen.txt``).

    Its strategy is the file's ``controller.control_strategy``; the label ``<strategy> tuned``.
    """
    found = read_overrides(path)
    code = found.get(STRATEGY_PARAMETER)
    names = {str(int(s.code)): s.name for s in STRATEGIES}
    if code not in names:
        raise ConfigurationError(
            [
                f"{path}: a tuned parameter file names its strategy ({STRATEGY_PARAMETER} = "
                f"{' | '.join(names)}), got {code!r}"
            ]
        )
    rest = tuple((k, v) for k, v in found.items() if k != STRATEGY_PARAMETER)
    return Law(f"{names[code]} tuned", names[code], rest)


def held_out_points(n: int, seed: int = 1) -> list[dict[str, Any]]:
    """Return `n` held-out scenarios as parameter points (``pedal`` and FMU parameters).

    Parameters
    ----------
    n : int, >= 3
        Scenarios; scenario k takes the profile ``PROFILES[k % 3]``.
    seed : int
        Of the Latin hypercube (another seed than the tuner's 0 by default).
    """
    if isinstance(n, bool) or not (isinstance(n, int) and n >= 3):
        raise ConfigurationError([f"held-out scenarios must be an integer >= 3, got {n!r}"])
    from scipy.stats import qmc  # lazy: start-up time

    u = qmc.LatinHypercube(d=8, seed=seed).random(n)
    points = []
    for k, (p, d, m, f, s, a, b, c) in enumerate(u):
        pedal = 0.25 + 0.5 * p
        point: dict[str, Any] = {
            PEDAL: round(pedal, 4),
            **load_overrides(0.8 + 0.4 * d, 0.8 + 0.4 * m),
        }
        point["plant.vehicle_draft_rise_force"] = 2000.0 * f
        point["plant.vehicle_draft_rise_distance"] = 2.0 + 8.0 * s
        profile = PROFILES[k % len(PROFILES)]
        if profile == "ramp":
            point |= {
                "pedal.profile": RAMP.value,
                "pedal.ramp_opening": point[PEDAL],
                "pedal.ramp_start_time": 0.0,
                "pedal.ramp_rise_time": 0.5 + 2.5 * a,
            }
        elif profile == "tipin":
            point |= {
                "pedal.profile": TIP_IN.value,
                "pedal.initial_opening": point[PEDAL],
                "pedal.tipin_opening": min(1.0, point[PEDAL] + 0.15 + 0.15 * b),
                "pedal.tipin_start_time": 2.0 + 4.0 * a,
                "pedal.tipin_hold_time": 1.0 + 2.0 * c,
                "pedal.tipin_release_opening": point[PEDAL],
            }
        else:
            point["pedal.profile"] = STEP.value
        points.append(point)
    return points


def run(
    laws: Sequence[Law],
    points: Sequence[Mapping[str, Any]],
    settings: StudySettings = HELD_OUT_SETTINGS,
    options: BatchOptions | None = None,
) -> Any:
    """Run every law on every point as one batch; return the table (``law`` column first)."""
    if not laws:
        raise ConfigurationError(["no law to compare"])
    runs = [{**point, **law.overrides()} for law in laws for point in points]
    names = list(dict.fromkeys(k for r in runs for k in r))  # a profile's own columns
    table, _ = run_scenarios(check_scenarios(runs), settings, names=names, options=options)
    table.insert(0, "law", [laws[i // len(points)].label for i in table["scenario"]])
    table.insert(1, "profile", [_profile(points[i % len(points)]) for i in table["scenario"]])
    return table


def _profile(point: Mapping[str, Any]) -> str:
    return PROFILE_NAMES[Profile(point["pedal.profile"])]


def held_out_summary(table: Any) -> list[dict[str, Any]]:
    """Return per law: runs, completed starts, stalls, the worst drop of the runs without a
    stall and of the completed starts [r/min], the stall margin (least minimum engine speed
    over the stall speed) [1], the start-time error of the completed step starts against the
    paper's curve (RMS and worst, relative) [1], and the worst peak jerk [m/s^3]."""
    stall_rpm = rad_s_to_rpm(default_params().engine.stall_speed)
    summary = []
    for label in dict.fromkeys(table["law"]):
        rows = table[table["law"] == label]
        ok = rows["error"] == ""
        ran = ok & (rows["stalled"] != 1.0)
        done = ran & (rows["start_complete"] == 1.0)
        steps = rows[done & (rows["profile"] == "step")]
        targets = [target_start_s(PAPER_TARGET, p) for p in steps[PEDAL]]
        errors = [(t - g) / g for t, g in zip(steps["start_time_s"], targets, strict=True)]
        summary.append(
            {
                "law": label,
                "runs": len(rows),
                "completed": int(done.sum()),
                "stalls": int((rows["stalled"] == 1.0).sum()),
                "failed_runs": int((~ok).sum()),
                "worst_drop_rpm": worst(rows["engine_speed_drop_rpm"][ran]),
                "worst_drop_completed_rpm": worst(rows["engine_speed_drop_rpm"][done]),
                "stall_margin": least(rows["min_engine_speed_rpm"][ok]) / stall_rpm,
                "start_time_error_rms": math.sqrt(np.mean(np.square(errors)))
                if errors
                else math.nan,
                "start_time_error_worst": max(map(abs, errors)) if errors else math.nan,
                "worst_jerk_mps3": worst(rows["max_jerk_mps3"][ran]),
            }
        )
    return summary


_COLUMNS = (
    ("law", "", "{}"),
    ("runs", "", "{}"),
    ("completed", "", "{}"),
    ("stalls", "", "{}"),
    ("worst_drop_rpm", "[r/min]", "{:.1f}"),
    ("worst_drop_completed_rpm", "[r/min]", "{:.1f}"),
    ("stall_margin", "[1]", "{:.2f}"),
    ("start_time_error_rms", "[%]", "{:.1%}"),
    ("start_time_error_worst", "[%]", "{:.1%}"),
    ("worst_jerk_mps3", "[m/s^3]", "{:.2f}"),
)


def summary_table(summary: Sequence[Mapping[str, Any]]) -> str:
    """Return :func:`held_out_summary` as a text table, one line per law."""
    lines = [[c for c, _, _ in _COLUMNS], [u for _, u, _ in _COLUMNS]]
    for row in summary:
        lines.append(
            ["-" if row[c] is None else f.format(row[c]).replace("%", "") for c, _, f in _COLUMNS]
        )
    return aligned(lines)


def held_out_report(
    laws: Sequence[Law],
    n: int,
    out_dir: str | Path,
    *,
    seed: int = 1,
    settings: StudySettings = HELD_OUT_SETTINGS,
    options: BatchOptions | None = None,
) -> dict[str, Any]:
    """Run the laws on `n` held-out scenarios; write ``held_out.csv`` (a row per run) and
    ``held_out.json`` (what this returns: the summary, the distinct errors of failed runs,
    the laws and the scenarios) into `out_dir`."""
    folder = ResultsFolder(out_dir)  # a bad folder is refused before the runs
    points = held_out_points(n, seed)
    table = run(laws, points, settings, options)
    result = {
        "schema_version": 1,
        "seed": seed,
        "stop_time_s": settings.stop_time_s,
        "summary": [{k: _plain(v) for k, v in row.items()} for row in held_out_summary(table)],
        "errors": sorted(set(table["error"]) - {""}),
        "laws": [{"label": w.label, "overrides": w.overrides()} for w in laws],
        "scenarios": [{k: _plain(v) for k, v in p.items()} for p in points],
    }
    folder.write_json("held_out.json", result)
    folder.write_text("held_out.csv", table.to_csv(index=False))
    folder.commit()
    return result


def _plain(value: Any) -> Any:
    """Return a JSON value: numpy scalars as Python ones, NaN as None."""
    value = value.item() if isinstance(value, np.generic) else value
    return None if isinstance(value, float) and not math.isfinite(value) else value
