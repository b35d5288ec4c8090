"""Mamdani inference with MATLAB's defaults and an exact centroid."""

from dataclasses import dataclass, field

import numpy as np

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mf import LinguisticVariable
from fuzzy_ctrl.rules import Rule

__all__ = ["CENTROID_MODES", "MATLAB_POINTS", "MamdaniFis"]

#: Centroid modes of :meth:`MamdaniFis.evaluate`.
CENTROID_MODES = ("exact", "discrete")
#: Number of output samples of MATLAB ``evalfis`` (its ``NumSamplePoints`` default).
MATLAB_POINTS = 101
_CHUNK = 8192
_TINY = 1e-12


@dataclass(frozen=True)
class _PiecewiseLinear:
    """Output terms on the intervals where none of them kinks or two of them cross.

    On such an interval every term is a line and their order is fixed, so the
    minimum of any subset of clipped terms is one line clipped at the smallest
    level. The aggregated set (the maximum) then follows by inclusion-exclusion
    over the subsets of the terms active on the interval.
    """

    left: np.ndarray  # (J,) interval starts
    right: np.ndarray  # (J,) interval ends
    term: np.ndarray  # (J, m) active term index; n_terms for padding (level 0)
    subsets: tuple[tuple[float, tuple[int, ...], np.ndarray, np.ndarray], ...]
    # (sign, slots, slope (J,), offset (J,)) of the lowest line of each subset


