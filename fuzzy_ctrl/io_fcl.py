"""Read and write IEC 61131-7 Fuzzy Control Language (FCL) text."""

import re
from pathlib import Path

from fuzzy_ctrl.errors import ControllerError, FisFormatError
from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, MembershipFunction
from fuzzy_ctrl.rules import format_rule, parse_rule

__all__ = ["from_text", "read", "to_text", "write"]

_OPERATORS = {"AND": "MIN", "OR": "MAX", "ACT": "MIN", "ACCU": "MAX"}
_RULEBLOCK_OPERATORS = ("AND", "OR", "ACT")
_KINDS = {"TRIANGLE": "trimf", "TRAPEZOID": "trapmf"}


def _num(v: float) -> str:
    return repr(float(v)).removesuffix(".0")


def _points(t: MembershipFunction) -> str:
    """Corner points; a vertical side collapses to one point at its top."""
    pts: list[tuple[float, float]] = []
    for x, mu in t.corners:
        if pts and pts[-1][0] == x:
            pts[-1] = (x, max(pts[-1][1], mu))
        else:
            pts.append((x, mu))
    return " ".join(f"({_num(x)}, {_num(mu)})" for x, mu in pts)


def to_text(fis: MamdaniFis) -> str:
    """Return a FIS as an FCL function block.

    Terms are IEC point lists ``(x, mu) ...``; ``RANGE`` is written in FUZZIFY
    too (a fuzzylite / jFuzzyLogic extension that keeps the input ranges), and
    ``ACCU : MAX`` in DEFUZZIFY, where fuzzylite expects it (IEC puts it in the
    RULEBLOCK; :func:`from_text` accepts both). Rule keywords are lower case (FCL
    keywords are case-insensitive; fuzzylite's rule parser needs lower case).

    Parameters
    ----------
    fis : MamdaniFis

    Returns
    -------
    str
        FCL text.
    """
    out = fis.output
    lines = [f"FUNCTION_BLOCK {fis.name}", "", "VAR_INPUT"]
    lines += [f"    {v.name} : REAL;" for v in fis.inputs]
    lines += ["END_VAR", "", "VAR_OUTPUT", f"    {out.name} : REAL;", "END_VAR", ""]
    for v in fis.inputs:
        lines.append(f"FUZZIFY {v.name}")
        lines += [f"    TERM {t.name} := {_points(t)};" for t in v.terms]
        lines += [f"    RANGE := ({_num(v.range[0])} .. {_num(v.range[1])});", "END_FUZZIFY", ""]
    lines.append(f"DEFUZZIFY {out.name}")
    lines += [f"    TERM {t.name} := {_points(t)};" for t in out.terms]
    middle = 0.5 * (out.range[0] + out.range[1])
    lines += [
        "    METHOD : COG;",
        "    ACCU : MAX;",
        f"    DEFAULT := {_num(middle)};",
        f"    RANGE := ({_num(out.range[0])} .. {_num(out.range[1])});",
        "END_DEFUZZIFY",
        "",
        "RULEBLOCK rules",
    ]
    lines += [f"    {k} : {_OPERATORS[k]};" for k in _RULEBLOCK_OPERATORS]
    for k, r in enumerate(fis.rules, start=1):
        lines.append(f"    RULE {k} : {format_rule(r, fis.inputs, out)};")
    lines += ["END_RULEBLOCK", "", "END_FUNCTION_BLOCK"]
    return "\n".join(lines) + "\n"


def _term_from_points(name: str, pts: list[tuple[float, float]]) -> MembershipFunction:
    xs = [x for x, _ in pts]
    mus = [mu for _, mu in pts]
    shapes = {
        (1.0, 0.0): lambda: ("trimf", (xs[0], xs[0], xs[1])),
        (0.0, 1.0): lambda: ("trimf", (xs[0], xs[1], xs[1])),
        (0.0, 1.0, 0.0): lambda: ("trimf", tuple(xs)),
        (1.0, 1.0, 0.0): lambda: ("trapmf", (xs[0], xs[0], xs[1], xs[2])),
        (0.0, 1.0, 1.0): lambda: ("trapmf", (xs[0], xs[1], xs[2], xs[2])),
        (0.0, 1.0, 1.0, 0.0): lambda: ("trapmf", tuple(xs)),
    }
    shape = shapes.get(tuple(mus))
    if shape is None:
        raise FisFormatError(
            f"FCL term {name!r}: point list must be a triangle or trapezoid "
            f"(membership 0/1 at the corners), got {pts}"
        )
    kind, params = shape()
    return MembershipFunction(name, kind, params)


