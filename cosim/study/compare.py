"""Fuzzy vs ramp vs PI over drawbar pull, vehicle mass and pedal: the comparison of issue 9.

Every case is a full co-simulation of the three FMUs (:func:`cosim.study.runs.run_start`), with
the strategy and the plant's drawbar pull and mass set as FMU parameters. A stall is an
outcome of a run (:func:`cosim.study.runs.run_to_stall`), recorded with the metrics up to it.
``hmcvt compare`` runs it and writes the rows, the summary table and the figure.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from cosim.study.locate import find_fmus
from cosim.study.overrides import check_overrides
from cosim.study.results import ResultsFolder
from cosim.study.runs import check_pedals, run_start
from cosim.study.settings import PAPER_PEDALS, StudySettings
from cosim.study.strategies import strategies, strategy_override
from cosim.study.tables import aligned
from hmcvt_plant import default_params

__all__ = [
    "DRAWBAR_FACTORS",
    "MASS_FACTORS",
    "compare_strategies",
    "comparison_report",
    "comparison_summary",
    "least",
    "worst",
]

DRAWBAR_FACTORS = (0.8, 0.9, 1.0, 1.1, 1.2)
"""Drawbar pull of the cases relative to the calibrated default [1]."""
MASS_FACTORS = (0.8, 1.0, 1.2)
"""Vehicle mass of the cases relative to the default [1]."""

_DRAWBAR, _MASS = "plant.vehicle_drawbar_force", "plant.vehicle_mass"


def load_overrides(drawbar_factor: float, mass_factor: float) -> dict[str, float]:
    """Return the plant's drawbar pull and vehicle mass as factors of its defaults (SI)."""
    vehicle = default_params().vehicle
    return {_DRAWBAR: drawbar_factor * vehicle.drawbar_force, _MASS: mass_factor * vehicle.mass}