def _lines(terms, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return slope and offset of every term on every interval, shape (J, T)."""
    a, b = edges[:-1], edges[1:]
    y1, y2 = a + (b - a) / 3.0, a + 2.0 * (b - a) / 3.0
    f1 = np.stack([t(y1) for t in terms], axis=1)
    f2 = np.stack([t(y2) for t in terms], axis=1)
    slope = (f2 - f1) / ((y2 - y1)[:, None])
    return slope, f1 - slope * y1[:, None]


def _piecewise_linear(output: LinguisticVariable) -> _PiecewiseLinear:
    """Split the output range where any term kinks or two terms cross."""
    low, high = output.range
    xs = {low, high}
    xs.update(min(max(x, low), high) for t in output.terms for x, _ in t.corners)
    edges = np.array(sorted(xs))
    slope, offset = _lines(output.terms, edges)
    for j in range(len(edges) - 1):
        for c in range(len(output.terms)):
            for d in range(c + 1, len(output.terms)):
                dp = slope[j, c] - slope[j, d]
                if abs(dp) > _TINY:
                    x = (offset[j, d] - offset[j, c]) / dp
                    if edges[j] + _TINY < x < edges[j + 1] - _TINY:
                        xs.add(float(x))
    edges = np.array(sorted(xs))
    slope, offset = _lines(output.terms, edges)
    a, b = edges[:-1], edges[1:]
    active = (np.maximum(slope * a[:, None], slope * b[:, None]) + offset) > _TINY
    m = max(1, int(active.sum(axis=1).max()))
    n_terms = len(output.terms)
    term = np.full((len(a), m), n_terms)
    sl = np.zeros((len(a), m))
    off = np.zeros((len(a), m))
    for j in range(len(a)):
        idx = np.flatnonzero(active[j])
        term[j, : len(idx)] = idx
        sl[j, : len(idx)] = slope[j, idx]
        off[j, : len(idx)] = offset[j, idx]
    mid = 0.5 * (a + b)
    subsets = []
    for mask in range(1, 2**m):
        slots = tuple(k for k in range(m) if mask >> k & 1)
        lowest = np.array(slots)[np.argmin(sl[:, slots] * mid[:, None] + off[:, slots], axis=1)]
        rows = np.arange(len(a))
        sign = 1.0 if len(slots) % 2 else -1.0
        subsets.append((sign, slots, sl[rows, lowest], off[rows, lowest]))
    return _PiecewiseLinear(a, b, term, tuple(subsets))


def _clipped_line_integrals(beta, p, q, a, b) -> tuple[np.ndarray, np.ndarray]:
    """Return the integral and first moment of min(beta, p*y + q) over [a, b]."""
    flat = np.abs(p) <= _TINY
    cross = (beta - q) / np.where(flat, 1.0, p)
    cross = np.where(flat, np.where(q <= beta, b, a), np.clip(cross, a, b))
    rising = p >= 0.0  # line below beta left of the crossing (flat: all or nothing)
    lo, hi = np.where(rising, a, cross), np.where(rising, cross, b)
    c_lo, c_hi = np.where(rising, cross, a), np.where(rising, b, cross)
    area = 0.5 * p * (hi * hi - lo * lo) + q * (hi - lo) + beta * (c_hi - c_lo)
    moment = (
        p * (hi**3 - lo**3) / 3.0
        + 0.5 * q * (hi * hi - lo * lo)
        + 0.5 * beta * (c_hi * c_hi - c_lo * c_lo)
    )
    return area, moment


@dataclass(frozen=True)
class MamdaniFis:
    """A multi-input, single-output Mamdani fuzzy inference system.

    Operators are MATLAB's Mamdani defaults and are fixed: AND = min, OR = max,
    NOT = 1 - mu, implication = min, aggregation = max, defuzzification = centroid.
    Inputs outside an input range are clamped to it. When no rule fires the output
    is the middle of the output range (as MATLAB ``evalfis``).

    Parameters
    ----------
    name : str
    inputs : tuple of LinguisticVariable
    output : LinguisticVariable
    rules : tuple of Rule
    """

    name: str
    inputs: tuple[LinguisticVariable, ...]
    output: LinguisticVariable
    rules: tuple[Rule, ...]
    _pwl: _PiecewiseLinear = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "rules", tuple(self.rules))
        if not self.inputs or not self.rules:
            raise ControllerError(
                f"FIS {self.name!r} needs at least one input and one rule, "
                f"got {len(self.inputs)} inputs and {len(self.rules)} rules"
            )
        for k, rule in enumerate(self.rules, start=1):
            if len(rule.antecedent) != len(self.inputs):
                raise ControllerError(
                    f"rule {k} of {self.name!r} has {len(rule.antecedent)} clauses, "
                    f"expected {len(self.inputs)} (one per input)"
                )
            for var, code in zip(self.inputs, rule.antecedent, strict=True):
                if abs(code) > len(var.terms):
                    raise ControllerError(
                        f"rule {k} of {self.name!r}: term index {code} of input "
                        f"{var.name!r} must be within [-{len(var.terms)}, {len(var.terms)}]"
                    )
            if rule.consequent > len(self.output.terms):
                raise ControllerError(
                    f"rule {k} of {self.name!r}: output term index {rule.consequent} must be "
                    f"within [1, {len(self.output.terms)}]"
                )
        object.__setattr__(self, "_pwl", _piecewise_linear(self.output))

    def _levels(self, x: list[np.ndarray]) -> np.ndarray:
        """Return the aggregated level of each output term, shape (n, T)."""
        tables = []
        for var, xv in zip(self.inputs, x, strict=True):
            mu = np.stack([t(xv) for t in var.terms])
            tables.append(np.concatenate([mu, 1.0 - mu]))
        n = x[0].shape[0]
        levels = np.zeros((n, len(self.output.terms)))
        for rule in self.rules:
            clauses = [
                tables[v][code - 1 if code > 0 else len(self.inputs[v].terms) - code - 1]
                for v, code in enumerate(rule.antecedent)
                if code
            ]
            reduce = np.minimum if rule.connective == "and" else np.maximum
            strength = reduce.reduce(clauses) if len(clauses) > 1 else clauses[0]
            c = rule.consequent - 1
            np.maximum(levels[:, c], rule.weight * strength, out=levels[:, c])
        return levels

    def _exact_centroid(self, levels: np.ndarray) -> np.ndarray:
        """Integrate the clipped-and-aggregated output set exactly."""
        pwl = self._pwl
        padded = np.concatenate([levels, np.zeros((levels.shape[0], 1))], axis=1)
        alpha = padded[:, pwl.term]  # (n, J, m)
        area = np.zeros(levels.shape[0])
        moment = np.zeros(levels.shape[0])
        for sign, slots, p, q in pwl.subsets:
            beta = alpha[:, :, slots[0]]
            for k in slots[1:]:
                beta = np.minimum(beta, alpha[:, :, k])
            a_part, m_part = _clipped_line_integrals(beta, p, q, pwl.left, pwl.right)
            area += sign * a_part.sum(axis=1)
            moment += sign * m_part.sum(axis=1)
        return self._ratio(moment, area)

    def _discrete_centroid(self, levels: np.ndarray, n_points: int) -> np.ndarray:
        """Centroid of the aggregated set sampled at ``n_points`` points."""
        y = np.linspace(*self.output.range, n_points)
        mu_terms = np.stack([t(y) for t in self.output.terms])  # (T, N)
        mu = np.minimum(levels[:, :, None], mu_terms[None]).max(axis=1)
        return self._ratio(mu @ y, mu.sum(axis=1))

    def _ratio(self, moment: np.ndarray, area: np.ndarray) -> np.ndarray:
        middle = 0.5 * (self.output.range[0] + self.output.range[1])
        ok = area > _TINY
        return np.where(ok, moment / np.where(ok, area, 1.0), middle)

    def evaluate(
        self, *x: np.ndarray | float, centroid: str = "exact", n_points: int = MATLAB_POINTS
    ) -> np.ndarray:
        """Return the crisp output for broadcastable input arrays.

        Parameters
        ----------
        *x : array_like
            One array per input, in the input's unit; clamped to its range.
        centroid : {"exact", "discrete"}
            ``"exact"`` integrates the piecewise-linear aggregated set exactly;
            ``"discrete"`` samples it at ``n_points`` evenly spaced points, as
            MATLAB ``evalfis`` does with 101 points.
        n_points : int, >= 2
            Output samples of the discrete centroid.

        Returns
        -------
        numpy.ndarray
            Crisp output in the output's unit, shape of the broadcast inputs.
        """
        if len(x) != len(self.inputs):
            raise ControllerError(
                f"FIS {self.name!r} takes {len(self.inputs)} inputs, got {len(x)}"
            )
        if centroid not in CENTROID_MODES:
            raise ControllerError(
                f"centroid mode must be one of {list(CENTROID_MODES)}, got {centroid!r}"
            )
        if int(n_points) < 2:
            raise ControllerError(f"number of centroid points must be >= 2, got {n_points}")
        arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in x))
        shape = arrays[0].shape
        flat = []
        for var, xv in zip(self.inputs, arrays, strict=True):
            if not np.isfinite(xv).all():
                bad = xv[~np.isfinite(xv)].flat[0]
                raise ControllerError(
                    f"input {var.name!r} must be finite, within [{var.range[0]:g}, "
                    f"{var.range[1]:g}] (clamped), got {bad}"
                )
            flat.append(np.clip(xv.ravel(), *var.range))
        out = np.empty(flat[0].shape[0])
        for start in range(0, out.shape[0], _CHUNK):
            part = [v[start : start + _CHUNK] for v in flat]
            levels = self._levels(part)
            if centroid == "exact":
                out[start : start + _CHUNK] = self._exact_centroid(levels)
            else:
                out[start : start + _CHUNK] = self._discrete_centroid(levels, int(n_points))
        return out.reshape(shape)
