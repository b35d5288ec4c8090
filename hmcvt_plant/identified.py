"""Identified third-order models (paper eq. 9) and their exact zero-order-hold discretization."""

import math

import numpy as np

__all__ = [
    "EQ9_DENOMINATOR",
    "EQ9_GAIN",
    "expm",
    "lag_factors",
    "lag_state_space",
    "zoh_discretize",
]

#: Paper eq. 9 (Xiao et al. 2018): G(s) = 0.253 / (0.00072 s^3 + 0.01341 s^2 + 0.16653 s + 1),
#: identified on the bench from pump excitation current to transmission speed ratio.
EQ9_GAIN = 0.253
#: Denominator coefficients of eq. 9, highest power first.
EQ9_DENOMINATOR = (0.00072, 0.01341, 0.16653, 1.0)


def lag_factors(
    denominator: tuple[float, float, float, float], lag_time_constant_s: float
) -> tuple[float, float, float]:
    """Return the factors (T, a, b) of a stable third-order denominator.

    den = a3 s^3 + a2 s^2 + a1 s + 1 = (T s + 1)(a s^2 + b s + 1), from its roots
    (``numpy.roots``). A real cubic has at least one real root: T = -1/r for it. When all
    three roots are real, r is the one nearest -1/``lag_time_constant_s`` (the plant's
    displacement actuator), so that the first-order factor stays the actuator lag. The
    other two roots give a and b (a complex pair p: a = 1/|p|^2, b = -2 Re(p)/|p|^2).

    Parameters
    ----------
    denominator : tuple of 4 float
        (a3 [s^3], a2 [s^2], a1 [s], 1), stable (all roots in the left half-plane).
    lag_time_constant_s : float, > 0
        Time constant of the actuator lag [s], deciding among three real roots.

    Returns
    -------
    tuple of float
        Lag T [s], second-order coefficients a [s^2] and b [s].
    """
    roots = np.roots(np.asarray(denominator))
    imag = np.abs(roots.imag)
    real = np.flatnonzero(imag == np.min(imag))
    k = int(real[np.argmin(np.abs(roots[real].real + 1.0 / lag_time_constant_s))])
    rest = np.delete(roots, k)
    t_lag = -1.0 / float(roots[k].real)
    if np.any(rest.imag != 0.0):
        pair = rest[np.argmax(rest.imag)]
        mag2 = float(abs(pair) ** 2)
        return t_lag, 1.0 / mag2, -2.0 * float(pair.real) / mag2
    prod = float(rest[0].real * rest[1].real)
    return t_lag, 1.0 / prod, -float(rest[0].real + rest[1].real) / prod


def lag_state_space(
    gain: float, factors: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Return the state-space matrices (A, B) of gain / ((T s + 1)(a s^2 + b s + 1)).

    States (sigma [1], eps [1], d eps/dt [1/s]), input sigma_cmd [1]: sigma follows the
    lag 1/(T s + 1); eps follows a eps'' + b eps' + eps = gain sigma, so eps/sigma_cmd is
    the third-order model (eq. 9 with its coefficients).

    Parameters
    ----------
    gain : float
        DC gain [1].
    factors : tuple of float
        (T [s], a [s^2], b [s]) from :func:`lag_factors`.

    Returns
    -------
    tuple of ndarray
        A, shape (3, 3) [1/s]; B, shape (3,) [1/s].
    """
    t_act, a, b = factors
    a_mat = np.array([[-1.0 / t_act, 0.0, 0.0], [0.0, 0.0, 1.0], [gain / a, -1.0 / a, -b / a]])
    b_vec = np.array([1.0 / t_act, 0.0, 0.0])
    return a_mat, b_vec


_PADE_Q = 6
_PADE_C = [
    math.factorial(2 * _PADE_Q - k)
    * math.factorial(_PADE_Q)
    / (math.factorial(2 * _PADE_Q) * math.factorial(k) * math.factorial(_PADE_Q - k))
    for k in range(_PADE_Q + 1)
]


def expm(a: np.ndarray) -> np.ndarray:
    """Return the matrix exponential of ``a``.

    Scaling and squaring with a (6, 6) Pade approximant (numpy only).

    The matrix is scaled by 2**-s so that its infinity norm is at most 0.5, where
    the (6, 6) Pade error is below 1e-16; then squared s times.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        Real square matrix.

    Returns
    -------
    ndarray, shape (n, n)
    """
    a = np.asarray(a, dtype=float)
    norm = float(np.max(np.sum(np.abs(a), axis=1))) if a.size else 0.0
    s = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    x = a / 2.0**s
    eye = np.eye(a.shape[0])
    num = _PADE_C[0] * eye
    den = _PADE_C[0] * eye
    power = eye
    for k in range(1, _PADE_Q + 1):
        power = power @ x
        num = num + _PADE_C[k] * power
        den = den + (-1.0) ** k * _PADE_C[k] * power
    out = np.linalg.solve(den, num)
    for _ in range(s):
        out = out @ out
    return out


def zoh_discretize(a: np.ndarray, b: np.ndarray, h_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the zero-order-hold discretization (Phi, Gamma).

    x[k+1] = Phi x[k] + Gamma u[k] for an input held over the step.

    Uses the augmented matrix exp([[A, B], [0, 0]] h) = [[Phi, Gamma], [0, I]].

    Parameters
    ----------
    a : ndarray, shape (n, n)
    b : ndarray, shape (n,) or (n, m)
    h_s : float, > 0
        Step size [s].

    Returns
    -------
    tuple of ndarray
        Phi, shape (n, n); Gamma, the shape of ``b``.
    """
    b2 = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    n, m = b2.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = a
    aug[:n, n:] = b2
    e = expm(aug * h_s)
    gamma = e[:n, n:]
    return e[:n, :n], gamma.reshape(np.shape(b)) if np.ndim(b) == 1 else gamma
