"""Query table of a two-input FIS ("vector test") and its lookup."""

import bisect
import itertools
import math
from collections.abc import Sequence

import numpy as np

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mamdani import MATLAB_POINTS, MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable
from fuzzy_ctrl.params import LookupMode

__all__ = [
    "QueryTable",
    "format_table",
    "grid_points",
    "grid_table",
    "lookup",
    "query_table",
    "surface",
]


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


def grid_points(var: LinguisticVariable, step: float) -> np.ndarray:
    """Return an even grid over a variable's range plus every corner of its sets.

    Between two grid points no set of the variable has a corner, so the
    memberships, though not the centroid, are linear there.

    Parameters
    ----------
    var : LinguisticVariable
    step : float, > 0
        Spacing of the even grid, in the variable's unit; the range must be a whole
        number of steps (to 1e-9).

    Returns
    -------
    numpy.ndarray
        Sorted unique points, from the range start to its end (a corner within
        1e-9 of the range of an even point is not added again).
    """
    low, high = var.range
    n = (high - low) / step if step > 0 else math.nan
    if not (math.isfinite(n) and n >= 1 and abs(n - round(n)) < 1e-9):
        raise ControllerError(
            f"grid step of {var.name!r} must be > 0 and divide its range [{low:g}, {high:g}], "
            f"got {step}"
        )
    even = np.linspace(low, high, round(n) + 1)
    corners = [
        x
        for t in var.terms
        for x, _ in t.corners
        if low < x < high and np.min(np.abs(even - x)) > 1e-9 * (high - low)
    ]
    return np.unique(np.concatenate([even, corners]))


def grid_table(fis: MamdaniFis, steps: tuple[float, float]) -> "QueryTable":
    """Tabulate a two-input FIS on :func:`grid_points` of both inputs.

    Parameters
    ----------
    fis : MamdaniFis
        Two inputs (exact centroid).
    steps : tuple of float, > 0
        Even-grid spacing of the first and second input, in their units.

    Returns
    -------
    QueryTable
        Rows: first input; columns: second input.
    """
    if len(fis.inputs) != 2 or len(steps) != 2:
        raise ControllerError(
            f"a grid table needs a 2-input FIS and 2 steps, got {len(fis.inputs)} inputs "
            f"and {len(steps)} steps"
        )
    rows, cols = (grid_points(v, h) for v, h in zip(fis.inputs, steps, strict=True))
    r, c = np.meshgrid(rows, cols, indexing="ij")
    return QueryTable(fis.evaluate(r, c), rows.tolist(), cols.tolist())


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


def _axis(points: "int | Sequence[float]", n: int, name: str) -> list[float]:
    """Return the grid points of one table axis (see :class:`QueryTable`)."""
    if isinstance(points, int | np.integer) and not isinstance(points, bool):
        return [float(points + k) for k in range(n)]
    axis = [float(v) for v in points]
    if len(axis) != n or not all(math.isfinite(v) for v in axis):
        raise ControllerError(f"{name} points must be {n} finite numbers, got {points!r}")
    if any(b <= a for a, b in itertools.pairwise(axis)):
        raise ControllerError(f"{name} points must be strictly increasing, got {axis}")
    return axis


def _locate(axis: list[float], x: float) -> tuple[int, float]:
    """Return the cell i (axis[i] <= x <= axis[i+1]) and the fraction in it; x clamped."""
    last = len(axis) - 2
    i = bisect.bisect_right(axis, x) - 1
    i = 0 if i < 0 else (last if i > last else i)
    frac = (x - axis[i]) / (axis[i + 1] - axis[i])
    return i, (0.0 if frac < 0.0 else (1.0 if frac > 1.0 else frac))


class QueryTable:
    """Pure-Python lookup in a query table (fast single-point access).

    Parameters
    ----------
    table : array_like, shape (rows, columns)
        Output values at the grid points.
    rows, columns : int or sequence of float
        Grid points of the first and second input: an int is the first of
        consecutive integers (the paper's "vector test", e.g. 0 for I = 0..8 and
        -5 for E = -5..5); a sequence gives every point, strictly increasing.
    """

    def __init__(
        self,
        table: np.ndarray,
        rows: "int | Sequence[float]",
        columns: "int | Sequence[float]",
    ) -> None:
        values = np.asarray(table, dtype=float)
        if values.ndim != 2 or min(values.shape) < 2 or not np.isfinite(values).all():
            raise ControllerError(
                f"query table must be a finite 2-D array of at least 2 x 2, got shape "
                f"{values.shape}"
            )
        self.rows: list[list[float]] = values.tolist()
        self.row_points = _axis(rows, values.shape[0], "row")
        self.column_points = _axis(columns, values.shape[1], "column")

    def nearest(self, x1: float, x2: float) -> float:
        """Return the entry at the nearest grid point.

        Ties go to the upper point; inputs outside the table are clamped to its edge.

        Parameters
        ----------
        x1, x2 : float
            Row and column input (for the rate FIS: I [1] and E [1]).

        Returns
        -------
        float
            Table entry (output units).
        """
        i, fu = _locate(self.row_points, x1)
        j, fv = _locate(self.column_points, x2)
        return self.rows[i + (fu >= 0.5)][j + (fv >= 0.5)]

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
            Interpolated value (output units).
        """
        i, fu = _locate(self.row_points, x1)
        j, fv = _locate(self.column_points, x2)
        r0, r1 = self.rows[i], self.rows[i + 1]
        low = r0[j] + fv * (r0[j + 1] - r0[j])
        high = r1[j] + fv * (r1[j + 1] - r1[j])
        return low + fu * (high - low)


def lookup(table: QueryTable, fis: MamdaniFis, mode: LookupMode, x1: float, x2: float) -> float:
    """Read a two-input FIS by its query table (nearest, bilinear) or by inference.

    Parameters
    ----------
    table : QueryTable
        The FIS's query table.
    fis : MamdaniFis
        The FIS itself (for ``LookupMode.INFERENCE``).
    mode : LookupMode
    x1, x2 : float
        Row and column input (for the rate FIS: I [1] and E [1]).
    """
    if mode is LookupMode.NEAREST:
        return table.nearest(x1, x2)
    if mode is LookupMode.BILINEAR:
        return table.bilinear(x1, x2)
    return float(fis.evaluate(x1, x2))
