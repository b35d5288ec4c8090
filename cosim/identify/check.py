"""Model checks: NRMSE fit and residual correlations (as MATLAB compare and resid)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from cosim.errors import IdentificationError
from cosim.identify.data import StepTest

__all__ = [
    "RESID_CONFIDENCE",
    "ResidualCheck",
    "fit_percent",
    "pole_error",
    "pooled_fit",
    "residual_check",
]

RESID_CONFIDENCE = 0.99
"""Confidence level of the residual-correlation bounds (MATLAB ``resid`` default)."""


def fit_percent(y: np.ndarray, y_model: np.ndarray) -> float:
    """Return the NRMSE fit 100 (1 - ||y - y_model|| / ||y - mean(y)||) [%].

    MATLAB's ``compare`` convention: 100 is a perfect fit, 0 is no better than the
    mean, negative is worse.

    Parameters
    ----------
    y, y_model : array of float
        Measured and modelled output, same length.

    Returns
    -------
    float
    """
    y = np.asarray(y, dtype=float)
    y_model = np.asarray(y_model, dtype=float)
    return float(100.0 * (1.0 - np.linalg.norm(y - y_model) / np.linalg.norm(y - np.mean(y))))


def pooled_fit(tests: Sequence[StepTest], sims: Sequence[np.ndarray]) -> float:
    """NRMSE fit of several tests: residual norm over the norm of y - mean(y) per test."""
    err = math.sqrt(sum(float(np.sum((t.y - s) ** 2)) for t, s in zip(tests, sims, strict=True)))
    ref = math.sqrt(sum(float(np.sum((t.y - np.mean(t.y)) ** 2)) for t in tests))
    return 100.0 * (1.0 - err / ref)


@dataclass(frozen=True, eq=False)
class ResidualCheck:
    """Residual whiteness and input-residual independence (as MATLAB ``resid``).

    Parameters
    ----------
    name : str
        The step test.
    lags : int
        Largest lag M [samples].
    autocorrelation : ndarray, shape (M,)
        r_ee(tau) / r_ee(0) for tau = 1..M.
    cross_correlation : ndarray, shape (2M + 1,)
        r_eu(tau) / sqrt(r_ee(0) r_uu(0)) for tau = -M..M (positive tau: residual
        after input).
    bound : float
        99 % bound z_0.995 / sqrt(N) = 2.576 / sqrt(N).
    """

    name: str
    lags: int
    autocorrelation: np.ndarray
    cross_correlation: np.ndarray
    bound: float

    @property
    def autocorrelation_outside(self) -> int:
        """Return how many autocorrelation lags exceed the bound."""
        return int(np.sum(np.abs(self.autocorrelation) > self.bound))

    @property
    def cross_correlation_outside(self) -> int:
        """Return how many cross-correlation lags exceed the bound."""
        return int(np.sum(np.abs(self.cross_correlation) > self.bound))

    @property
    def white(self) -> bool:
        """Return True if every autocorrelation lag is within the bound.

        Each lag of a truly white residual exceeds the 99 % bound with probability
        0.01, so one excursion among 25 lags (22 % of white residuals) is not by
        itself a rejection; see the counts.
        """
        return self.autocorrelation_outside == 0

    @property
    def independent(self) -> bool:
        """Return True if every input-residual cross-correlation is within the bound."""
        return self.cross_correlation_outside == 0

    def as_dict(self) -> dict[str, object]:
        """Return a JSON-ready summary (the largest correlations, not every lag)."""
        return {
            "name": self.name,
            "lags": self.lags,
            "bound": self.bound,
            "max_abs_autocorrelation": float(np.max(np.abs(self.autocorrelation))),
            "max_abs_cross_correlation": float(np.max(np.abs(self.cross_correlation))),
            "autocorrelation_outside": self.autocorrelation_outside,
            "cross_correlation_outside": self.cross_correlation_outside,
            "white": self.white,
            "independent": self.independent,
        }


def residual_check(
    residual: np.ndarray, u: np.ndarray, lags: int = 25, name: str = "step test"
) -> ResidualCheck:
    """Return the normalised residual correlations and their 99 % bound.

    Means are removed first. r_ee(tau) = sum_t e(t) e(t + tau), r_eu(tau) =
    sum_t e(t + tau) u(t), normalised by r_ee(0) and sqrt(r_ee(0) r_uu(0)); the bound
    z_0.995 / sqrt(N) assumes white residuals independent of the input (MATLAB
    ``resid``, 25 lags by default). A zero residual gives zero correlations.

    Parameters
    ----------
    residual : array of float
        y - y_model.
    u : array of float
        Input, same length.
    lags : int within [1, N - 1]
        Largest lag M [samples].
    name : str
        Label of the test.

    Returns
    -------
    ResidualCheck
    """
    e = np.asarray(residual, dtype=float) - np.mean(residual)
    x = np.asarray(u, dtype=float) - np.mean(u)
    n = e.size
    if isinstance(lags, bool) or not isinstance(lags, int) or not 1 <= lags < n:
        raise IdentificationError(f"lags must be an integer within [1, {n - 1}], got {lags!r}")
    ree0, ruu0 = float(e @ e), float(x @ x)
    full_ee = signal.correlate(e, e, mode="full")  # index n - 1 is lag 0
    full_eu = signal.correlate(e, x, mode="full")
    auto = full_ee[n : n + lags] / ree0 if ree0 > 0.0 else np.zeros(lags)
    scale = math.sqrt(ree0 * ruu0)
    cross = full_eu[n - 1 - lags : n + lags] / scale if scale > 0.0 else np.zeros(2 * lags + 1)
    bound = float(stats.norm.ppf(0.5 + 0.5 * RESID_CONFIDENCE)) / math.sqrt(n)
    return ResidualCheck(name, lags, auto, cross, bound)


def pole_error(poles: Sequence[complex], reference: Sequence[complex]) -> float:
    """Return the largest relative distance of poles from reference poles.

    max_k |p_k - r_k| / |r_k| for the pairing of the poles with the reference poles
    that makes it least (every permutation is tried).

    Parameters
    ----------
    poles, reference : sequence of complex
        Poles [1/s], as many of each (at most 6), reference poles non-zero.

    Returns
    -------
    float
        The relative error [1] (0.1 = 10 %).

    Raises
    ------
    IdentificationError
        For different numbers of poles or a zero reference pole.
    """
    p = np.asarray(poles, dtype=complex)
    r = np.asarray(reference, dtype=complex)
    if p.size != r.size or not 1 <= p.size <= 6 or np.any(r == 0):
        raise IdentificationError(
            f"pole_error needs as many poles as reference poles (1 to 6, reference non-zero), "
            f"got {p.tolist()} and {r.tolist()}"
        )
    return min(
        float(np.max(np.abs(np.asarray(perm) - r) / np.abs(r)))
        for perm in itertools.permutations(p)
    )
