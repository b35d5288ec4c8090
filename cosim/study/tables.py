"""The study's rows and tables: summary rows, --json rows, the comparison with the paper."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from cosim.study.metrics import StartMetrics, intention_series
from cosim.study.profiles import profile_tag
from cosim.study.settings import PAPER_RESULTS

__all__ = [
    "JSON_SCHEMA_VERSION",
    "aligned",
    "comparison_table",
    "json_rows",
    "summary_rows",
]


def summary_rows(metrics: Sequence[StartMetrics]) -> list[dict[str, float | bool | None]]:
    """Return one JSON-ready dict per run, in display units, with the paper's values.

    The keys of :meth:`StartMetrics.display` plus ``paper_start_time_s`` and
    ``paper_engine_speed_drop_rpm`` (None where the paper has no value).
    """
    rows = []
    for m in metrics:
        paper = (None, None)
        if not profile_tag(m.pedal, m.pedal_profile, m.pedal_profile_parameters):
            paper = PAPER_RESULTS.get(round(m.pedal, 6), paper)  # the paper's starts: steps
        rows.append(
            m.display() | {"paper_start_time_s": paper[0], "paper_engine_speed_drop_rpm": paper[1]}
        )
    return rows


JSON_SCHEMA_VERSION = 3
"""Version of the rows of ``hmcvt simulate --json`` and ``metrics.json`` (their keys:
docs/cosim.md); raised when a key changes its meaning or is removed."""


def json_rows(
    metrics: Sequence[StartMetrics],
    provenances: Sequence[Mapping[str, object]],
    recordings: Sequence[np.ndarray] | None = None,
) -> list[dict[str, object]]:
    """Return the rows of ``hmcvt simulate --json`` and ``metrics.json``, one per run.

    ``schema_version`` (:data:`JSON_SCHEMA_VERSION`), the keys of :func:`summary_rows`,
    with the runs' `recordings` ``intention`` (the driving intention over the run,
    :func:`cosim.study.metrics.intention_series`) and ``provenance`` (the run's
    :func:`cosim.study.provenance.provenance`).
    """
    rows = []
    for k, (row, made) in enumerate(zip(summary_rows(metrics), provenances, strict=True)):
        series = {} if recordings is None else {"intention": intention_series(recordings[k])}
        rows.append(
            {"schema_version": JSON_SCHEMA_VERSION, **row, **series, "provenance": dict(made)}
        )
    return rows


def aligned(lines: Sequence[Sequence[str]]) -> str:
    """Return rows of cells as text, each column right-aligned to its widest cell."""
    widths = [max(len(line[i]) for line in lines) for i in range(len(lines[0]))]
    return "\n".join(
        "  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in lines
    )


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


_INCOMPLETE = "n/c"  # the start is not complete: no start time, no comparison with the paper


def _err(row: dict, sim: str, paper: str) -> str:
    if not row["start_complete"]:
        return _INCOMPLETE
    if row[sim] is None or row[paper] is None:
        return "-"
    return f"{100.0 * (row[sim] - row[paper]) / row[paper]:+.1f}%"


def _pedal_cell(row: Mapping[str, object]) -> str:
    tag = profile_tag(row["pedal"], row["pedal_profile"], row["pedal_profile_parameters"])
    return f"{100 * row['pedal']:g}" + (f" {tag}" if tag else "")


# (header, unit, width, cell from a summary row)
_COLUMNS = (
    ("pedal", "[%]", 5, _pedal_cell),
    ("start", "paper [s]", 9, lambda r: _fmt(r["paper_start_time_s"], ".1f")),
    ("start", "sim [s]", 8, lambda r: _start_cell(r)),
    ("start", "error", 7, lambda r: _err(r, "start_time_s", "paper_start_time_s")),
    ("drop", "paper [r/min]", 13, lambda r: _fmt(r["paper_engine_speed_drop_rpm"], ".0f")),
    ("drop", "sim [r/min]", 11, lambda r: _fmt(r["engine_speed_drop_rpm"], ".1f")),
    ("drop", "error", 7, lambda r: _err(r, "engine_speed_drop_rpm", "paper_engine_speed_drop_rpm")),
    ("peak jerk", "[m/s^3]", 9, lambda r: _fmt(r["max_jerk_mps3"], ".2f")),
    ("peak dp", "[MPa]", 7, lambda r: _fmt(r["max_pressure_difference_mpa"], ".2f")),
    ("HM0 end", "[s]", 7, lambda r: _fmt(r["hm0_end_time_s"], ".2f")),
    ("min engine", "[r/min]", 10, lambda r: _fmt(r["min_engine_speed_rpm"], ".0f")),
    ("E range", "[-5..5]", 12, lambda r: _span(r["deviation_min"], r["deviation_max"])),
    ("rules", "fired", 5, lambda r: str(len(r["rules_fired"]))),
    ("shift", "[s]", 11, lambda r: _shift_span(r["shift_start_s"], r["shift_end_s"])),
    (
        "slip c0+c1",
        "[J]",
        10,
        lambda r: _fmt(_sum(r["slip_energy_c0_j"], r["slip_energy_c1_j"]), ".0f"),
    ),
    ("torque", "kept", 6, lambda r: _fmt(r["torque_interruption_ratio"], ".2f")),
    ("peak acc", "[m/s^2]", 8, lambda r: _fmt(r["peak_acceleration_mps2"], ".2f")),
    ("shift jerk", "[m/s^3]", 10, lambda r: _fmt(r["shift_peak_jerk_mps3"], ".1f")),
    ("shift drop", "[r/min]", 10, lambda r: _fmt(r["shift_engine_speed_drop_rpm"], ".0f")),
    ("end", "mode", 4, lambda r: r["end_mode"] or "-"),
)


def _sum(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None else a + b


def _shift_span(start: float | None, end: float | None) -> str:
    if start is None:
        return "-"
    return f"{start:.2f}.." + ("" if end is None else f"{end:.2f}")


def _start_cell(row: dict) -> str:
    if row["stalled"]:
        return _STALLED
    return _fmt(row["start_time_s"], ".2f") if row["start_complete"] else _INCOMPLETE


_STALLED = "stall"  # the engine stalled: the run ended there, the metrics are up to the stall


def _span(low: float | None, high: float | None) -> str:
    return "-" if low is None or high is None else f"{low:+.2f}..{high:+.2f}"


def comparison_table(metrics: Sequence[StartMetrics]) -> str:
    """Return the paper-vs-simulation table as aligned text.

    Columns: pedal [%] (with the :func:`profile_tag` of a profile other than the study's
    step, ``50 ramp0to60``: the paper's values are for its steps only); start time paper /
    simulation / error [s]; engine speed drop paper / simulation / error [r/min]; peak jerk
    [m/s^3]; peak dp [MPa]; time to the HM0 end (c0 release) [s]; minimum engine speed
    [r/min]; the range of the controller's deviation E; the number of Table 1 rules fired;
    the shift: its span [s], the slip energy of c0 and c1 [J], the output torque kept
    (``torque_interruption_ratio``), the peak acceleration [m/s^2] (over the run), the
    shift's peak jerk [m/s^3] and engine speed drop [r/min], and how the run ended.
    A start that did not complete shows ``n/c``, one whose engine stalled ``stall`` and a
    line with the stall time.
    """
    rows = summary_rows(metrics)
    cells = [[cell(row) for *_, cell in _COLUMNS] for row in rows]
    widths = [max([w, *(len(c[k]) for c in cells)]) for k, (_, _, w, _) in enumerate(_COLUMNS)]
    lines = [
        "  ".join(h.rjust(w) for (h, *_), w in zip(_COLUMNS, widths, strict=True)),
        "  ".join(u.rjust(w) for (_, u, *_), w in zip(_COLUMNS, widths, strict=True)),
        *("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in cells),
    ]
    if not all(r["start_complete"] or r["stalled"] for r in rows):
        lines.append(
            f"{_INCOMPLETE}: start not complete within the run: it does not end in HM1 (end mode; "
            "no start time to compare)"
        )
    for row in rows:
        if row["stalled"]:
            lines.append(
                f"{_STALLED}: at pedal {100 * row['pedal']:g} % the engine stalled at "
                f"{row['stall_time_s']:.2f} s; the run ended there, its metrics are up to the stall"
            )
    return "\n".join(lines)
