"""Triangular and trapezoidal membership functions and linguistic variables."""

import itertools
import math
from dataclasses import dataclass

import numpy as np

from fuzzy_ctrl.errors import ControllerError

__all__ = ["LinguisticVariable", "MembershipFunction", "evenly_spaced_terms", "triangle_terms"]

_N_PARAMS = {"trimf": 3, "trapmf": 4}


@dataclass(frozen=True)
class MembershipFunction:
    """A named triangular or trapezoidal membership function.

    The shapes and the values at the corner points follow MATLAB's ``trimf`` and
    ``trapmf``: ``trimf [a b c]`` is 0 outside ``(a, c)`` and 1 at ``b``; a vertical
    side (``a == b`` or ``b == c``) makes a shoulder that is 1 at that end.

    Parameters
    ----------
    name : str
        Term label, e.g. ``"VS"``.
    kind : {"trimf", "trapmf"}
    params : tuple of float
        Corner abscissae, non-decreasing: ``(a, b, c)`` or ``(a, b, c, d)``.
    """

    name: str
    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in _N_PARAMS:
            raise ControllerError(
                f"membership function kind of {self.name!r} must be one of "
                f"{sorted(_N_PARAMS)}, got {self.kind!r}"
            )
        params = tuple(float(v) for v in self.params)
        if len(params) != _N_PARAMS[self.kind]:
            raise ControllerError(
                f"{self.kind} {self.name!r} needs {_N_PARAMS[self.kind]} parameters, "
                f"got {len(params)}"
            )
        if not all(math.isfinite(v) for v in params) or any(
            b < a for a, b in itertools.pairwise(params)
        ):
            raise ControllerError(
                f"{self.kind} {self.name!r} parameters must be finite and non-decreasing, "
                f"got {list(params)}"
            )
        if params[0] == params[-1]:
            raise ControllerError(
                f"{self.kind} {self.name!r} must have a support of non-zero width, "
                f"got {list(params)}"
            )
        object.__setattr__(self, "params", params)

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """Corner points ``(x, mu)`` of the shape, left to right."""
        if self.kind == "trimf":
            a, b, c = self.params
            return ((a, 0.0), (b, 1.0), (c, 0.0))
        a, b, c, d = self.params
        return ((a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0))

    def __call__(self, x: np.ndarray | float) -> np.ndarray:
        """Return the membership degree, elementwise.

        Parameters
        ----------
        x : float or array_like
            Value(s) in the variable's unit.

        Returns
        -------
        ndarray
            Degree within [0, 1], the shape of ``x``.
        """
        x = np.asarray(x, dtype=float)
        if self.kind == "trimf":
            a, b, c = self.params
            y = np.zeros_like(x)
            if a != b:
                y = np.where((a < x) & (x < b), (x - a) / (b - a), y)
            if b != c:
                y = np.where((b < x) & (x < c), (c - x) / (c - b), y)
            return np.where(x == b, 1.0, y)
        a, b, c, d = self.params
        rise = np.ones_like(x) if a == b else np.clip((x - a) / (b - a), 0.0, 1.0)
        rise = np.where(x < a, 0.0, np.where(x >= b, 1.0, rise))
        fall = np.ones_like(x) if c == d else np.clip((d - x) / (d - c), 0.0, 1.0)
        fall = np.where(x > d, 0.0, np.where(x <= c, 1.0, fall))
        return np.minimum(rise, fall)


@dataclass(frozen=True)
class LinguisticVariable:
    """A fuzzy input or output variable: a range and its terms.

    Parameters
    ----------
    name : str
        Variable name, a valid identifier (FCL needs one).
    range : tuple of float
        Universe ``(low, high)``, ``low < high``, in the variable's own unit.
    terms : tuple of MembershipFunction
        The fuzzy sets, in order; names must be unique.
    """

    name: str
    range: tuple[float, float]
    terms: tuple[MembershipFunction, ...]

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ControllerError(f"variable name must be an identifier, got {self.name!r}")
        low, high = (float(v) for v in self.range)
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise ControllerError(
                f"range of {self.name!r} must be finite with low < high, got {self.range}"
            )
        object.__setattr__(self, "range", (low, high))
        terms = tuple(self.terms)
        names = [t.name for t in terms]
        if not terms or len(set(names)) != len(names):
            raise ControllerError(
                f"terms of {self.name!r} must be a non-empty list of unique names, got {names}"
            )
        object.__setattr__(self, "terms", terms)

    @property
    def term_names(self) -> tuple[str, ...]:
        """Term labels in order."""
        return tuple(t.name for t in self.terms)

    def term_index(self, name: str) -> int:
        """Return the 0-based index of a term.

        Parameters
        ----------
        name : str
            Term label.

        Returns
        -------
        int

        Raises
        ------
        ControllerError
            If there is no such term (the terms are named).
        """
        try:
            return self.term_names.index(name)
        except ValueError:
            raise ControllerError(
                f"variable {self.name!r} has no term {name!r}; terms are {list(self.term_names)}"
            ) from None


def evenly_spaced_terms(
    names: tuple[str, ...], low: float, high: float
) -> tuple[MembershipFunction, ...]:
    """Return evenly spaced triangles, shoulders at the ends.

    Parameters
    ----------
    names : tuple of str
        Term labels, at least two, from ``low`` to ``high``.
    low, high : float
        Range ends; the first peak is at ``low``, the last at ``high``.

    Returns
    -------
    tuple of MembershipFunction
        :func:`triangle_terms` with peaks ``numpy.linspace(low, high, len(names))``.
    """
    if len(names) < 2:
        raise ControllerError(f"evenly spaced terms need at least 2 names, got {len(names)}")
    return triangle_terms(names, tuple(np.linspace(low, high, len(names)).tolist()))


def triangle_terms(
    names: tuple[str, ...], peaks: tuple[float, ...]
) -> tuple[MembershipFunction, ...]:
    """Return triangles peaking at `peaks`, each reaching 0 at its neighbours' peaks.

    Parameters
    ----------
    names : tuple of str
        Term labels, at least two.
    peaks : tuple of float
        One peak per name, strictly increasing; the first and last are the range ends,
        where the end sets are half triangles (shoulders, 1 at the end).

    Returns
    -------
    tuple of MembershipFunction
        ``trimf`` sets, a partition of unity over the range.
    """
    if len(names) < 2 or len(peaks) != len(names):
        raise ControllerError(
            f"triangle terms need at least 2 names and one peak per name, got {len(names)} "
            f"names and {len(peaks)} peaks"
        )
    if any(b <= a for a, b in itertools.pairwise(peaks)):
        raise ControllerError(f"the peaks of {names} must increase strictly, got {peaks}")
    ends = [peaks[0], *peaks, peaks[-1]]
    return tuple(
        MembershipFunction(name, "trimf", (ends[k], ends[k + 1], ends[k + 2]))
        for k, name in enumerate(names)
    )
