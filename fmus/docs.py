"""Generate the variable tables and plots of docs/fmus.md from the built FMUs."""

import argparse
import re
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["main", "plot_default_experiment", "update_fmu_docs", "variable_table"]

_BEGIN = "<!-- BEGIN GENERATED {name} -->"
_END = "<!-- END GENERATED {name} -->"


def variable_table(fmu: str | Path) -> str:
    """Return a Markdown table of every variable of an FMU's modelDescription.

    Columns: name, causality, type, unit (display unit), start, range and
    meaning (the description without its trailing ``[unit]``).
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    rows = [
        "| name | causality | type | unit | start | range | meaning |",
        "|---|---|---|---|---|---|---|",
    ]
    for v in md.modelVariables:
        unit = v.unit or ("1" if v.type != "Boolean" else "")
        if v.displayUnit:
            unit += f" ({v.displayUnit})"
        low = "" if v.min is None else f"{v.min}"
        high = "" if v.max is None else f"{v.max}"
        span = f"{low} .. {high}" if low or high else ""
        meaning = re.sub(r"\s*\[[^\]]*\]$", "", v.description or "")
        start = "" if v.start is None else v.start
        rows.append(
            f"| `{v.name}` | {v.causality} | {v.type} | {unit} | {start} | {span} | {meaning} |"
        )
    return "\n".join(rows)


def plot_default_experiment(fmu: str | Path, png: str | Path) -> Path:
    """Simulate an FMU alone (``fmpy simulate`` defaults) and plot its outputs."""
    import matplotlib

    matplotlib.use("Agg")
    from fmpy import read_model_description, simulate_fmu
    from matplotlib.figure import Figure

    md = read_model_description(str(fmu))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    shown = outputs[:6]
    result = simulate_fmu(str(fmu), output=[v.name for v in shown])
    fig = Figure(figsize=(8.0, 1.6 * len(shown) + 0.6), layout="constrained")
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


def update_fmu_docs(
    fmus: Mapping[str, Path], doc: str | Path = "docs/fmus.md", image_dir: str | Path = "docs/img"
) -> list[str]:
    """Rewrite the generated sections of `doc` and the plots; return problems.

    Each FMU's table goes between ``<!-- BEGIN GENERATED <name> -->`` and
    ``<!-- END GENERATED <name> -->``; a missing marker is a problem.
    """
    doc = Path(doc)
    text, problems = doc.read_text(), []
    for name, fmu in fmus.items():
        begin, end = _BEGIN.format(name=name), _END.format(name=name)
        if begin not in text or end not in text:
            problems.append(f"{doc}: markers {begin!r} / {end!r} missing")
            continue
        head, rest = text.split(begin, 1)
        text = f"{head}{begin}\n{variable_table(fmu)}\n{end}{rest.split(end, 1)[1]}"
        plot_default_experiment(fmu, Path(image_dir) / f"fmus_{name}.png")
    doc.write_text(text)
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    """Build the FMUs into a temporary folder and regenerate docs/fmus.md."""
    parser = argparse.ArgumentParser(prog="python -m fmus.docs", description=main.__doc__)
    parser.add_argument("--doc", type=Path, default=Path("docs/fmus.md"))
    parser.add_argument("--images", type=Path, default=Path("docs/img"))
    args = parser.parse_args(argv)
    from fmus.build import build_all

    with tempfile.TemporaryDirectory(prefix="hmcvt_docs_") as tmp:
        problems = update_fmu_docs(build_all(tmp), args.doc, args.images)
    for problem in problems:
        print(problem, file=sys.stderr)
    return len(problems)


if __name__ == "__main__":
    sys.exit(main())
