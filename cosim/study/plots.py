"""Figures of the start-up study (matplotlib, Agg canvas); axis labels carry units."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cosim.engine.system import CONTROLLER, PEDAL, PLANT
from fuzzy_ctrl import StartController
from hmcvt_plant import Plant
from hmcvt_plant.driver import PORTS as PEDAL_PORTS
from hmcvt_plant.units import m_s_to_kmh, pa_to_mpa, rad_s_to_rpm

__all__ = [
    "FIGURES",
    "SHIFT_FIGURES",
    "SHIFT_WINDOW_S",
    "comparison_figure",
    "labelled_runs",
    "signal_figure",
    "study_figures",
]

_P, _C = Plant.ports, StartController.ports


def _identity(x: np.ndarray) -> np.ndarray:
    return x


def _percent(x: np.ndarray) -> np.ndarray:
    return 100.0 * np.asarray(x)


FIGURES: dict[str, tuple[str, str, Callable[[np.ndarray], np.ndarray], str, str | None]] = {
    "fig4_output_speed": (
        f"{PLANT}.{_P.output_speed.name}",
        "output shaft speed [r/min]",
        rad_s_to_rpm,
        "Output shaft speed through the start and the HM0 -> HM1 shift (paper Fig. 4)",
        None,
    ),
    "fig5_engine_speed": (
        f"{PLANT}.{_P.engine_speed.name}",
        "engine speed [r/min]",
        rad_s_to_rpm,
        "Engine speed through the start and the HM0 -> HM1 shift (paper Fig. 5)",
        None,
    ),
    _P.sigma.name: (
        f"{PLANT}.{_P.sigma.name}",
        "pump displacement ratio sigma [-]",
        _identity,
        "Pump displacement ratio (solid) and command sigma_cmd (dashed)",
        f"{CONTROLLER}.{_C.sigma_cmd.name}",
    ),
    _P.pressure_difference.name: (
        f"{PLANT}.{_P.pressure_difference.name}",
        "pressure difference p_H - p_L [MPa]",
        pa_to_mpa,
        "Hydrostatic pressure difference",
        None,
    ),
    _P.vehicle_speed.name: (
        f"{PLANT}.{_P.vehicle_speed.name}",
        "vehicle speed [km/h]",
        m_s_to_kmh,
        "Vehicle speed",
        None,
    ),
    PEDAL_PORTS.pedal.name: (
        f"{PEDAL}.{PEDAL_PORTS.pedal.name}",
        "accelerator pedal opening [%]",
        _percent,
        "Accelerator pedal (the pedal source's profile or trace)",
        None,
    ),
    _C.intention.name: (
        f"{CONTROLLER}.{_C.intention.name}",
        "driving intention I [0..8]",
        _identity,
        "Driving intention I of the controller, from the pedal and its rate",
        None,
    ),
}
"""File stem -> (column, y label with unit, conversion from SI, title, dashed column or None)."""

SHIFT_FIGURES: dict[str, tuple[str, str, Callable[[np.ndarray], np.ndarray], str, str | None]] = {
    "clutch_pressure": (
        f"{PLANT}.{_P.c1_pressure.name}",
        "clutch piston pressure [MPa]",
        pa_to_mpa,
        "Clutch pressures in the shift: c1 (solid) and c0 (dashed)",
        f"{PLANT}.{_P.c0_pressure.name}",
    ),
    _P.output_torque.name: (
        f"{PLANT}.{_P.output_torque.name}",
        "output shaft torque [N*m]",
        _identity,
        "Torque on the output shaft (the torque hole of the shift)",
        None,
    ),
    "shift_acceleration": (
        f"{PLANT}.{_P.vehicle_acceleration.name}",
        "vehicle acceleration [m/s^2]",
        _identity,
        "Vehicle acceleration in the shift",
        None,
    ),
}
"""Figures of the shift, as :data:`FIGURES`, against the time from each run's shift start
(``plant.shift_start_time``) over :data:`SHIFT_WINDOW_S`."""

SHIFT_WINDOW_S = (-0.5, 1.5)
"""The span of a shift figure around the shift start [s]."""


def labelled_runs(runs: Iterable[Any]) -> list[tuple[str, np.ndarray]]:
    """Return ``(label, recording)`` pairs from study results or such pairs.

    Parameters
    ----------
    runs : iterable
        :class:`cosim.study.settings.StudyResult` objects (their ``label`` and ``recording``) or
        ``(label, recording)`` pairs; a recording is a structured array with ``time``.
    """
    pairs = []
    for run in runs:
        label, recording = (run.label, run.recording) if hasattr(run, "recording") else run
        pairs.append((str(label), recording))
    return pairs


def signal_figure(runs: Iterable[Any], stem: str) -> Figure:
    """Return the figure of one signal of :data:`FIGURES` or :data:`SHIFT_FIGURES`.

    One labelled line per run; a shift figure shows each run that shifted against the
    time from its shift start, over :data:`SHIFT_WINDOW_S`.

    Parameters
    ----------
    runs : iterable
        Study results or ``(label, recording)`` pairs (:func:`labelled_runs`).
    stem : str
        A key of :data:`FIGURES` or :data:`SHIFT_FIGURES`.

    Returns
    -------
    matplotlib.figure.Figure
        On its own Agg canvas (independent of pyplot's global state); save it with
        ``fig.savefig(path)`` or show it in a notebook.
    """
    shift = stem in SHIFT_FIGURES
    if not (shift or stem in FIGURES):
        raise ValueError(f"figure {stem!r} is not one of {sorted({*FIGURES, *SHIFT_FIGURES})}")
    column, ylabel, convert, title, dashed = (SHIFT_FIGURES if shift else FIGURES)[stem]
    fig = Figure(figsize=(7.0, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for label, rec in labelled_runs(runs):
        t, keep = rec["time"], slice(None)
        if shift:
            start = float(rec[f"{PLANT}.{_P.shift_start_time.name}"][-1])
            if start < 0.0:  # no shift in this run
                continue
            t = t - start
            keep = (t >= SHIFT_WINDOW_S[0]) & (t <= SHIFT_WINDOW_S[1])
        (line,) = ax.plot(t[keep], convert(rec[column][keep]), label=label)
        if dashed is not None:
            ax.plot(
                t[keep],
                convert(rec[dashed][keep]),
                linestyle="--",
                color=line.get_color(),
                linewidth=0.8,
            )
    ax.set_xlabel("time from the shift start [s]" if shift else "time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if ax.lines:
        ax.legend()
    fig.tight_layout()
    return fig


def study_figures(runs: Iterable[Any]) -> dict[str, Figure]:
    """Return every figure of :data:`FIGURES` and :data:`SHIFT_FIGURES` for these runs, by stem."""
    pairs = labelled_runs(runs)
    return {stem: signal_figure(pairs, stem) for stem in (*FIGURES, *SHIFT_FIGURES)}


def comparison_figure(rows: Sequence[dict]) -> Figure:
    """Return the engine speed drop against the drawbar pull (nominal mass), per strategy.

    The rows are those of :func:`cosim.study.compare.compare_strategies`.

    One panel per pedal opening; a cross marks a stall, an open marker a start that did
    not complete.
    """
    pedals = sorted({r["pedal"] for r in rows})
    fig = Figure(figsize=(4.0 * len(pedals), 3.8))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(pedals), squeeze=False)[0]
    for ax, pedal in zip(axes, pedals, strict=True):
        for name in dict.fromkeys(r["strategy"] for r in rows):
            mine = sorted(
                (
                    r
                    for r in rows
                    if (r["strategy"], r["pedal"], r["mass_factor"]) == (name, pedal, 1.0)
                ),
                key=lambda r: r["drawbar_factor"],
            )
            ran = [r for r in mine if not r["stalled"]]
            (line,) = ax.plot(
                [100 * r["drawbar_factor"] for r in ran],
                [r["engine_speed_drop_rpm"] for r in ran],
                marker="o",
                label=name,
            )
            open_ = [r for r in ran if not r["start_complete"]]
            ax.plot(
                [100 * r["drawbar_factor"] for r in open_],
                [r["engine_speed_drop_rpm"] for r in open_],
                "o",
                markerfacecolor="white",
                color=line.get_color(),
            )
            stalls = [r for r in mine if r["stalled"]]
            if stalls:
                top = ax.get_ylim()[1]
                ax.plot(
                    [100 * r["drawbar_factor"] for r in stalls],
                    [top] * len(stalls),
                    "x",
                    color=line.get_color(),
                )
        ax.set_title(f"pedal {100 * pedal:g} %")
        ax.set_xlabel("drawbar pull [% of default]")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("engine speed drop [r/min]")
    axes[0].legend(title="open: not complete, x: stall")
    fig.tight_layout()
    return fig
