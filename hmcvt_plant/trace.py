"""A recorded pedal trace: time and opening rows, read from CSV, played by linear interpolation."""

import csv
import hashlib
import io
import math
import re
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from hmcvt_plant.errors import ParameterError

__all__ = ["TRACE_COLUMNS", "PedalTrace", "read_pedal_trace", "trace_name"]

TRACE_COLUMNS = ("time", "pedal")
"""The two columns a trace file must have, in its header: time [s] and pedal opening [1]."""

_UNITS = {"time": "s", "pedal": "1"}
_CELL = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")
_MAX_LISTED = 10  # problems listed before "... and N more"


def trace_name(text: str) -> str:
    """Return `text` reduced to letters, digits, ``-`` and ``_`` (a file-name tag); "" if none."""
    return re.sub(r"[^A-Za-z0-9_-]+", "-", text).strip("-")


def _row_problems(where: str, t: float, x: float, before: float | None) -> list[str]:
    """Return what is wrong with one row; `before` is the last valid time (None: first row)."""
    found = []
    if not math.isfinite(t):
        found.append(f"{where}: time must be a finite number [s], got {t!r}")
    elif before is not None and not t > before:
        found.append(
            f"{where}: time must be > the previous row's {before!r} s "
            f"(strictly increasing), got {t!r} s"
        )
    if not (math.isfinite(x) and 0.0 <= x <= 1.0):
        found.append(f"{where}: pedal opening must be within [0, 1], got {x!r}")
    return found


def _raise(problems: list[str]) -> None:
    if problems:
        shown = problems[:_MAX_LISTED]
        if len(problems) > _MAX_LISTED:
            shown.append(f"... and {len(problems) - _MAX_LISTED} more problems")
        raise ParameterError("; ".join(shown))


@dataclass(frozen=True)
class PedalTrace:
    """A recorded pedal: openings at strictly increasing times; validated on construction.

    Played by linear interpolation between the rows and held constant before the first
    and after the last (``numpy.interp``).

    Parameters
    ----------
    time_s : sequence of float
        Row times [s], finite, strictly increasing; at least 2 rows.
    opening : sequence of float
        Pedal opening of each row, within [0, 1].
    name : str
        What the trace is called in tables and file names (its file's stem); letters,
        digits, ``-`` and ``_``.

    Raises
    ------
    ParameterError
        Naming every bad row (1-based), its value and what is allowed.
    """

    time_s: tuple[float, ...]
    opening: tuple[float, ...]
    name: str = "trace"

    def __post_init__(self) -> None:
        try:
            times = tuple(float(t) for t in self.time_s)
            openings = tuple(float(x) for x in self.opening)
        except (TypeError, ValueError) as err:
            raise ParameterError(f"pedal trace values must be numbers: {err}") from err
        if len(times) != len(openings):
            raise ParameterError(
                f"pedal trace: {len(times)} times but {len(openings)} openings (one each per row)"
            )
        if len(times) < 2:
            raise ParameterError(f"pedal trace needs at least 2 rows, got {len(times)}")
        if self.name != trace_name(self.name) or not self.name:
            raise ParameterError(
                f"pedal trace name must be letters, digits, - and _, got {self.name!r}"
            )
        problems, before = [], None
        for k, (t, x) in enumerate(zip(times, openings, strict=True), 1):
            problems += _row_problems(f"pedal trace row {k}", t, x, before)
            before = t if math.isfinite(t) else before
        _raise(problems)
        object.__setattr__(self, "time_s", times)
        object.__setattr__(self, "opening", openings)

    def value(self, t_s: float) -> float:
        """Return the opening at time ``t_s`` [s] (within [0, 1])."""
        return float(np.interp(t_s, self.time_s, self.opening))

    def csv_text(self) -> str:
        """Return the trace as the CSV :func:`read_pedal_trace` reads back exactly."""
        rows = (f"{t!r},{x!r}" for t, x in zip(self.time_s, self.opening, strict=True))
        return "\n".join([",".join(TRACE_COLUMNS), *rows]) + "\n"

    @property
    def digest(self) -> str:
        """Return the SHA-256 of :meth:`csv_text` (hex): the trace's identity."""
        return hashlib.sha256(self.csv_text().encode()).hexdigest()


