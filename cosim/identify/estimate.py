"""Estimation: ARX starts and the output-error fit of one structure."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from cosim.errors import IdentificationError
from cosim.identify.data import UNIFORM_RTOL, StepTest
from cosim.identify.models import ContinuousModel
from cosim.identify.pretreat import OFFSET_FRAC, first_change
from cosim.identify.structures import Structure

__all__ = ["FitReport", "arx_initial_model", "default_max_delay", "fit_structure", "require_ready"]

_BAD_RESIDUAL = 1e10  # residual returned where a trial model's response is not finite


def require_ready(tests: Sequence[StepTest], role: str) -> None:
    """Raise IdentificationError unless the tests are uniform and offset-free."""
    if not tests:
        raise IdentificationError(f"at least one {role} step test is needed, got none")
    for test in tests:
        if not isinstance(test, StepTest):
            raise IdentificationError(f"{role} data must be StepTest objects, got {test!r}")
        if not test.is_uniform:
            raise IdentificationError(
                f"{test.name}: samples are not on a uniform grid; call resample() first"
            )
        n = max(1, first_change(test.u))
        for label, x in (("input", test.u), ("output", test.y)):
            span = float(np.max(x) - np.min(x))
            initial = float(np.mean(x[:n]))
            if abs(initial) > OFFSET_FRAC * span:
                raise IdentificationError(
                    f"{test.name}: the initial {label} (mean before the input step) is "
                    f"{initial!r}, more than 1 % of its range {span:g} away from 0; the "
                    "model is simulated from rest, so call remove_offsets() first"
                )


def default_max_delay(tests: Sequence[StepTest]) -> float:
    """Return 20 % of the shortest record [s]: the upper bound of the dead time."""
    return 0.2 * min(float(t.time_s[-1] - t.time_s[0]) for t in tests)


def _arx(
    data: Sequence[tuple[np.ndarray, np.ndarray]], na: int, nb: int, nk: int
) -> tuple[np.ndarray, float]:
    """Least-squares ARX A(q) y = B(q) u(k - nk) on (y, u) pairs; return ([a1..a_na], loss)."""
    start = max(na, nk + nb - 1)
    blocks, rhs = [], []
    for y, u in data:
        n = y.size
        lagged_y = [-y[start - j : n - j] for j in range(1, na + 1)]
        lagged_u = [u[start - nk - i : n - nk - i] for i in range(nb)]
        blocks.append(np.column_stack(lagged_y + lagged_u))
        rhs.append(y[start:])
    phi, target = np.vstack(blocks), np.concatenate(rhs)
    theta, *_ = np.linalg.lstsq(phi, target, rcond=None)
    loss = float(np.mean((target - phi @ theta) ** 2))
    return theta[:na], loss


def _d2c_poles(z: np.ndarray, h_s: float, t_max_s: float) -> np.ndarray:
    """Map discrete poles to continuous ones, s = ln(z) / h, made physical.

    |z| is clipped to [exp(-pi), exp(-h / t_max)] (no pole faster than the Nyquist
    rate nor slower than the record), and a negative real z is reflected to |z|.
    """
    r = np.clip(np.abs(z), math.exp(-math.pi), math.exp(-h_s / t_max_s))
    ang = np.angle(z)
    real_neg = np.abs(z.imag) <= 1e-12 * np.abs(z)
    ang = np.where(real_neg, 0.0, ang)
    return (np.log(r) + 1j * ang) / h_s


def arx_initial_model(
    structure: Structure, tests: Sequence[StepTest], max_delay_s: float | None = None
) -> ContinuousModel:
    """Return the start of the output-error fit from discrete-time ARX estimates.

    ARX(na = nb = n_poles, nk) by linear least squares on the lagged samples of all
    tests; nk = 1 without dead time, otherwise the nk in 1..1 + max_delay / h' (at most
    51) with the least equation error. The ARX poles z become continuous poles
    s = ln(z) / h' (see ``_d2c_poles``), the dead time starts at (nk - 1) h' + h' / 2,
    and K (and K b1 for a zero) are the linear least-squares fit of the simulated
    responses. ARX is ill-conditioned on oversampled data and biased by measurement
    noise, so it is computed on every q-th sample, h' = q h for q = 1, 2, 4, ... while
    each test keeps at least 50 samples; the start with the least output error on the
    full-rate data is returned.

    Parameters
    ----------
    structure : Structure
    tests : sequence of StepTest
        Offset-free, on one common uniform grid interval.
    max_delay_s : float or None
        Largest dead time considered [s]; None: 20 % of the shortest record.

    Returns
    -------
    ContinuousModel
    """
    require_ready(tests, "estimation")
    h = tests[0].sample_time_s
    if any(abs(t.sample_time_s - h) > UNIFORM_RTOL * h for t in tests):
        raise IdentificationError(
            "estimation tests must share one sample interval, got "
            f"{[t.sample_time_s for t in tests]} s; resample() them to a common step"
        )
    max_delay = default_max_delay(tests) if max_delay_s is None else max_delay_s
    n = structure.n_poles
    t_max = max(float(t.time_s[-1] - t.time_s[0]) for t in tests)
    y = np.concatenate([t.y for t in tests])
    shortest = min(t.y.size for t in tests)
    best: tuple[float, ContinuousModel] | None = None
    q = 1
    while q == 1 or shortest // q >= 50:
        data = [(t.y[::q], t.u[::q]) for t in tests]
        hq = q * h
        nk, delay = 1, 0.0
        if structure.delay:
            nk_max = 1 + min(int(max_delay / hq), 50)
            nk = min((_arx(data, n, n, k)[1], k) for k in range(1, nk_max + 1))[1]
            delay = min((nk - 1) * hq + 0.5 * hq, max_delay)
        a_z, _ = _arx(data, n, n, nk)
        s = _d2c_poles(np.roots(np.r_[1.0, a_z]), hq, t_max)
        den = np.real(np.poly(s))
        den = den / den[-1]
        basis = [ContinuousModel([1.0], den, delay)]
        if structure.n_zeros:
            basis.append(ContinuousModel([1.0, 0.0], den, delay))
        cols = np.array([np.concatenate([m.simulate(t.time_s, t.u) for t in tests]) for m in basis])
        coef, *_ = np.linalg.lstsq(cols.T, y, rcond=None)
        error = float(np.linalg.norm(cols.T @ coef - y))
        num = [coef[1], coef[0]] if structure.n_zeros else [coef[0]]
        if best is None or error < best[0]:
            best = (error, ContinuousModel(num, den, delay))
        q *= 2
    return best[1]


@dataclass(frozen=True)
class FitReport:
    """What the optimiser reported for the winning start.

    Parameters
    ----------
    cost : float
        Half the final sum of squared residuals.
    nfev : int
        Residual evaluations (finite-difference Jacobians not counted).
    status : int
        ``scipy.optimize.least_squares`` status (0: evaluation limit, > 0: converged).
    message : str
    """

    cost: float
    nfev: int
    status: int
    message: str


def fit_structure(
    structure: Structure,
    tests: Sequence[StepTest],
    max_delay_s: float | None = None,
    nested: Sequence[ContinuousModel] = (),
) -> tuple[ContinuousModel, ContinuousModel, FitReport]:
    """Fit one structure by output error: least squares on the simulated response.

    ``scipy.optimize.least_squares`` (trust-region reflective, Jacobian by finite
    differences, ``x_scale="jac"``) minimises sum over tests of ||y - y_model||^2, where
    y_model is :meth:`ContinuousModel.simulate` of the test input from rest. It starts
    from :func:`arx_initial_model` and from every model in ``nested`` (fits of
    structures contained in this one, with b1 = 0 and a dead time of one sample added
    as needed); the lowest cost wins, so a larger structure never fits the estimation
    data worse than a structure nested in it. Bounds: a_i >= 0 (necessary for
    stability), dead time within [0, max_delay_s]; K and b1 are free. Where a trial
    model's response is not finite, the residuals are set to 1e10 so that the step is
    rejected. At most 100 residual evaluations per parameter and start (Jacobian
    evaluations not counted).

    Parameters
    ----------
    structure : Structure
    tests : sequence of StepTest
        Estimation data: offset-free, uniform grid.
    max_delay_s : float or None
        Largest dead time [s]; None: 20 % of the shortest record.
    nested : sequence of ContinuousModel
        Fitted models of nested structures (same number of poles), extra starts.

    Returns
    -------
    model, start : ContinuousModel
        The fitted model and the start it was reached from.
    info : FitReport
    """
    max_delay = default_max_delay(tests) if max_delay_s is None else float(max_delay_s)
    if not (math.isfinite(max_delay) and max_delay > 0.0):
        raise IdentificationError(f"max_delay_s must be finite and > 0 s, got {max_delay_s!r}")
    initial = arx_initial_model(structure, tests, max_delay)
    n = structure.n_poles
    lower = np.full(structure.n_params, -np.inf)
    upper = np.full(structure.n_params, np.inf)
    lower[1 : n + 1] = 0.0
    if structure.delay:
        lower[-1], upper[-1] = 0.0, max_delay
    h = tests[0].sample_time_s
    starts = [initial]
    for model in nested:
        if model.den.size != n + 1:
            raise IdentificationError(
                f"a nested start for {structure.name} must have {n} poles, got {model.den.size - 1}"
            )
        delay = model.delay_s if model.delay_s > 0.0 else min(h, max_delay)
        starts.append(ContinuousModel(model.num, model.den, delay if structure.delay else 0.0))
    y = np.concatenate([t.y for t in tests])

    def residuals(theta: np.ndarray) -> np.ndarray:
        model = structure.model(theta)
        with np.errstate(all="ignore"):
            sim = np.concatenate([model.simulate(t.time_s, t.u) for t in tests])
        if not np.all(np.isfinite(sim)):
            return np.full(y.size, _BAD_RESIDUAL)
        return sim - y

    best = None
    for start in starts:
        sol = optimize.least_squares(
            residuals,
            np.clip(structure.theta(start), lower, upper),
            bounds=(lower, upper),
            method="trf",
            x_scale="jac",
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
            max_nfev=100 * structure.n_params,
        )
        if best is None or sol.cost < best[0].cost:
            best = (sol, start)
    sol, start = best
    info = FitReport(float(sol.cost), int(sol.nfev), int(sol.status), str(sol.message))
    return structure.model(sol.x), start, info
