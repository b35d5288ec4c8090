"""Read and write MATLAB Fuzzy Logic Toolbox ``.fis`` text files."""

import re
from pathlib import Path

from fuzzy_ctrl.errors import FisFormatError
from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, MembershipFunction
from fuzzy_ctrl.rules import Rule

__all__ = ["from_text", "read", "to_text", "write"]

_METHODS = {
    "Type": "mamdani",
    "AndMethod": "min",
    "OrMethod": "max",
    "ImpMethod": "min",
    "AggMethod": "max",
    "DefuzzMethod": "centroid",
}


def _num(v: float) -> str:
    return repr(float(v)).removesuffix(".0")


def _variable(section: str, var: LinguisticVariable) -> list[str]:
    lines = [
        f"[{section}]",
        f"Name='{var.name}'",
        f"Range=[{_num(var.range[0])} {_num(var.range[1])}]",
        f"NumMFs={len(var.terms)}",
    ]
    for k, t in enumerate(var.terms, start=1):
        lines.append(f"MF{k}='{t.name}':'{t.kind}',[{' '.join(_num(v) for v in t.params)}]")
    return [*lines, ""]


def to_text(fis: MamdaniFis) -> str:
    """Return a FIS as MATLAB ``.fis`` text.

    Version 2.0 syntax, parameters at full (repr) precision.

    Parameters
    ----------
    fis : MamdaniFis

    Returns
    -------
    str
        ``.fis`` text.
    """
    lines = [
        "[System]",
        f"Name='{fis.name}'",
        "Type='mamdani'",
        "Version=2.0",
        f"NumInputs={len(fis.inputs)}",
        "NumOutputs=1",
        f"NumRules={len(fis.rules)}",
        *(f"{k}='{v}'" for k, v in _METHODS.items() if k != "Type"),
        "",
    ]
    for k, var in enumerate(fis.inputs, start=1):
        lines += _variable(f"Input{k}", var)
    lines += _variable("Output1", fis.output)
    lines.append("[Rules]")
    for r in fis.rules:
        ante = " ".join(str(c) for c in r.antecedent)
        lines.append(
            f"{ante}, {r.consequent} ({_num(r.weight)}) : {1 if r.connective == 'and' else 2}"
        )
    return "\n".join(lines) + "\n"


def _sections(text: str) -> dict[str, dict[str, str] | list[str]]:
    sections: dict = {}
    current = None
    for raw in text.splitlines():
        line = raw.split("%", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"\[(\w+)\]", line)
        if m:
            current = m[1]
            sections[current] = [] if current == "Rules" else {}
        elif current is None:
            raise FisFormatError(f".fis line outside any section: {raw!r}")
        elif current == "Rules":
            sections[current].append(line)
        else:
            key, sep, value = line.partition("=")
            if not sep:
                raise FisFormatError(f".fis line must read key=value, got {raw!r}")
            sections[current][key.strip()] = value.strip()
    return sections


def _unquote(value: str) -> str:
    return value.strip().strip("'")


def _read_variable(sec: dict[str, str], label: str) -> LinguisticVariable:
    try:
        rng = [float(v) for v in sec["Range"].strip("[]").split()]
        terms = []
        for k in range(1, int(sec["NumMFs"]) + 1):
            m = re.fullmatch(r"'([^']*)'\s*:\s*'(\w+)'\s*,\s*\[([^\]]*)\]", sec[f"MF{k}"])
            if m is None:
                raise FisFormatError(f"{label} MF{k} must read 'name':'kind',[p ...]")
            params = tuple(float(v) for v in m[3].replace(",", " ").split())
            terms.append(MembershipFunction(m[1], m[2], params))
        return LinguisticVariable(_unquote(sec["Name"]), (rng[0], rng[1]), tuple(terms))
    except KeyError as err:
        raise FisFormatError(f"{label} lacks key {err.args[0]!r}") from None
    except (ValueError, IndexError) as err:
        raise FisFormatError(f"{label}: {err}") from None


def from_text(text: str) -> MamdaniFis:
    """Parse MATLAB ``.fis`` text.

    Mamdani, one output, MATLAB's default operators; ``%`` comments and
    comma-separated parameters are accepted.

    Parameters
    ----------
    text : str
        ``.fis`` text.

    Returns
    -------
    MamdaniFis

    Raises
    ------
    FisFormatError
        For a syntax error or an unsupported method (the allowed one is named).
    """
    sections = _sections(text)
    system = sections.get("System")
    if not isinstance(system, dict):
        raise FisFormatError(".fis text has no [System] section")
    for key, allowed in _METHODS.items():
        value = _unquote(system.get(key, f"'{allowed}'")).lower()
        if value != allowed:
            raise FisFormatError(f".fis {key} must be '{allowed}', got '{value}'")
    n_in, n_out = int(system.get("NumInputs", 0)), int(system.get("NumOutputs", 0))
    if n_out != 1:
        raise FisFormatError(f".fis NumOutputs must be 1, got {n_out}")
    inputs = tuple(
        _read_variable(sections.get(f"Input{k}", {}), f"[Input{k}]") for k in range(1, n_in + 1)
    )
    output = _read_variable(sections.get("Output1", {}), "[Output1]")
    rules = []
    for line in sections.get("Rules", []):
        m = re.fullmatch(r"([-\d\s]+),\s*(-?\d+)\s*\(\s*([-+\d.eE]+)\s*\)\s*:\s*([12])", line)
        if m is None:
            raise FisFormatError(f".fis rule must read 'a b ..., c (w) : 1|2', got {line!r}")
        rules.append(
            Rule(
                tuple(int(v) for v in m[1].split()),
                int(m[2]),
                float(m[3]),
                "and" if m[4] == "1" else "or",
            )
        )
    return MamdaniFis(_unquote(system.get("Name", "'fis'")), inputs, output, tuple(rules))


def write(fis: MamdaniFis, path: str | Path) -> None:
    """Write a FIS to a ``.fis`` file.

    Parameters
    ----------
    fis : MamdaniFis
    path : str or Path
        File to write (UTF-8).
    """
    Path(path).write_text(to_text(fis), encoding="utf-8")


def read(path: str | Path) -> MamdaniFis:
    """Read a ``.fis`` file.

    Parameters
    ----------
    path : str or Path
        ``.fis`` file (UTF-8).

    Returns
    -------
    MamdaniFis
    """
    return from_text(Path(path).read_text(encoding="utf-8"))
