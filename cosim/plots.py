"""Figures of the start-up study (matplotlib, Agg canvas); axis labels carry units."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cosim.system import CONTROLLER, PLANT
from fuzzy_ctrl import StartController
from hmcvt_plant import Plant
from hmcvt_plant.units import m_s_to_kmh, pa_to_mpa, rad_s_to_rpm

__all__ = ["FIGURES", "plot_signal", "plot_study"]

_P, _C = Plant.ports, StartController.ports


def _identity(x: np.ndarray) -> np.ndarray:
    return x


FIGURES: dict[str, tuple[str, str, Callable[[np.ndarray], np.ndarray], str, str | None]] = {
    "fig4_output_speed": (
        f"{PLANT}.{_P.output_speed.name}",
        "output shaft speed [r/min]",
        rad_s_to_rpm,
        "Output shaft speed during the start (paper Fig. 4)",
        None,
    ),
    "fig5_engine_speed": (
        f"{PLANT}.{_P.engine_speed.name}",
        "engine speed [r/min]",
        rad_s_to_rpm,
        "Engine speed during the start (paper Fig. 5)",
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
}
"""File stem -> (column, y label with unit, conversion from SI, title, dashed column or None)."""


def plot_signal(results: Sequence, stem: str, out_dir: str | Path, *, dpi: int = 120) -> Path:
    """Plot one signal of every run against time and save it as PNG.

    Parameters
    ----------
    results : sequence of cosim.study.StudyResult
        One line per run, labelled with its pedal opening.
    stem : str
        A key of :data:`FIGURES`.
    out_dir : path
        Folder of the PNG file.
    dpi : int
        Resolution.

    Returns
    -------
    Path
        The PNG file.
    """
    column, ylabel, convert, title, dashed = FIGURES[stem]
    fig = Figure(figsize=(7.0, 4.2))
    FigureCanvasAgg(fig)  # the Agg backend, independent of pyplot's global state
    ax = fig.subplots()
    for res in results:
        rec = res.recording
        (line,) = ax.plot(rec["time"], convert(rec[column]), label=f"pedal {100 * res.pedal:.0f} %")
        if dashed is not None:
            ax.plot(
                rec["time"],
                convert(rec[dashed]),
                linestyle="--",
                color=line.get_color(),
                linewidth=0.8,
            )
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = Path(out_dir) / f"{stem}.png"
    fig.savefig(path, dpi=dpi)
    return path


def plot_study(results: Sequence, out_dir: str | Path) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``out_dir``; return the files."""
    return [plot_signal(results, stem, out_dir) for stem in FIGURES]
