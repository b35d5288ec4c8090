"""The identification figure: measured vs model step responses and the pole map."""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cosim.identify.data import StepTest
from cosim.identify.select import IdentificationResult

__all__ = ["plot_identification"]


def plot_identification(
    result: IdentificationResult,
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    path: str | PathLike,
    reference_poles: Sequence[complex] = (),
    reference_label: str = "reference",
    dpi: int = 120,
) -> Path:
    """Write measured vs model step responses and the pole map as a PNG.

    Left: every test (measured, thin) with the selected model (solid) and the paper's
    structure (dashed). Right: poles of both models and optional reference poles.

    Parameters
    ----------
    result : IdentificationResult
    estimation, validation : sequence of StepTest
        The data passed to :func:`identify`.
    path : str or path-like
        The PNG file.
    reference_poles : sequence of complex
        Poles drawn for comparison [1/s], e.g. those of paper eq. 9.
    reference_label : str
        Legend text of the reference poles.
    dpi : int
        Resolution.

    Returns
    -------
    Path
        The PNG file.
    """
    fig = Figure(figsize=(11.0, 4.6))
    FigureCanvasAgg(fig)  # the Agg backend, independent of pyplot's global state
    ax_t, ax_p = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    models = [(result.selected, "-")]
    if result.selected is not result.paper:
        models.append((result.paper, "--"))
    for role, tests in (("est.", estimation), ("val.", validation)):
        for test in tests:
            (line,) = ax_t.plot(
                test.time_s, test.y, linewidth=0.7, alpha=0.6, label=f"{test.name} ({role})"
            )
            for cand, style in models:
                ax_t.plot(
                    test.time_s,
                    cand.model.simulate(test.time_s, test.u),
                    style,
                    color=line.get_color(),
                    linewidth=1.4,
                )
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("output change from the initial value")
    names = " (solid), ".join(c.name for c, _ in models)
    ax_t.set_title(f"Measured (thin) and model: {names}" + (" (dashed)" if len(models) > 1 else ""))
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(fontsize=7)
    for (cand, _), marker in zip(models, ("x", "+"), strict=False):
        p = cand.model.poles
        ax_p.plot(p.real, p.imag, marker, markersize=9, linestyle="none", label=cand.name)
    if len(reference_poles):
        r = np.asarray(reference_poles, dtype=complex)
        ax_p.plot(r.real, r.imag, "o", markerfacecolor="none", markersize=9, label=reference_label)
    ax_p.axvline(0.0, color="k", linewidth=0.6)
    ax_p.axhline(0.0, color="k", linewidth=0.6)
    ax_p.set_xlabel("real part [1/s]")
    ax_p.set_ylabel("imaginary part [1/s]")
    ax_p.set_title("Poles")
    ax_p.grid(True, alpha=0.3)
    ax_p.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    return out
