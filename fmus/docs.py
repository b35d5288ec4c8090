"""Generate the variable and port tables of the docs from the declarations, and the plots.

The tables come from each adapter's modelDescription made in process (no build), so
they are what the built FMUs declare: ``docs/fmus.md`` lists every variable of each FMU,
``docs/conventions.md`` the inputs and outputs. ``python -m fmus.docs`` rewrites them
(``--check`` only reports stale ones; ``--plots`` also builds the FMUs and redraws the
default-experiment plots). ``hmcvt build-fmus --update-reference`` rewrites the tables too.
"""

import argparse
import re
import sys
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from xml.etree import ElementTree

from fmus.build import MODELS, adapter_class

__all__ = [
    "DOCS_DIR",
    "main",
    "model_description",
    "plot_default_experiment",
    "port_table",
    "update_docs",
    "variable_table",
]

#: The docs folder of the source tree.
DOCS_DIR = Path(__file__).resolve().parents[1] / "docs"

_BEGIN = "<!-- BEGIN GENERATED {name} -->"
_END = "<!-- END GENERATED {name} -->"


def model_description(name: str):  # -> fmpy.model_description.ModelDescription
    """Return the modelDescription of a model as fmpy reads it, made in process."""
    from fmpy import read_model_description

    root = adapter_class(name)(instance_name="docs").to_xml()
    with tempfile.TemporaryDirectory(prefix="hmcvt_md_") as tmp:
        path = Path(tmp) / "modelDescription.xml"
        ElementTree.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
        return read_model_description(str(path))


def variable_table(md) -> str:
    """Return a Markdown table of every variable of a modelDescription.

    Columns: name, causality, type, unit (display unit), start, range and meaning (the
    description without its trailing ``[unit]``).
    """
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


def port_table(name: str) -> str:
    """Return a Markdown table of a model's inputs and outputs (its port declaration)."""
    rows = [
        "| port | causality | type | unit (display) | meaning |",
        "|---|---|---|---|---|",
    ]
    for port in adapter_class(name).ports:
        kind = {float: "Real", int: "Integer", bool: "Boolean"}[port.kind]
        unit = "" if port.kind is bool else port.unit
        if port.display_unit:
            unit += f" ({port.display_unit})"
        rows.append(f"| `{port.name}` | {port.causality} | {kind} | {unit} | {port.description} |")
    return "\n".join(rows)


def _sections() -> dict[str, dict[str, str]]:
    """Return doc file name -> marker name -> generated text."""
    return {
        "fmus.md": {name: variable_table(model_description(name)) for name in MODELS},
        "conventions.md": {f"ports {name}": port_table(name) for name in MODELS},
    }


def _replace(text: str, name: str, body: str) -> str | None:
    begin, end = _BEGIN.format(name=name), _END.format(name=name)
    if begin not in text or end not in text:
        return None
    head, rest = text.split(begin, 1)
    return f"{head}{begin}\n{body}\n{end}{rest.split(end, 1)[1]}"


def update_docs(docs_dir: str | Path = DOCS_DIR, *, check: bool = False) -> list[str]:
    """Rewrite (or, with ``check``, only compare) the generated doc sections.

    Returns
    -------
    list of str
        Problems: a missing marker, and with ``check`` every stale section.
    """
    docs_dir, problems = Path(docs_dir), []
    for file, sections in _sections().items():
        path = docs_dir / file
        text = original = path.read_text(encoding="utf-8")
        for name, body in sections.items():
            new = _replace(text, name, body)
            if new is None:
                problems.append(f"{path}: markers of the generated section {name!r} missing")
                continue
            text = new
        if check and text != original:
            problems.append(f"{path}: generated sections are stale; run `python -m fmus.docs`")
        elif not check and text != original:
            path.write_text(text, encoding="utf-8")
    return problems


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


def _plot_all(fmus: Mapping[str, Path], image_dir: Path) -> None:
    for name, fmu in fmus.items():
        plot_default_experiment(fmu, image_dir / f"fmus_{name}.png")


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the generated doc tables; with --plots also build and redraw the plots."""
    parser = argparse.ArgumentParser(prog="python -m fmus.docs", description=main.__doc__)
    parser.add_argument("--docs", type=Path, default=DOCS_DIR, help="the docs folder")
    parser.add_argument("--check", action="store_true", help="only report stale sections")
    parser.add_argument("--plots", action="store_true", help="also redraw docs/img/fmus_*.png")
    args = parser.parse_args(argv)
    problems = update_docs(args.docs, check=args.check)
    if args.plots and not args.check:
        from fmus.build import build_all

        with tempfile.TemporaryDirectory(prefix="hmcvt_docs_") as tmp:
            _plot_all(build_all(tmp), args.docs / "img")
    for problem in problems:
        print(problem, file=sys.stderr)
    return len(problems)


if __name__ == "__main__":
    sys.exit(main())