def _term(name: str, body: str) -> MembershipFunction:
    body = body.strip()
    if body.startswith("("):
        pts = re.findall(r"\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)", body)
        try:
            return _term_from_points(name, [(float(x), float(mu)) for x, mu in pts])
        except ValueError as err:
            raise FisFormatError(f"FCL term {name!r}: {err}") from None
    words = body.split()
    kind = _KINDS.get(words[0].upper()) if words else None
    if kind is None:
        raise FisFormatError(
            f"FCL term {name!r} must be a point list or one of {sorted(_KINDS)}, got {body!r}"
        )
    return MembershipFunction(name, kind, tuple(float(v) for v in words[1:]))


def _block_variable(name: str, body: str) -> LinguisticVariable:
    terms = [_term(m[1], m[2]) for m in re.finditer(r"\bTERM\s+(\w+)\s*:=\s*([^;]+);", body, re.I)]
    if not terms:
        raise FisFormatError(f"FCL variable {name!r} has no TERM")
    m = re.search(r"\bRANGE\s*:=\s*\(\s*([^.\s]+(?:\.\d*)?)\s*\.\.\s*([^)\s]+)\s*\)", body, re.I)
    if m:
        rng = (float(m[1]), float(m[2]))
    else:
        rng = (min(t.params[0] for t in terms), max(t.params[-1] for t in terms))
    return LinguisticVariable(name, rng, tuple(terms))


def from_text(text: str) -> MamdaniFis:
    """Parse an FCL function block.

    One output; AND MIN, OR MAX, ACT MIN, ACCU MAX, METHOD COG (MATLAB's Mamdani
    defaults); terms as point lists or fuzzylite ``Triangle`` / ``Trapezoid``.

    Parameters
    ----------
    text : str
        FCL text.

    Returns
    -------
    MamdaniFis

    Raises
    ------
    FisFormatError
        For a syntax error or an unsupported method (the allowed one is named).
    """
    text = re.sub(r"\(\*.*?\*\)", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    fb = re.search(r"\bFUNCTION_BLOCK\s+(\w+)", text, re.I)
    if fb is None:
        raise FisFormatError("FCL text has no FUNCTION_BLOCK")

    def var_block(kind: str) -> list[str]:
        m = re.search(rf"\b{kind}\b(.*?)\bEND_VAR\b", text, re.I | re.S)
        return re.findall(r"(\w+)\s*:\s*REAL\s*;", m[1], re.I) if m else []

    in_names, out_names = var_block("VAR_INPUT"), var_block("VAR_OUTPUT")
    if len(out_names) != 1 or not in_names:
        raise FisFormatError(
            f"FCL needs at least one input and exactly one output, got inputs {in_names} "
            f"and outputs {out_names}"
        )
    fuzzify = {
        m[1]: m[2] for m in re.finditer(r"\bFUZZIFY\s+(\w+)(.*?)\bEND_FUZZIFY", text, re.I | re.S)
    }
    defuzz = re.search(rf"\bDEFUZZIFY\s+{out_names[0]}\b(.*?)\bEND_DEFUZZIFY", text, re.I | re.S)
    missing = [n for n in in_names if n not in fuzzify]
    if missing or defuzz is None:
        raise FisFormatError(f"FCL lacks FUZZIFY blocks {missing} or the DEFUZZIFY block")
    method = re.search(r"\bMETHOD\s*:\s*(\w+)", defuzz[1], re.I)
    if method is None or method[1].upper() != "COG":
        raise FisFormatError(f"FCL METHOD must be COG, got {method[1] if method else None}")
    inputs = tuple(_block_variable(n, fuzzify[n]) for n in in_names)
    output = _block_variable(out_names[0], defuzz[1])
    block = re.search(r"\bRULEBLOCK\b[^\n]*\n(.*?)\bEND_RULEBLOCK", text, re.I | re.S)
    if block is None:
        raise FisFormatError("FCL has no RULEBLOCK")
    operators = block[1] + defuzz[1]
    for m in re.finditer(r"\b(AND|OR|ACT|ACCU)\s*:\s*(\w+)\s*;", operators, re.I):
        if m[2].upper() != _OPERATORS[m[1].upper()]:
            raise FisFormatError(
                f"FCL {m[1].upper()} must be {_OPERATORS[m[1].upper()]}, got {m[2]}"
            )
    try:
        rules = tuple(
            parse_rule(m[1], inputs, output)
            for m in re.finditer(r"\bRULE\s+\w+\s*:\s*([^;\n]+)", block[1], re.I)
        )
    except ControllerError as err:
        raise FisFormatError(f"FCL rule: {err}") from None
    return MamdaniFis(fb[1], inputs, output, rules)


def write(fis: MamdaniFis, path: str | Path) -> None:
    """Write a FIS to an FCL file.

    Parameters
    ----------
    fis : MamdaniFis
    path : str or Path
        File to write (UTF-8).
    """
    Path(path).write_text(to_text(fis), encoding="utf-8")


def read(path: str | Path) -> MamdaniFis:
    """Read an FCL file.

    Parameters
    ----------
    path : str or Path
        FCL file (UTF-8).

    Returns
    -------
    MamdaniFis
    """
    return from_text(Path(path).read_text(encoding="utf-8"))
