"""Identified model of the paper (eq. 9) and its exact zero-order-hold discretization."""

import math

import numpy as np

__all__ = [
    "EQ9_DENOMINATOR",
    "EQ9_GAIN",
    "eq9_factors",
    "eq9_state_space",
    "expm",
    "zoh_discretize",
]

#: Paper eq. 9 (Xiao et al. 2018): G(s) = 0.253 / (0.00072 s^3 + 0.01341 s^2 + 0.16653 s + 1),
#: identified on the bench from pump excitation current to transmission speed ratio.
EQ9_GAIN = 0.253
#: Denominator coefficients of eq. 9, highest power first.
EQ9_DENOMINATOR = (0.00072, 0.01341, 0.16653, 1.0)


def eq9_factors() -> tuple[float, float, float]:
    """Return the factors (T, a, b) of the eq. 9 denominator.

    den = (T s + 1)(a s^2 + b s + 1), from the roots of eq. 9.

    Returns
    -------
    tuple of float
        Actuator lag T [s], second-order coefficients a [s^2] and b [s].
    """
    roots = np.roots(np.asarray(EQ9_DENOMINATOR))
    real = roots[np.argmin(np.abs(roots.imag))].real
    pair = roots[np.argmax(roots.imag)]
    mag2 = float(abs(pair) ** 2)
    return -1.0 / float(real), 1.0 / mag2, -2.0 * float(pair.real) / mag2


def eq9_state_space() -> tuple[np.ndarray, np.ndarray]:
    """Return the state-space matrices (A, B) of eq. 9.

    States (sigma [1], eps [1], d eps/dt [1/s]), input sigma_cmd [1]. sigma follows the
    actuator lag 1/(T s + 1); eps follows a eps'' + b eps' + eps = K sigma, so
    eps/sigma_cmd is eq. 9.

    Returns
    -------
    tuple of ndarray
        A, shape (3, 3) [1/s]; B, shape (3,) [1/s].
    """
    t_act, a, b = eq9_factors()
    a_mat = np.array([[-1.0 / t_act, 0.0, 0.0], [0.0, 0.0, 1.0], [EQ9_GAIN / a, -1.0 / a, -b / a]])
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
