"""Step-test data: the validated StepTest record and the CSV reader."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from cosim.errors import StepDataError

__all__ = ["MIN_SAMPLES", "UNIFORM_RTOL", "StepTest", "load_csv"]

MIN_SAMPLES = 20
"""Fewest samples a step test may have."""

UNIFORM_RTOL = 1e-6
"""Relative spread of the sample intervals accepted as a uniform grid."""


def _label(rows: np.ndarray | None, k: int) -> tuple[str, int]:
    """Return ('line 17', 17) for file data or ('sample 3', 3) for arrays."""
    if rows is None:
        return f"sample {k}", k
    return f"line {int(rows[k])}", int(rows[k])


def _check_data(
    time_s: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    source: str,
    columns: tuple[str, str, str],
    rows: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return float copies of (t, u, y) or raise StepDataError naming the problem."""
    arrays = []
    for name, values in zip(columns, (time_s, u, y), strict=True):
        try:
            a = np.array(values, dtype=float)
        except (TypeError, ValueError) as err:
            raise StepDataError(
                f"{source}: column {name!r} must hold real numbers ({err})", source, name
            ) from err
        if a.ndim != 1:
            raise StepDataError(
                f"{source}: column {name!r} must be one-dimensional, got shape {a.shape}",
                source,
                name,
            )
        arrays.append(a)
    t, uu, yy = arrays
    if not t.size == uu.size == yy.size:
        raise StepDataError(
            f"{source}: time, input and output must have equal lengths, got "
            f"{t.size}, {uu.size} and {yy.size}",
            source,
        )
    if t.size < MIN_SAMPLES:
        raise StepDataError(
            f"{source}: {t.size} samples; identification needs at least {MIN_SAMPLES}",
            source,
            value=str(t.size),
        )
    for name, a in zip(columns, arrays, strict=True):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            where, row = _label(rows, int(bad[0]))
            raise StepDataError(
                f"{source}: column {name!r} has {float(a[bad[0]])!r} at {where}; every value "
                "must be a finite number",
                source,
                name,
                row,
                repr(float(a[bad[0]])),
            )
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        where, row = _label(rows, k)
        before, _ = _label(rows, k - 1)
        what = (
            f"is duplicated at {before} and {where} ({float(t[k])!r} s twice)"
            if step[k - 1] == 0.0
            else f"decreases at {where} ({float(t[k])!r} s after {float(t[k - 1])!r} s)"
        )
        raise StepDataError(
            f"{source}: time column {columns[0]!r} {what}; time must be strictly increasing",
            source,
            columns[0],
            row,
            repr(float(t[k])),
        )
    if np.all(uu == uu[0]):
        raise StepDataError(
            f"{source}: input column {columns[1]!r} is constant ({float(uu[0])!r} in all "
            f"{uu.size} samples); a step test needs an input that changes",
            source,
            columns[1],
            value=repr(float(uu[0])),
        )
    for a in arrays:
        a.setflags(write=False)
    return t, uu, yy


@dataclass(frozen=True, eq=False)
class StepTest:
    """One step test: sampled input and output of the system.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing, at least :data:`MIN_SAMPLES`.
    u : array of float
        Input (e.g. the pump command sigma_cmd [1] or a current [A]); not constant.
    y : array of float
        Output (e.g. the speed ratio [1]).
    name : str
        Label used in messages, reports and figures.

    Raises
    ------
    StepDataError
        For unequal lengths, too few samples, NaN or inf, time that is not strictly
        increasing, or a constant input.
    """

    time_s: np.ndarray
    u: np.ndarray
    y: np.ndarray
    name: str = "step test"

    def __post_init__(self) -> None:
        t, u, y = _check_data(self.time_s, self.u, self.y, self.name, ("time", "input", "output"))
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "y", y)

    @property
    def sample_time_s(self) -> float:
        """Return the mean sample interval [s]."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def is_uniform(self) -> bool:
        """Return True if the samples lie on a uniform grid (to 1e-6 of the interval)."""
        dt = np.diff(self.time_s)
        h = self.sample_time_s
        return bool(np.max(np.abs(dt - h)) <= UNIFORM_RTOL * h)


def load_csv(
    path: str | PathLike,
    time_col: str,
    input_col: str,
    output_col: str,
    name: str | None = None,
) -> StepTest:
    """Read a step test from a CSV file with a header line.

    The file is comma separated; the first line names the columns (quotes allowed, as
    FMPy writes them). Time is in seconds; input and output in any consistent unit.

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    time_col, input_col, output_col : str
        Header names of the time [s], input and output columns.
    name : str or None
        Name of the test; None uses the file name.

    Returns
    -------
    StepTest

    Raises
    ------
    StepDataError
        Naming the file, and the column, line and value where relevant: missing or
        unreadable file, no header, a line with the wrong number of fields, a value that
        is not a number, a missing column (the available ones are listed), fewer than
        :data:`MIN_SAMPLES` rows, NaN or inf, time not strictly increasing, constant input.
    """
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.reader(f))
    except FileNotFoundError as err:
        raise StepDataError(f"{source}: no such file", source) from err
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise StepDataError(
            f"{source}: cannot be read as a UTF-8 CSV text file ({err})", source
        ) from err
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise StepDataError(
            f"{source}: empty file; the first line must name the columns", source, row=1
        )
    header = [cell.strip() for cell in lines[0]]
    wanted = {"time": time_col, "input": input_col, "output": output_col}
    index = {}
    for role, col in wanted.items():
        if col not in header:
            raise StepDataError(
                f"{source}: no {role} column {col!r}; the columns are {header}", source, col
            )
        index[role] = header.index(col)
    values: list[list[float]] = []
    rows = []
    for line_no, cells in enumerate(lines[1:], start=2):
        if not cells or all(not c.strip() for c in cells):
            continue  # blank line
        if len(cells) != len(header):
            raise StepDataError(
                f"{source}: line {line_no} has {len(cells)} fields, the header has {len(header)}",
                source,
                row=line_no,
            )
        row = []
        for role in ("time", "input", "output"):
            text = cells[index[role]].strip()
            try:
                row.append(float(text))
            except ValueError as err:
                raise StepDataError(
                    f"{source}: line {line_no}, column {wanted[role]!r}: {text!r} is not a number",
                    source,
                    wanted[role],
                    line_no,
                    text,
                ) from err
        values.append(row)
        rows.append(line_no)
    a = np.array(values, dtype=float).reshape(-1, 3)
    t, u, y = _check_data(
        a[:, 0], a[:, 1], a[:, 2], source, (time_col, input_col, output_col), np.array(rows)
    )
    return StepTest(t, u, y, Path(path).name if name is None else name)
