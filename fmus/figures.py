"""The FMUs' figures in the docs: each FMU alone in fmpy (``docs/img/fmus_<Model>.png``).

``python -m fmus.figures`` builds the FMUs into a temporary folder and redraws them.
"""

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from fmpy import read_model_description, simulate_fmu
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fmus.build import build_all
from fmus.docs import DOCS_DIR

__all__ = ["main", "plot_default_experiment"]


def plot_default_experiment(fmu: str | Path, png: str | Path) -> Path:
    """Simulate an FMU alone (``fmpy simulate`` defaults) and plot its outputs."""
    md = read_model_description(str(fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    shown = outputs[:6]
    result = simulate_fmu(str(fmu), output=[v.name for v in shown])
    fig = Figure(figsize=(8.0, 1.6 * len(shown) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(shown), 1, sharex=True, squeeze=False)[:, 0]
    for ax, v in zip(axes, shown, strict=True):
        ax.plot(result["time"], result[v.name].astype(float))
        ax.set_ylabel(f"{v.name}\n[{v.unit or '1'}]")
        ax.grid(True)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"fmpy simulate {Path(fmu).name} (default experiment)")
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=90)
    return png


def main(argv: Sequence[str] | None = None) -> int:
    """Build the FMUs and redraw ``docs/img/fmus_<Model>.png``."""
    parser = argparse.ArgumentParser(prog="python -m fmus.figures", description=main.__doc__)
    parser.add_argument("--docs", type=Path, default=DOCS_DIR, help="the docs folder")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="hmcvt_docs_") as tmp:
        for name, fmu in build_all(tmp).items():
            print(plot_default_experiment(fmu, args.docs / "img" / f"fmus_{name}.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
