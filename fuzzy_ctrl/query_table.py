"""Query table of a two-input FIS ("vector test") and its lookup."""

import math

import numpy as np

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mamdani import MATLAB_POINTS, MamdaniFis

__all__ = ["QueryTable", "format_table", "query_table", "surface"]


def _integer_points(low: float, high: float, name: str) -> np.ndarray:
    start, stop = math.ceil(low), math.floor(high)
    if stop <= start:
        raise ControllerError(f"range of {name!r} holds fewer than 2 integers: [{low}, {high}]")
    return np.arange(start, stop + 1, dtype=float)


def query_table(
    fis: MamdaniFis, centroid: str = "exact", n_points: int = MATLAB_POINTS
) -> np.ndarray:
    """Evaluate a two-input FIS at every integer input point.

    Parameters
    ----------
    fis : MamdaniFis
        Two inputs; for :func:`~fuzzy_ctrl.rate.rate_fis` rows are I = 0..8 and
        columns E = -5..5.
    centroid, n_points
        As :meth:`MamdaniFis.evaluate`.

    Returns
    -------
    numpy.ndarray
        Shape (rows, columns), output in output-universe units (0..10 for the
        rate FIS, 9 x 11).
    """
    if len(fis.inputs) != 2:
        raise ControllerError(f"a query table needs a 2-input FIS, got {len(fis.inputs)} inputs")
    rows = _integer_points(*fis.inputs[0].range, fis.inputs[0].name)
    cols = _integer_points(*fis.inputs[1].range, fis.inputs[1].name)
    r, c = np.meshgrid(rows, cols, indexing="ij")
    return fis.evaluate(r, c, centroid=centroid, n_points=n_points)


def surface(
    fis: MamdaniFis, n: int = 41, centroid: str = "exact"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the control surface of a two-input FIS on an n x n grid.

    Parameters
    ----------
    fis : MamdaniFis
        Two inputs.
    n : int, >= 2
        Grid points per input, evenly spaced over its range.
    centroid : {"exact", "discrete"}
        As :meth:`MamdaniFis.evaluate`.

    Returns
    -------
    x1, x2, y : numpy.ndarray
        Input grids (``indexing="ij"``) and the output, each shape (n, n).
    """
    g1 = np.linspace(*fis.inputs[0].range, n)
    g2 = np.linspace(*fis.inputs[1].range, n)
    x1, x2 = np.meshgrid(g1, g2, indexing="ij")
    return x1, x2, fis.evaluate(x1, x2, centroid=centroid)


def format_table(
    table: np.ndarray, row_start: int, col_start: int, csv: bool = False, digits: int = 3
) -> str:
    """Return a query table as aligned text or CSV.

    Parameters
    ----------
    table : numpy.ndarray, shape (rows, columns)
    row_start, col_start : int
        Integer input values of the first row and column.
    csv : bool
        CSV with a header row ``I\\E,-5,...,5`` instead of aligned text.
    digits : int
        Decimals printed.
    """
    cols = [str(col_start + j) for j in range(table.shape[1])]
    lines = []
    if csv:
        lines.append(",".join(["I\\E", *cols]))
        for i, row in enumerate(table):
            lines.append(",".join([str(row_start + i), *(f"{v:.{digits}f}" for v in row)]))
        return "\n".join(lines) + "\n"
    width = digits + 4
    lines.append("I\\E".rjust(4) + "".join(c.rjust(width) for c in cols))
    for i, row in enumerate(table):
        lines.append(str(row_start + i).rjust(4) + "".join(f"{v:{width}.{digits}f}" for v in row))
    return "\n".join(lines) + "\n"


class QueryTable:
    """Pure-Python lookup in a query table (fast single-point access).

    Parameters
    ----------
    table : array_like, shape (rows, columns)
        Output values at integer inputs.
    row_start, col_start : int
        Input values of the first row and the first column.
    """

    def __init__(self, table: np.ndarray, row_start: int, col_start: int) -> None:
        values = np.asarray(table, dtype=float)
        if values.ndim != 2 or min(values.shape) < 2 or not np.isfinite(values).all():
            raise ControllerError(
                f"query table must be a finite 2-D array of at least 2 x 2, got shape "
                f"{values.shape}"
            )
        self.rows: list[list[float]] = values.tolist()
        self.row_start = int(row_start)
        self.col_start = int(col_start)
        self._imax = values.shape[0] - 1
        self._jmax = values.shape[1] - 1

    def nearest(self, x1: float, x2: float) -> float:
        """Return the entry at the nearest integer inputs.

        Ties round up; inputs outside the table are clamped to its edge.

        Parameters
        ----------
        x1, x2 : float
            Row and column input (for the rate FIS: I [1] and E [1]).

        Returns
        -------
        float
            Table entry (output-universe units).
        """
        i = math.floor(x1 - self.row_start + 0.5)
        j = math.floor(x2 - self.col_start + 0.5)
        i = 0 if i < 0 else (self._imax if i > self._imax else i)
        j = 0 if j < 0 else (self._jmax if j > self._jmax else j)
        return self.rows[i][j]

    def bilinear(self, x1: float, x2: float) -> float:
        """Return the bilinear interpolation of the table.

        Inputs outside the table are clamped to its edge.

        Parameters
        ----------
        x1, x2 : float
            Row and column input (for the rate FIS: I [1] and E [1]).

        Returns
        -------
        float
            Interpolated value (output-universe units).
        """
        u = x1 - self.row_start
        v = x2 - self.col_start
        u = 0.0 if u < 0.0 else (self._imax if u > self._imax else u)
        v = 0.0 if v < 0.0 else (self._jmax if v > self._jmax else v)
        i = min(int(u), self._imax - 1)
        j = min(int(v), self._jmax - 1)
        fu, fv = u - i, v - j
        r0, r1 = self.rows[i], self.rows[i + 1]
        low = r0[j] + fv * (r0[j + 1] - r0[j])
        high = r1[j] + fv * (r1[j + 1] - r1[j])
        return low + fu * (high - low)
