"""Recordings: a structured array with ``time`` first; FMPy-format CSV files."""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike

import numpy as np
from fmpy.util import read_csv as _fmpy_read_csv

__all__ = ["Recorder", "read_csv", "write_csv"]

_DTYPES = {"Real": np.float64, "Integer": np.int32, "Boolean": np.bool_}


class Recorder:
    """Collect one row per communication point into a preallocated array.

    The master's own observer (:class:`cosim.engine.observers.Observer`).

    Parameters
    ----------
    names : sequence of str
        Column names (``instance.variable``), without ``time``.
    types : sequence of str
        FMI type of each column: ``Real``, ``Integer`` or ``Boolean``.
    capacity : int, >= 0
        Expected number of rows; the array grows if more are appended.
    """

    def __init__(self, names: Sequence[str], types: Sequence[str], capacity: int) -> None:
        if len(names) != len(types):
            raise ValueError(f"got {len(names)} names but {len(types)} types")
        if "time" in names:
            raise ValueError("'time' is reserved for the first column")
        self.dtype = np.dtype(
            [("time", np.float64)] + [(n, _DTYPES[t]) for n, t in zip(names, types, strict=True)]
        )
        self._data = np.zeros(max(1, capacity), dtype=self.dtype)
        self._rows = 0

    def observe(self, time_s: float, values: Sequence[float | int | bool]) -> None:
        """Append one row.

        Parameters
        ----------
        time_s : float
            Time of the row [s].
        values : sequence
            One value per column, in the order of ``names``.
        """
        if self._rows == len(self._data):
            self._data = np.concatenate([self._data, np.zeros_like(self._data)])
        self._data[self._rows] = (time_s, *values)
        self._rows += 1

    def result(self) -> np.ndarray:
        """Return the rows recorded so far (a copy)."""
        return self._data[: self._rows].copy()


def write_csv(path: str | PathLike, result: np.ndarray) -> None:
    """Write a recording in FMPy's CSV convention, as ``fmpy.util.write_csv`` writes it.

    The header holds the quoted column names, ``"time"`` first; one row per
    communication point, every number in its shortest exact form; Booleans are written
    as 0/1 so that :func:`read_csv` and ``fmpy.util.read_csv`` read every column back as
    numbers. The bytes are those of ``fmpy.util.write_csv`` (a test compares them), in
    about half its time.

    Parameters
    ----------
    path : str or path-like
    result : numpy.ndarray
        Structured array with ``time`` as its first field.
    """
    names = result.dtype.names or ()
    if not names or names[0] != "time":
        raise ValueError("a recording must be a structured array with 'time' first")
    columns = [
        (result[n].astype(np.int8) if result.dtype[n] == np.bool_ else result[n]).tolist()
        for n in names
    ]
    with open(path, "w", encoding="utf-8") as csv:
        csv.write(",".join(f'"{n}"' for n in names) + "\n")
        csv.writelines(",".join(map(str, row)) + "\n" for row in zip(*columns, strict=True))


def read_csv(path: str | PathLike) -> np.ndarray:
    """Read a CSV file written by :func:`write_csv` (or by FMPy).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    numpy.ndarray
        Structured array, all columns float64.
    """
    return _fmpy_read_csv(path)
