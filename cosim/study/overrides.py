"""Parameter overrides: checked, read from a parameter file, written as one."""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from pathlib import Path

from cosim.engine.system import STUDY_INSTANCES
from cosim.errors import ConfigurationError
from fmus.models import adapter_class
from hmcvt_ports.files import replace_atomically

__all__ = [
    "check_overrides",
    "read_overrides",
    "write_overrides",
]


Overrides = Mapping[str, float | int | bool | str]
"""FMU parameter start values by ``"component.variable"`` (e.g. ``"plant.vehicle_mass"``)."""


def check_overrides(overrides: Overrides | None) -> dict[str, dict[str, float | int | bool]]:
    """Return parameter overrides by study instance, checked as the FMUs check them.

    Parameters
    ----------
    overrides : mapping or None
        ``"component.variable" -> value``: ``component`` one of the study's instances
        (``pedal``, ``controller``, ``plant``), ``variable`` one of its FMU parameters
        (docs/fmus.md), the value a number or bool in the parameter's SI unit, or a string
        to parse (as on the command line, ``--set``).

    Returns
    -------
    dict
        Instance -> parameter -> value.

    Raises
    ------
    ConfigurationError
        Listing every unknown name and refused value with the FMU's own message (each value
        against its declared range, then the library's check of the whole parameter set).
    """
    grouped: dict[str, dict[str, float | int | bool | str]] = {}
    problems = []
    for key, value in dict(overrides or {}).items():
        instance, dot, name = str(key).partition(".")
        if not (dot and name) or instance not in STUDY_INSTANCES:
            problems.append(
                f"{key!r}: a parameter is named component.variable with component one of "
                f"{', '.join(STUDY_INSTANCES)}"
            )
            continue
        grouped.setdefault(instance, {})[name] = value
    checked: dict[str, dict[str, float | int | bool]] = {}
    for instance, values in grouped.items():
        slave = adapter_class(STUDY_INSTANCES[instance])(instance_name=instance)
        ports = {p.name: p for p in slave.variables if p.causality == "parameter"}
        parsed = {}
        for name, value in values.items():
            port = ports.get(name)
            if port is None:
                close = difflib.get_close_matches(name, ports, n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else " (docs/fmus.md)"
                problems.append(f"{instance}.{name}: {instance} has no parameter {name!r}{hint}")
                continue
            try:
                value = port.parse(value) if isinstance(value, str) else value
            except ValueError as err:
                problems.append(f"{instance}.{err}")
                continue
            if port.kind is int and not isinstance(value, bool) and value == int(value):
                value = int(value)
            parsed[name] = value
        problems += [f"{instance}: {p}" for p in slave.parameter_problems(parsed)]
        checked[instance] = parsed
    if problems:
        raise ConfigurationError(problems)
    return checked


def read_overrides(path: str | Path) -> dict[str, str]:
    """Read a parameter file and check it as :func:`check_overrides` does.

    One ``component.variable=value`` per line (SI units, the names of ``--set``); blank
    lines are skipped and ``#`` starts a comment. :func:`write_overrides` writes this
    format (``hmcvt identify --out DIR`` writes ``identified_model.txt``); the command
    line reads it with ``--set-file FILE``.

    Parameters
    ----------
    path : path
        The parameter file (UTF-8 text).

    Returns
    -------
    dict of str to str
        ``"component.variable" -> value text``, in file order; pass it as ``overrides``.

    Raises
    ------
    ConfigurationError
        Naming the file, and the line where the syntax is wrong or a name repeats, then
        every value :func:`check_overrides` refuses; also for a missing, unreadable or
        empty file.
    """
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        reason = "no such file" if isinstance(err, FileNotFoundError) else str(err)
        raise ConfigurationError([f"parameter file {source}: cannot be read ({reason})"]) from err
    found: dict[str, str] = {}
    where: dict[str, int] = {}
    problems = []
    for number, line in enumerate(lines, start=1):
        text = line.partition("#")[0].strip()
        if not text:
            continue
        key, eq, value = (part.strip() for part in text.partition("="))
        if not (eq and key and value):
            problems.append(
                f"{source}, line {number}: expected component.variable=value, got {text!r}"
            )
        elif key in found:
            problems.append(f"{source}, line {number}: {key} is already set on line {where[key]}")
        else:
            found[key], where[key] = value, number
    if not found and not problems:
        problems.append(f"{source}: no component.variable=value line")
    if problems:
        raise ConfigurationError(problems)
    try:
        check_overrides(found)
    except ConfigurationError as err:
        raise ConfigurationError([f"{source}: {p}" for p in err.problems]) from err
    return found


def write_overrides(
    path: str | Path, overrides: Mapping[str, float | int | bool], comments: Sequence[str] = ()
) -> Path:
    """Write a parameter file that :func:`read_overrides` reads.

    Parameters
    ----------
    path : path
        The file to write.
    overrides : mapping
        ``"component.variable" -> value`` (SI); floats are written with ``repr``, so they
        are read back exactly.
    comments : sequence of str
        Lines written first, each after ``# ``.

    Returns
    -------
    Path
    """
    lines = [f"# {c}" for c in comments]
    lines += [f"{key}={value!r}" for key, value in overrides.items()]
    out = Path(path)
    text = "\n".join(lines) + "\n"
    replace_atomically(out, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return out


def _changed(flat: Mapping[str, object], default: Mapping[str, object]) -> dict[str, object]:
    return {k: v for k, v in flat.items() if v != default[k]}
