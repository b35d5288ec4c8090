"""The identification figure: measured vs model step responses and the pole map."""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cosim.identify.data import StepTest
from cosim.identify.models import ContinuousModel
from cosim.identify.select import IdentificationResult

__all__ = ["plot_identification"]


def plot_identification(
    result: IdentificationResult,
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    path: str | PathLike,
    reference: ContinuousModel | None = None,
    reference_label: str = "reference",
    dpi: int = 120,
) -> Path:
    """Write measured vs model step responses and the pole map as a PNG.

    Left: every test (measured, thin) with the selected model (solid), the paper's
    structure (dashed) and the reference model's response to the same input (dotted).
    Right: poles of the models and of the reference (circles).

    Parameters
    ----------
    result : IdentificationResult
    estimation, validation : sequence of StepTest
        The data passed to :func:`identify`.
    path : str or path-like
        The PNG file.
    reference : ContinuousModel or None
        A model drawn for comparison, e.g. paper eq. 9; None: none.
    reference_label : str
        Its legend text.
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
            drawn = [(cand.model, style) for cand, style in models]
            if reference is not None:
                drawn.append((reference, ":"))
            for model, style in drawn:
                ax_t.plot(
                    test.time_s,
                    model.simulate(test.time_s, test.u),
                    style,
                    color=line.get_color(),
                    linewidth=1.4,
                )
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("output change from the initial value")
    names = [f"{models[0][0].name} (solid)"]
    names += [f"{cand.name} (dashed)" for cand, _ in models[1:]]
    names += [f"{reference_label} (dotted)"] if reference is not None else []
    ax_t.set_title(f"Measured (thin) and model: {', '.join(names)}")
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(fontsize=7)
    for (cand, _), marker in zip(models, ("x", "+"), strict=False):
        p = cand.model.poles
        ax_p.plot(p.real, p.imag, marker, markersize=9, linestyle="none", label=cand.name)
    if reference is not None:
        r = reference.poles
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
