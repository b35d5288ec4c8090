"""Continuous-time models G(s) e^(-Td s): exact ZOH response, poles, step metrics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from cosim.errors import IdentificationError
from cosim.identify.data import UNIFORM_RTOL
from cosim.study.metrics import settling_time
from hmcvt_plant.identified import expm

__all__ = ["ContinuousModel", "StepMetrics", "json_complex", "json_float", "step_metrics"]


def json_float(x: float) -> float | None:
    """Return x as a JSON-ready float, None for nan or inf."""
    return float(x) if math.isfinite(x) else None


def json_complex(values: np.ndarray) -> list[list[float]]:
    """Return complex numbers as JSON-ready [re, im] pairs."""
    return [[float(v.real), float(v.imag)] for v in np.asarray(values, dtype=complex)]


def _expm_pair(a: np.ndarray, b: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (exp(A tau), int_0^tau exp(A s) ds B) from one augmented exponential.

    Uses the project's numpy (6, 6) Pade ``hmcvt_plant.identified.expm`` (equal to
    ``scipy.linalg.expm`` to 1e-12, tested there): on these 2x2 to 4x4 matrices it is
    about 15 times faster than scipy's on a loaded 2-core machine, and the fit calls it
    thousands of times.
    """
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * tau_s
    m[:n, n:] = b * tau_s
    e = expm(m)
    return e[:n, :n], e[:n, n:]


def _delayed(u: np.ndarray, m: int) -> np.ndarray:
    """Return u shifted by m samples, zero before the record."""
    if m == 0:
        return u
    out = np.zeros_like(u)
    if m < u.size:
        out[m:] = u[: u.size - m]
    return out


