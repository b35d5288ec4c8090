"""Which rules of paper Table 1 fired along a recorded run."""

import numpy as np
from numpy.typing import ArrayLike

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.rate import rate_fis

__all__ = ["FIRING_THRESHOLD", "firing_strengths", "rules_fired"]

#: Least firing strength at which :func:`rules_fired` counts a rule as fired.
FIRING_THRESHOLD = 0.2


def firing_strengths(intention: ArrayLike, deviation: ArrayLike) -> np.ndarray:
    """Return the firing strength of every Table 1 rule at every sample.

    Strength of rule (r, c) = min(mu_r(I), mu_c(E)) (AND = min), with I and E
    clamped to their universes as the FIS does, on the paper's evenly spaced sets
    (:func:`~fuzzy_ctrl.rate.rate_fis` with its defaults, whatever ``sets_*`` a run had).

    Parameters
    ----------
    intention : array_like, shape (n,)
        Driving intention I [1], universe 0..8.
    deviation : array_like, shape (n,)
        Quantised engine-speed deviation E [1], universe -5..5.

    Returns
    -------
    numpy.ndarray, shape (35, n)
        Row k - 1 holds rule k, numbered row-major: rule k is intention term
        (k - 1) // 7 (VS..VB) and deviation term (k - 1) % 7 (VS..VB).

    Raises
    ------
    ControllerError
        If the arrays are not 1-D of equal length or hold non-finite values.
    """
    i = np.asarray(intention, dtype=float)
    e = np.asarray(deviation, dtype=float)
    if i.ndim != 1 or i.shape != e.shape:
        raise ControllerError(
            f"intention and deviation must be 1-D of equal length, got shapes {i.shape} "
            f"and {e.shape}"
        )
    if not (np.isfinite(i).all() and np.isfinite(e).all()):
        raise ControllerError("intention and deviation must be finite")
    var_i, var_e = rate_fis().inputs
    mu_i = np.stack([t(np.clip(i, *var_i.range)) for t in var_i.terms])  # (5, n)
    mu_e = np.stack([t(np.clip(e, *var_e.range)) for t in var_e.terms])  # (7, n)
    strengths = np.minimum(mu_i[:, None, :], mu_e[None, :, :])
    return strengths.reshape(len(var_i.terms) * len(var_e.terms), i.size)


def rules_fired(
    intention: ArrayLike, deviation: ArrayLike, threshold: float = FIRING_THRESHOLD
) -> tuple[int, ...]:
    """Return the Table 1 rules whose firing strength reached a threshold.

    Parameters
    ----------
    intention : array_like, shape (n,)
        Driving intention I [1] at each controller sample.
    deviation : array_like, shape (n,)
        Quantised engine-speed deviation E [1] at the same samples.
    threshold : float within (0, 1]
        Least firing strength that counts (default 0.2).

    Returns
    -------
    tuple of int
        Sorted rule numbers 1..35 (row-major, see :func:`firing_strengths`) that
        reached ``threshold`` at one sample at least; empty for empty arrays.

    Raises
    ------
    ControllerError
        For a threshold outside (0, 1] or bad arrays.
    """
    if not 0.0 < threshold <= 1.0:
        raise ControllerError(f"firing threshold must be within (0, 1], got {threshold}")
    strengths = firing_strengths(intention, deviation)
    if strengths.shape[1] == 0:
        return ()
    return tuple(int(k) + 1 for k in np.flatnonzero(strengths.max(axis=1) >= threshold))
