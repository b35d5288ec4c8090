"""Generate the tables of the docs from the declarations.

The variable and port tables come from each adapter's modelDescription made in process (no
build), so they are what the built FMUs declare: ``docs/fmus.md`` lists every variable of
each FMU, ``docs/conventions.md`` the inputs and outputs; ``docs/controller.md`` lists the
controller's strategies (:data:`fuzzy_ctrl.strategies.STRATEGIES`). ``python -m fmus.docs``
rewrites them (``--check`` only reports stale ones); ``hmcvt build-fmus --update-reference``
rewrites them too. The FMUs' figures are :mod:`fmus.figures`'.
"""

import argparse
import re
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from xml.etree import ElementTree

from fmpy import read_model_description

from fmus.models import MODELS, adapter_class
from fuzzy_ctrl import default_controller_params
from fuzzy_ctrl.strategies import STRATEGIES

__all__ = [
    "DOCS_DIR",
    "main",
    "model_description",
    "port_table",
    "strategy_table",
    "update_docs",
    "variable_table",
]

#: The docs folder of the source tree.
DOCS_DIR = Path(__file__).resolve().parents[1] / "docs"

_BEGIN = "<!-- BEGIN GENERATED {name} -->"
_END = "<!-- END GENERATED {name} -->"


def model_description(name: str):  # -> fmpy.model_description.ModelDescription
    """Return the modelDescription of a model as fmpy reads it, made in process."""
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


def strategy_table() -> str:
    """Return a Markdown table of the controller's strategies, in code order."""
    default = default_controller_params().control.strategy
    rows = [
        "| code | name | what | increment per period (when neither release nor protection "
        "acts) | its parameters |",
        "|---|---|---|---|---|",
    ]
    for s in STRATEGIES:
        name = f"`{s.name}`" + (" (default)" if s.code is default else "")
        used = ", ".join(f"`{p}`" for p in s.parameters)
        rows.append(f"| {int(s.code)} | {name} | {s.summary} | {s.law} | {used} |")
    return "\n".join(rows)


def tunable_table() -> str:
    """Return a Markdown table of what ``hmcvt tune`` searches for each strategy."""
    rows = [
        "| strategy | parameter | range | drawn |",
        "|---|---|---|---|",
    ]
    for s in STRATEGIES:
        for t in s.tunable:
            if t.above:
                what = f"{t.above} + a gap"
            elif t.step:
                what = f"on a grid of {t.step:g}"
            else:
                what = "log-uniform" if t.log else "uniform"
            rows.append(f"| {s.name} | `{t.name}` | {t.low:g} .. {t.high:g} | {what} |")
    return "\n".join(rows)


def _sections() -> dict[str, dict[str, str]]:
    """Return doc file name -> marker name -> generated text."""
    return {
        "fmus.md": {name: variable_table(model_description(name)) for name in MODELS},
        "conventions.md": {f"ports {name}": port_table(name) for name in MODELS},
        "controller.md": {"strategies": strategy_table()},
        "tune.md": {"tunable": tunable_table()},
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


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the generated doc tables (``--check``: only report stale ones)."""
    parser = argparse.ArgumentParser(prog="python -m fmus.docs", description=main.__doc__)
    parser.add_argument("--docs", type=Path, default=DOCS_DIR, help="the docs folder")
    parser.add_argument("--check", action="store_true", help="only report stale sections")
    args = parser.parse_args(argv)
    problems = update_docs(args.docs, check=args.check)
    for problem in problems:
        print(problem, file=sys.stderr)
    return len(problems)


if __name__ == "__main__":
    sys.exit(main())