def compare_strategies(
    fmus: Mapping[str, Path],
    *,
    strategy_names: Sequence[str] | None = None,
    drawbar_factors: Sequence[float] = DRAWBAR_FACTORS,
    mass_factors: Sequence[float] = MASS_FACTORS,
    pedals: Sequence[float] = PAPER_PEDALS,
    settings: StudySettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every strategy on every (drawbar, mass, pedal) case; return one row per run.

    Parameters
    ----------
    fmus : mapping of str to Path
        The study's FMUs (:func:`cosim.study.locate.find_fmus`).
    strategy_names : sequence of str or None
        Names of :func:`cosim.study.strategies.strategies`; None: all.
    drawbar_factors, mass_factors : sequence of float, > 0
        Drawbar pull and vehicle mass relative to the plant's defaults [1].
    pedals : sequence of float within [0, 1]
    settings : StudySettings or None
        None: :meth:`StudySettings.settled` (each run ends when its start completes or
        stalls, within 60 s, at the coupling step).
    progress : callable or None
        Called with one line per finished run.

    Returns
    -------
    list of dict
        ``strategy``, ``drawbar_factor``, ``mass_factor``, the keys of
        :meth:`cosim.study.metrics.StartMetrics.display` (with ``stalled`` and ``stall_time_s``;
        after a stall the metrics are those up to it).
    """
    settings = settings or StudySettings.settled()
    names = list(strategies() if strategy_names is None else strategy_names)
    for name in names:
        strategy_override(name)  # refuses unknown names
    pedals = check_pedals(pedals)
    cases = list(itertools.product(names, drawbar_factors, mass_factors, pedals))
    overrides = {
        case: {**strategy_override(case[0]), **load_overrides(*case[1:3])} for case in cases
    }
    for values in overrides.values():
        check_overrides(values)  # every case checked before the first run
    rows = []
    for k, case in enumerate(cases, 1):
        name, drawbar, mass, pedal = case
        row = {"strategy": name, "drawbar_factor": drawbar, "mass_factor": mass}
        row |= run_start(fmus, pedal, settings, overrides=overrides[case]).metrics.display()
        rows.append(row)
        if progress is not None:
            state = "stall" if row["stalled"] else "ok"
            case = f"{name}, drawbar x{drawbar:g}, mass x{mass:g}, pedal {100 * pedal:g} %"
            progress(f"[{k}/{len(cases)}] {case}: {state}")
    return rows


def _nominal(rows: Sequence[dict], strategy: str, pedal: float) -> dict | None:
    for r in rows:
        if (r["strategy"], r["drawbar_factor"], r["mass_factor"], r["pedal"]) == (
            strategy,
            1.0,
            1.0,
            pedal,
        ):
            return r
    return None


def worst(values: Iterable[float | None]) -> float:
    """Return the largest finite value (None and NaN left out), NaN if there is none."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return max(finite) if finite else math.nan


def least(values: Iterable[float | None]) -> float:
    """Return the smallest finite value (None and NaN left out), NaN if there is none."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return min(finite) if finite else math.nan


def comparison_summary(rows: Sequence[dict]) -> str:
    """Return the summary table: per strategy stalls, completions, worst drop and time.

    Columns: runs; stalls; completed starts (ending in HM1); worst engine speed drop over the
    runs without a stall and over completed starts [r/min]; the drop at +10 % drawbar
    relative to the nominal drop, per pedal [1]; the worst completed start time [s]; the
    peak jerk of the runs without a stall [m/s^3]; of the runs that shifted, the least output
    torque kept in the shift (``torque_interruption_ratio``) [1], the largest shift jerk
    [m/s^3] and shift engine speed drop [r/min], and the most slip energy of c0 + c1 [J].
    """
    pedals = sorted({r["pedal"] for r in rows})
    head = ["strategy", "runs", "stalls", "done", "worst drop", "worst drop done"]
    head += [f"+10% x nom. {100 * p:g}%" for p in pedals] + ["worst start", "peak jerk"]
    head += ["torque kept", "shift jerk", "shift drop", "slip energy"]
    units = ["", "", "", "", "[r/min]", "[r/min]", *[""] * len(pedals), "[s]", "[m/s^3]"]
    units += ["", "[m/s^3]", "[r/min]", "[J]"]
    lines = [head, units]
    for name in dict.fromkeys(r["strategy"] for r in rows):
        mine = [r for r in rows if r["strategy"] == name]
        ran = [r for r in mine if not r["stalled"]]
        done = [r for r in ran if r["start_complete"]]
        shifted = [r for r in ran if r["shift_start_s"] is not None]
        ratios = []
        for p in pedals:
            nominal = _nominal(rows, name, p)
            heavy = [
                r
                for r in mine
                if r["pedal"] == p and r["mass_factor"] == 1.0 and r["drawbar_factor"] == 1.1
            ]
            ok = nominal and heavy and not (nominal["stalled"] or heavy[0]["stalled"])
            ratio = (
                heavy[0]["engine_speed_drop_rpm"] / nominal["engine_speed_drop_rpm"] if ok else None
            )
            ratios.append("-" if ratio is None else f"{ratio:.2f}")
        lines.append(
            [
                name,
                str(len(mine)),
                str(sum(r["stalled"] for r in mine)),
                str(len(done)),
                f"{worst([r['engine_speed_drop_rpm'] for r in ran]):.1f}",
                f"{worst([r['engine_speed_drop_rpm'] for r in done]):.1f}",
                *ratios,
                f"{worst([r['start_time_s'] for r in done]):.2f}",
                f"{worst([r['max_jerk_mps3'] for r in ran]):.2f}",
                f"{least([r['torque_interruption_ratio'] for r in shifted]):.2f}",
                f"{worst([r['shift_peak_jerk_mps3'] for r in shifted]):.1f}",
                f"{worst([r['shift_engine_speed_drop_rpm'] for r in shifted]):.1f}",
                f"{worst([r['slip_energy_c0_j'] + r['slip_energy_c1_j'] for r in shifted]):.0f}",
            ]
        )
    return aligned(lines)


def comparison_report(
    *,
    out_dir: str | Path = "results/compare",
    fmu_dir: str | Path | None = None,
    strategy_names: Sequence[str] | None = None,
    drawbar_factors: Sequence[float] = DRAWBAR_FACTORS,
    mass_factors: Sequence[float] = MASS_FACTORS,
    pedals: Sequence[float] = PAPER_PEDALS,
    settings: StudySettings | None = None,
    plots: bool = True,
    as_json: bool = False,
    progress: Callable[[str], None] | None = None,
) -> str:
    """Run :func:`compare_strategies`, write ``compare.json`` (and ``compare.png``), report.

    The folder is a :class:`cosim.study.results.ResultsFolder`; the figure is
    :func:`cosim.study.plots.comparison_figure`. Returns the summary table
    (:func:`comparison_summary`), or the rows as JSON.
    """
    folder = ResultsFolder(out_dir)  # a bad folder is refused before the runs
    rows = compare_strategies(
        find_fmus(fmu_dir),
        strategy_names=strategy_names,
        drawbar_factors=drawbar_factors,
        mass_factors=mass_factors,
        pedals=pedals,
        settings=settings,
        progress=progress,
    )
    folder.write_json("compare.json", rows)
    if plots:
        # lazy: start-up time (matplotlib); the CLI's parser imports this module
        from cosim.study.plots import comparison_figure

        folder.save_figure("compare.png", comparison_figure(rows))
    folder.commit()
    return json.dumps(rows, indent=2) if as_json else comparison_summary(rows)
