"""Control-surface data of both FIS and a plot of it on a given figure."""

import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from fuzzy_ctrl.controller import StartController
from fuzzy_ctrl.params import default_controller_params
from fuzzy_ctrl.query_table import surface

if TYPE_CHECKING:  # fuzzy_ctrl never imports matplotlib at run time
    from matplotlib.figure import Figure

__all__ = ["main", "plot_surfaces", "surface_data"]


def surface_data(n: int = 41) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Return the control surfaces of both fuzzy systems with the controller's default sets.

    Parameters
    ----------
    n : int, >= 2
        Grid points per input.

    Returns
    -------
    dict
        ``"intention"``: (pedal [1], pedal rate [1/s], I); ``"rate"``: (I, E, U),
        each array of shape (n, n), exact centroid.
    """
    c = StartController(default_controller_params())  # its two systems
    return {"intention": surface(c.intention_fis, n), "rate": surface(c.rate_fis, n)}


def plot_surfaces(fig: "Figure", n: int = 41) -> None:
    """Draw both control surfaces as 3-D plots on a matplotlib figure.

    fuzzy_ctrl never imports matplotlib: the caller makes the figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Empty figure; two 3-D axes are added side by side.
    n : int
        Grid points per input.
    """
    data = surface_data(n)
    labels = {
        "intention": ("pedal opening [1]", "pedal rate [1/s]", "intention I [0..8]"),
        "rate": ("intention I [0..8]", "speed deviation E [-5..5]", "rate U [0..10]"),
    }
    for k, (key, (x1, x2, y)) in enumerate(data.items(), start=1):
        ax = fig.add_subplot(1, 2, k, projection="3d")
        ax.plot_surface(x1, x2, y, cmap="viridis", linewidth=0.2, edgecolor="k")
        ax.set_xlabel(labels[key][0])
        ax.set_ylabel(labels[key][1])
        ax.set_zlabel(labels[key][2])
        ax.set_title(f"{key} FIS (exact centroid)")


def main(argv: Sequence[str] | None = None) -> int:
    """Write the surfaces figure to a PNG file.

    The documentation script ``python -m fuzzy_ctrl.plotting OUT.png``; the only
    place matplotlib is imported, and only when this runs.

    Parameters
    ----------
    argv : sequence of str or None
        One argument, the PNG path; None: ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit code: 0, or 2 for a usage error.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1:
        print("usage: python -m fuzzy_ctrl.plotting OUT.png", file=sys.stderr)
        return 2
    import matplotlib  # lazy: optional extra (matplotlib; fuzzy_ctrl needs only numpy)

    matplotlib.use("Agg")
    from matplotlib.figure import Figure  # lazy: optional extra (matplotlib)

    fig = Figure(figsize=(12, 5), layout="constrained")
    plot_surfaces(fig)
    fig.savefig(args[0], dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