@dataclass(frozen=True, eq=False)
class ContinuousModel:
    """Continuous-time model G(s) = num(s) / den(s) e^(-delay s).

    Parameters
    ----------
    num, den : sequence of float
        Polynomial coefficients, highest power first (as ``scipy.signal``); den is
        normalised to a constant term of 1, so num[-1] is the DC gain.
    delay_s : float, >= 0
        Dead time [s].
    """

    num: np.ndarray
    den: np.ndarray
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        num = np.atleast_1d(np.asarray(self.num, dtype=float))
        den = np.atleast_1d(np.asarray(self.den, dtype=float))
        finite = num.size and den.size and np.all(np.isfinite(num)) and np.all(np.isfinite(den))
        if not (finite and den[-1] != 0.0):
            raise IdentificationError(
                f"model coefficients must be finite with a non-zero constant term in the "
                f"denominator, got num {num.tolist()}, den {den.tolist()}"
            )
        if num.size > den.size:
            raise IdentificationError(
                f"model must be proper: {num.size - 1} zeros but {den.size - 1} poles"
            )
        if not (math.isfinite(self.delay_s) and self.delay_s >= 0.0):
            raise IdentificationError(f"delay_s must be finite and >= 0 s, got {self.delay_s!r}")
        lead = np.abs(num) > 1e-14 * np.max(np.abs(num))
        num = num[np.argmax(lead) :] if lead.any() else num[-1:]  # as scipy's normalize
        object.__setattr__(self, "num", num / den[-1])
        object.__setattr__(self, "den", den / den[-1])
        object.__setattr__(self, "delay_s", float(self.delay_s))

    @property
    def poles(self) -> np.ndarray:
        """Return the poles [1/s], sorted by imaginary part."""
        p = np.roots(self.den)
        return p[np.lexsort((p.real, p.imag))]

    @property
    def zeros(self) -> np.ndarray:
        """Return the zeros [1/s]."""
        return np.roots(self.num)

    @property
    def dc_gain(self) -> float:
        """Return the steady-state gain G(0) [output unit / input unit]."""
        return float(self.num[-1])

    @property
    def is_stable(self) -> bool:
        """Return True if every pole has a negative real part."""
        return bool(np.all(self.poles.real < 0.0))

    def transfer_function(self) -> signal.TransferFunction:
        """Return the rational part as ``scipy.signal.TransferFunction`` (delay apart)."""
        return signal.TransferFunction(self.num, self.den)

    def simulate(self, time_s: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Return the response to a sampled input, from rest.

        Exact for an input held between samples (zero-order hold): the state-space
        form (``scipy.signal.tf2ss``) is discretised with the augmented matrix
        exponential. A dead time ``delay_s = m h + d`` (0 <= d < h) splits each
        interval: the delayed input is u[k-m-1] on [kh, kh + d) and u[k-m] on
        [kh + d, (k+1)h), so x[k+1] = Phi x[k] + Gamma_a u[k-m-1] + Gamma_b u[k-m]
        with Gamma_b = int_0^(h-d) e^(As) ds B, Gamma_a = e^(A(h-d)) int_0^d e^(As) ds B.
        The recursion runs in ``scipy.signal.lfilter``. State and input are zero before
        the first sample.

        Parameters
        ----------
        time_s : array of float
            Uniform sample times [s].
        u : array of float
            Input samples.

        Returns
        -------
        ndarray
            Output samples y(time_s).

        Raises
        ------
        IdentificationError
            If the grid is not uniform.
        """
        t = np.asarray(time_s, dtype=float)
        uu = np.asarray(u, dtype=float)
        h = float((t[-1] - t[0]) / (t.size - 1))
        if not np.max(np.abs(np.diff(t) - h)) <= UNIFORM_RTOL * h:
            raise IdentificationError("simulation needs a uniform time grid; call resample() first")
        a, b, c, d = signal.tf2ss(self.num, self.den)
        m = math.floor(self.delay_s / h * (1.0 + 1e-12))
        frac = max(0.0, self.delay_s - m * h)
        if frac <= 1e-9 * h:
            frac = 0.0
        y = np.zeros_like(uu)
        if a.shape[0]:
            if frac == 0.0:
                phi, gam_b = _expm_pair(a, b, h)
                inputs = [(gam_b, _delayed(uu, m))]
            else:
                e1, gam_b = _expm_pair(a, b, h - frac)
                e2, g2 = _expm_pair(a, b, frac)
                phi = e1 @ e2
                inputs = [(gam_b, _delayed(uu, m)), (e1 @ g2, _delayed(uu, m + 1))]
            for gam, v in inputs:
                num_z, den_z = signal.ss2tf(phi, gam, c, np.zeros((1, 1)))
                y = y + signal.lfilter(num_z[0], den_z, v)
        if d[0, 0] != 0.0:
            y = y + d[0, 0] * _delayed(uu, m + (1 if frac > 0.0 else 0))
        return y

    def step_metrics(self, band_frac: float = 0.05) -> StepMetrics:
        """Return overshoot, settling and rise time of the unit step response.

        Simulated exactly on a grid of 1/200 of the fastest pole time constant over 12
        times the slowest one (plus the delay).

        Parameters
        ----------
        band_frac : float, > 0
            Settling band relative to the DC gain.

        Returns
        -------
        StepMetrics

        Raises
        ------
        IdentificationError
            If the model is not stable (no final value).
        """
        if not self.is_stable:
            raise IdentificationError(
                f"step metrics need a stable model; poles {self.poles.tolist()} [1/s]"
            )
        rates = np.abs(self.poles)
        slow = float(np.min(np.abs(self.poles.real))) if rates.size else 1.0
        fast = float(np.max(rates)) if rates.size else 1.0
        h = 1.0 / (200.0 * fast)
        n = math.ceil((12.0 / slow + self.delay_s) / h) + 1
        t = h * np.arange(min(n, 500_000))
        return step_metrics(t, self.simulate(t, np.ones_like(t)), 0.0, self.dc_gain, band_frac)


@dataclass(frozen=True)
class StepMetrics:
    """Characteristics of a step response (offsets removed).

    Parameters
    ----------
    final_value : float
        Value the response settles to.
    overshoot_percent : float
        Peak beyond the final value, percent of the final value (0 if none).
    settling_time_s : float
        From the step until the response stays within the band [s].
    rise_time_s : float
        From 10 % to 90 % of the final value [s].
    """

    final_value: float
    overshoot_percent: float
    settling_time_s: float
    rise_time_s: float

    def as_dict(self) -> dict[str, float | None]:
        """Return the fields as JSON-ready values (None for nan)."""
        return {k: json_float(v) for k, v in self.__dict__.items()}


def _crossing(t: np.ndarray, y: np.ndarray, level: float) -> float:
    """First time y reaches level (linear interpolation), nan if never."""
    hit = np.flatnonzero(y >= level)
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def step_metrics(
    time_s: np.ndarray,
    y: np.ndarray,
    step_time_s: float,
    final: float | None = None,
    band_frac: float = 0.05,
) -> StepMetrics:
    """Return overshoot, settling time and rise time of a step response.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing.
    y : array of float
        Response with its initial value removed.
    step_time_s : float
        Instant of the input step [s].
    final : float or None
        Final value; None takes the last sample.
    band_frac : float, > 0
        Settling band relative to the final value (0.05: the 5 % settling time).

    Returns
    -------
    StepMetrics
    """
    t = np.asarray(time_s, dtype=float)
    yy = np.asarray(y, dtype=float)
    after = t >= step_time_s
    t, yy = t[after], yy[after]
    target = float(yy[-1]) if final is None else float(final)
    if target == 0.0:
        raise IdentificationError("a step response with final value 0 has no overshoot")
    norm = yy / target
    return StepMetrics(
        final_value=target,
        overshoot_percent=max(0.0, 100.0 * (float(np.max(norm)) - 1.0)),
        settling_time_s=settling_time(t, yy, band_frac, target) - step_time_s,
        rise_time_s=_crossing(t, norm, 0.9) - _crossing(t, norm, 0.1),
    )
