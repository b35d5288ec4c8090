"""What a tuning writes: every trial, the feasible Pareto front, its figure, the compromise."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cosim.exchange.ssv import write_ssv
from cosim.study.overrides import write_overrides
from cosim.study.strategies import strategy_override
from fuzzy_ctrl.strategies import Strategy
from hmcvt_ports.files import replace_atomically

__all__ = ["OBJECTIVES", "TuneResult", "compromise", "pareto_front", "write_outputs"]

OBJECTIVES = ("start_time_error", "start_time_spread", "worst_drop_rpm", "worst_jerk_mps3")
"""Minimised: the RMS relative error of the start time against the target at nominal load and
mass; the largest relative spread of the start time over the other cases of a pedal; the
largest engine speed drop [r/min]; the largest peak jerk of a start [m/s^3]."""


@dataclass(frozen=True)
class TuneResult:
    """What a tuning found: every trial, the feasible Pareto front, the chosen compromise."""

    trials: list[dict[str, Any]]
    pareto: list[dict[str, Any]]
    chosen: dict[str, Any] | None
    seconds: float
    files: dict[str, Path] = field(default_factory=dict)


def pareto_front(scores: np.ndarray) -> np.ndarray:
    """Return the indices of the rows of ``scores`` (minimised) that no other row dominates."""
    keep = []
    for i, row in enumerate(scores):
        dominated = np.any(np.all(scores <= row, axis=1) & np.any(scores < row, axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, dtype=int)


def compromise(scores: np.ndarray, max_start_error: float | None = None) -> int:
    """Return the row of a front closest to its ideal point, each objective scaled to [0, 1].

    With `max_start_error` only the rows whose start-time error (column 0) is at most that are
    candidates (scaled among themselves), when there are any: the tuning's target first.
    """
    rows = np.arange(len(scores))
    if max_start_error is not None and np.any(scores[:, 0] <= max_start_error):
        rows = rows[scores[:, 0] <= max_start_error]
    mine = scores[rows]
    low, high = mine.min(axis=0), mine.max(axis=0)
    scaled = (mine - low) / np.where(high > low, high - low, 1.0)
    return int(rows[np.argmin(np.linalg.norm(scaled, axis=1))])


def write_outputs(
    study: Any, law: Strategy, out: Path, seconds: float, max_start_error: float | None = None
) -> TuneResult:
    """Write the files of a tuning of ``law`` into ``out``; return its :class:`TuneResult`.

    The compromise is :func:`compromise` of the front with `max_start_error`.
    """
    import optuna  # lazy: optional extra tune

    trials = [
        {
            "trial": t.number,
            "parameters": dict(t.user_attrs["parameters"]),
            "objectives": dict(zip(OBJECTIVES, t.values, strict=True)),
            "failed": int(t.user_attrs["failed"]),
            "errors": list(t.user_attrs.get("errors", [])),
        }
        for t in study.trials
        if t.state == optuna.trial.TrialState.COMPLETE
    ]
    feasible = [t for t in trials if t["failed"] == 0]
    pareto, chosen = [], None
    if feasible:
        scores = np.array([[t["objectives"][k] for k in OBJECTIVES] for t in feasible])
        front = pareto_front(scores)
        pareto = [feasible[i] for i in front]
        chosen = pareto[compromise(scores[front], max_start_error)]
    names = [t.name for t in law.tunable]
    files = {"journal": out / "study.journal", "trials": out / "trials.csv"}
    _write_csv(files["trials"], trials, names)
    files["pareto"] = _write_csv(out / "pareto.csv", pareto, names)
    files["figure"] = _figure(out / "pareto.png", trials, pareto, chosen)
    if chosen is not None:
        values = {**strategy_override(law.name)}
        values |= {f"controller.{k}": v for k, v in chosen["parameters"].items()}
        note = f"hmcvt tune --strategy {law.name}: trial {chosen['trial']}, the compromise"
        files["parameter_file"] = write_overrides(out / "chosen.txt", values, [note])
        files["ssv"] = write_ssv(out / "chosen.ssv", values, f"tuned_{law.name}")
    return TuneResult(trials, pareto, chosen, seconds, files)


def _write_csv(path: Path, rows: list[dict[str, Any]], names: list[str]) -> Path:
    header = ["trial", *names, *OBJECTIVES, "failed"]

    def write(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(header)
            for r in rows:
                w.writerow(
                    [r["trial"], *(repr(r["parameters"][n]) for n in names)]
                    + [repr(r["objectives"][k]) for k in OBJECTIVES]
                    + [r["failed"]]
                )

    replace_atomically(path, write)
    return path


def _figure(path: Path, trials: list, pareto: list, chosen: dict | None) -> Path:
    import matplotlib  # lazy: start-up time

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: start-up time

    fig, ax = plt.subplots(figsize=(6.4, 4.8))

    def xy(rows: list) -> tuple[list, list]:
        return (
            [100 * r["objectives"]["start_time_error"] for r in rows],
            [r["objectives"]["worst_drop_rpm"] for r in rows],
        )

    ax.scatter(*xy([t for t in trials if t["failed"]]), marker="x", c="0.7", label="infeasible")
    ax.scatter(*xy([t for t in trials if not t["failed"]]), c="0.5", s=12, label="feasible")
    ax.scatter(*xy(pareto), c="C0", s=30, label="Pareto front (4 objectives)")
    if chosen is not None:
        ax.scatter(*xy([chosen]), marker="*", c="C3", s=160, label="chosen compromise")
    ax.set_xlabel("start time error at nominal load [%] (RMS over the pedals)")
    ax.set_ylabel("worst engine speed drop [r/min]")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    replace_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))
    plt.close(fig)
    return path