def _header(cells: list[str], where: str) -> dict[str, int]:
    """Return the column index of each of :data:`TRACE_COLUMNS` in a header row."""
    found: dict[str, int] = {}
    for k, cell in enumerate(cells):
        match = _CELL.match(cell)
        name = match.group(1).lower() if match else ""
        if name not in _UNITS:
            continue  # other columns are ignored
        unit = match.group(2)
        if unit is not None and unit != _UNITS[name]:
            raise ParameterError(
                f"{where}: column {name} must be in [{_UNITS[name]}], got [{unit}] "
                "(times in seconds, the opening as a fraction within [0, 1])"
            )
        if name in found:
            raise ParameterError(f"{where}: column {name} appears twice")
        found[name] = k
    missing = [c for c in TRACE_COLUMNS if c not in found]
    if missing:
        raise ParameterError(
            f"{where}: the header must name the columns {' and '.join(TRACE_COLUMNS)} "
            f"(optionally with their units: time [s], pedal [1]); missing {', '.join(missing)}, "
            f"got {','.join(cells)!r}"
        )
    return found


def read_pedal_trace(path: str | PathLike, name: str | None = None) -> PedalTrace:
    """Read a pedal trace from a CSV file.

    The format: comma-separated UTF-8 text; lines that are blank or start with ``#`` are
    skipped; the first other line is the header, naming the columns ``time`` and ``pedal``
    (any order, any case, optionally with their units ``time [s]``, ``pedal [1]``; other
    columns are ignored); then one row per line: time [s] and pedal opening within [0, 1],
    times strictly increasing, at least 2 rows.

    Parameters
    ----------
    path : path
        The CSV file.
    name : str or None
        The trace's name (:class:`PedalTrace`); None: the file's stem (:func:`trace_name`).

    Returns
    -------
    PedalTrace

    Raises
    ------
    ParameterError
        Naming the file, the line and the bad value with what is allowed; also for a
        missing or unreadable file.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        reason = "no such file" if isinstance(err, FileNotFoundError) else str(err)
        raise ParameterError(f"pedal trace {source}: cannot be read ({reason})") from err
    stem = trace_name(Path(path).stem) or "trace"
    return _parse(text, source, stem if name is None else name)


def _parse(text: str, source: str, name: str) -> PedalTrace:
    columns: dict[str, int] | None = None
    times: list[float] = []
    openings: list[float] = []
    problems: list[str] = []
    before = None
    for number, cells in enumerate(csv.reader(io.StringIO(text)), 1):
        if not cells or not "".join(cells).strip() or cells[0].lstrip().startswith("#"):
            continue
        where = f"pedal trace {source}, line {number}"
        if columns is None:
            columns = _header(cells, where)
            continue
        values = []
        for column in TRACE_COLUMNS:
            k = columns[column]
            cell = cells[k].strip() if k < len(cells) else ""
            try:
                values.append(float(cell))
            except ValueError:
                unit = "s" if column == "time" else "1, within [0, 1]"
                problems.append(f"{where}: {column} must be a number [{unit}], got {cell!r}")
        if len(values) < 2:
            continue
        t, x = values
        problems += _row_problems(where, t, x, before)
        before = t if math.isfinite(t) else before
        times.append(t)
        openings.append(x)
    if columns is None:
        problems.append(f"pedal trace {source}: no header line (time,pedal)")
    elif not problems and len(times) < 2:
        problems.append(f"pedal trace {source}: needs at least 2 rows, got {len(times)}")
    _raise(problems)
    return PedalTrace(tuple(times), tuple(openings), name)
