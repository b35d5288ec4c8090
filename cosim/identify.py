"""System identification of the start-up from step tests (paper section 3.2)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy import optimize, signal, stats

from cosim.errors import IdentificationError, StepDataError
from cosim.metrics import settling_time
from hmcvt_plant.identified import expm

__all__ = [
    "BIC_FORMULA",
    "MIN_SAMPLES",
    "PAPER_STRUCTURE",
    "RESID_CONFIDENCE",
    "CandidateFit",
    "ContinuousModel",
    "FitReport",
    "IdentificationResult",
    "ResidualCheck",
    "StepMetrics",
    "StepTest",
    "Structure",
    "arx_initial_model",
    "candidate_structures",
    "fit_percent",
    "fit_structure",
    "identify",
    "load_csv",
    "lowpass",
    "plot_identification",
    "remove_offsets",
    "resample",
    "residual_check",
    "step_metrics",
    "trim",
]

MIN_SAMPLES = 20
"""Fewest samples a step test may have."""

RESID_CONFIDENCE = 0.99
"""Confidence level of the residual-correlation bounds (MATLAB ``resid`` default)."""

BIC_FORMULA = "BIC = N ln(V) + d ln(N), V = sum(e^2) / N on the validation data"
"""The information criterion used to compare the candidate structures."""

_UNIFORM_RTOL = 1e-6  # relative spread of the sample intervals accepted as a uniform grid
_OFFSET_FRAC = 0.01  # |u[0]|, |y[0]| above this fraction of the range: offsets not removed
_BAD_RESIDUAL = 1e10  # residual returned where a trial model's response is not finite


# ---------------------------------------------------------------------------- data
def _label(rows: np.ndarray | None, k: int) -> tuple[str, int]:
    """Return ('line 17', 17) for file data or ('sample 3', 3) for arrays."""
    if rows is None:
        return f"sample {k}", k
    return f"line {int(rows[k])}", int(rows[k])


def _check_data(
    time_s: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    source: str,
    columns: tuple[str, str, str],
    rows: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return float copies of (t, u, y) or raise StepDataError naming the problem."""
    arrays = []
    for name, values in zip(columns, (time_s, u, y), strict=True):
        try:
            a = np.array(values, dtype=float)
        except (TypeError, ValueError) as err:
            raise StepDataError(
                f"{source}: column {name!r} must hold real numbers ({err})", source, name
            ) from err
        if a.ndim != 1:
            raise StepDataError(
                f"{source}: column {name!r} must be one-dimensional, got shape {a.shape}",
                source,
                name,
            )
        arrays.append(a)
    t, uu, yy = arrays
    if not t.size == uu.size == yy.size:
        raise StepDataError(
            f"{source}: time, input and output must have equal lengths, got "
            f"{t.size}, {uu.size} and {yy.size}",
            source,
        )
    if t.size < MIN_SAMPLES:
        raise StepDataError(
            f"{source}: {t.size} samples; identification needs at least {MIN_SAMPLES}",
            source,
            value=str(t.size),
        )
    for name, a in zip(columns, arrays, strict=True):
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            where, row = _label(rows, int(bad[0]))
            raise StepDataError(
                f"{source}: column {name!r} has {float(a[bad[0]])!r} at {where}; every value "
                "must be a finite number",
                source,
                name,
                row,
                repr(float(a[bad[0]])),
            )
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        k = int(bad[0]) + 1
        where, row = _label(rows, k)
        before, _ = _label(rows, k - 1)
        what = (
            f"is duplicated at {before} and {where} ({float(t[k])!r} s twice)"
            if step[k - 1] == 0.0
            else f"decreases at {where} ({float(t[k])!r} s after {float(t[k - 1])!r} s)"
        )
        raise StepDataError(
            f"{source}: time column {columns[0]!r} {what}; time must be strictly increasing",
            source,
            columns[0],
            row,
            repr(float(t[k])),
        )
    if np.all(uu == uu[0]):
        raise StepDataError(
            f"{source}: input column {columns[1]!r} is constant ({float(uu[0])!r} in all "
            f"{uu.size} samples); a step test needs an input that changes",
            source,
            columns[1],
            value=repr(float(uu[0])),
        )
    for a in arrays:
        a.setflags(write=False)
    return t, uu, yy


@dataclass(frozen=True, eq=False)
class StepTest:
    """One step test: sampled input and output of the system.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing, at least :data:`MIN_SAMPLES`.
    u : array of float
        Input (e.g. the pump command sigma_cmd [1] or a current [A]); not constant.
    y : array of float
        Output (e.g. the speed ratio [1]).
    name : str
        Label used in messages, reports and figures.

    Raises
    ------
    StepDataError
        For unequal lengths, too few samples, NaN or inf, time that is not strictly
        increasing, or a constant input.
    """

    time_s: np.ndarray
    u: np.ndarray
    y: np.ndarray
    name: str = "step test"

    def __post_init__(self) -> None:
        t, u, y = _check_data(self.time_s, self.u, self.y, self.name, ("time", "input", "output"))
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "y", y)

    @property
    def sample_time_s(self) -> float:
        """Return the mean sample interval [s]."""
        return float((self.time_s[-1] - self.time_s[0]) / (self.time_s.size - 1))

    @property
    def is_uniform(self) -> bool:
        """Return True if the samples lie on a uniform grid (to 1e-6 of the interval)."""
        dt = np.diff(self.time_s)
        h = self.sample_time_s
        return bool(np.max(np.abs(dt - h)) <= _UNIFORM_RTOL * h)


def load_csv(
    path: str | PathLike,
    time_col: str,
    input_col: str,
    output_col: str,
    name: str | None = None,
) -> StepTest:
    """Read a step test from a CSV file with a header line.

    The file is comma separated; the first line names the columns (quotes allowed, as
    FMPy writes them). Time is in seconds; input and output in any consistent unit.

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    time_col, input_col, output_col : str
        Header names of the time [s], input and output columns.
    name : str or None
        Name of the test; None uses the file name.

    Returns
    -------
    StepTest

    Raises
    ------
    StepDataError
        Naming the file, and the column, line and value where relevant: missing or
        unreadable file, no header, a line with the wrong number of fields, a value that
        is not a number, a missing column (the available ones are listed), fewer than
        :data:`MIN_SAMPLES` rows, NaN or inf, time not strictly increasing, constant input.
    """
    source = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = list(csv.reader(f))
    except FileNotFoundError as err:
        raise StepDataError(f"{source}: no such file", source) from err
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise StepDataError(
            f"{source}: cannot be read as a UTF-8 CSV text file ({err})", source
        ) from err
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise StepDataError(
            f"{source}: empty file; the first line must name the columns", source, row=1
        )
    header = [cell.strip() for cell in lines[0]]
    wanted = {"time": time_col, "input": input_col, "output": output_col}
    index = {}
    for role, col in wanted.items():
        if col not in header:
            raise StepDataError(
                f"{source}: no {role} column {col!r}; the columns are {header}", source, col
            )
        index[role] = header.index(col)
    values: list[list[float]] = []
    rows = []
    for line_no, cells in enumerate(lines[1:], start=2):
        if not cells or all(not c.strip() for c in cells):
            continue  # blank line
        if len(cells) != len(header):
            raise StepDataError(
                f"{source}: line {line_no} has {len(cells)} fields, the header has {len(header)}",
                source,
                row=line_no,
            )
        row = []
        for role in ("time", "input", "output"):
            text = cells[index[role]].strip()
            try:
                row.append(float(text))
            except ValueError as err:
                raise StepDataError(
                    f"{source}: line {line_no}, column {wanted[role]!r}: {text!r} is not a number",
                    source,
                    wanted[role],
                    line_no,
                    text,
                ) from err
        values.append(row)
        rows.append(line_no)
    a = np.array(values, dtype=float).reshape(-1, 3)
    t, u, y = _check_data(
        a[:, 0], a[:, 1], a[:, 2], source, (time_col, input_col, output_col), np.array(rows)
    )
    return StepTest(t, u, y, Path(path).name if name is None else name)


# ---------------------------------------------------------------------- pre-treatment
def _first_change(u: np.ndarray) -> int:
    """Return the first index where u leaves u[0] by more than 1 % of its range."""
    span = float(np.max(u) - np.min(u))
    return int(np.flatnonzero(np.abs(u - u[0]) > _OFFSET_FRAC * span)[0])


def remove_offsets(test: StepTest, until_s: float | None = None) -> StepTest:
    """Subtract the initial steady values of input and output.

    The initial values are the means of u and y over the samples before the input
    first moves (by more than 1 % of its range), or over ``time <= until_s``.
    The model is then simulated from rest (zero state, zero input before the record).

    Parameters
    ----------
    test : StepTest
    until_s : float or None
        End of the initial steady window [s]; None: up to the input step.

    Returns
    -------
    StepTest
        Same times, ``u - u0`` and ``y - y0``.

    Raises
    ------
    IdentificationError
        If the window holds no sample.
    """
    if until_s is None:
        n = max(1, _first_change(test.u))
    else:
        n = int(np.searchsorted(test.time_s, until_s, side="right"))
        if n == 0:
            raise IdentificationError(
                f"{test.name}: until_s = {until_s!r} s is before the first sample "
                f"({test.time_s[0]!r} s); the offset window must hold at least one sample"
            )
    u0, y0 = float(np.mean(test.u[:n])), float(np.mean(test.y[:n]))
    return StepTest(test.time_s, test.u - u0, test.y - y0, test.name)


def trim(test: StepTest, start_s: float, stop_s: float) -> StepTest:
    """Keep the samples with ``start_s <= time <= stop_s``.

    Parameters
    ----------
    test : StepTest
    start_s, stop_s : float
        Window [s], start_s < stop_s.

    Returns
    -------
    StepTest
        Times are kept (not shifted).

    Raises
    ------
    IdentificationError
        If start_s >= stop_s.
    StepDataError
        If the window keeps fewer than :data:`MIN_SAMPLES` samples or a constant input.
    """
    if not start_s < stop_s:
        raise IdentificationError(
            f"{test.name}: trim window start_s = {start_s!r} s must be below stop_s = {stop_s!r} s"
        )
    keep = (test.time_s >= start_s) & (test.time_s <= stop_s)
    return StepTest(test.time_s[keep], test.u[keep], test.y[keep], test.name)


def resample(test: StepTest, step_s: float) -> StepTest:
    """Resample to the uniform grid ``t0 + k step_s`` up to the last sample.

    The input is held between samples (zero-order hold: the value of the latest
    sample at or before each grid time), as the simulation assumes; the output is
    interpolated linearly.

    Parameters
    ----------
    test : StepTest
    step_s : float, > 0
        Grid interval [s]; the record must span at least ``MIN_SAMPLES - 1`` of them.

    Returns
    -------
    StepTest

    Raises
    ------
    IdentificationError
        If step_s is not finite and positive, or too large for the record.
    """
    t = test.time_s
    span = float(t[-1] - t[0])
    if not (math.isfinite(step_s) and 0.0 < step_s <= span / (MIN_SAMPLES - 1)):
        raise IdentificationError(
            f"{test.name}: resampling step_s must be within (0, {span / (MIN_SAMPLES - 1):g}] "
            f"s (the record spans {span:g} s, {MIN_SAMPLES} samples needed), got {step_s!r}"
        )
    n = math.floor(span / step_s * (1.0 + 1e-12)) + 1
    grid = t[0] + step_s * np.arange(n)
    held = np.searchsorted(t, grid + 1e-9 * step_s, side="right") - 1
    return StepTest(grid, test.u[held], np.interp(grid, t, test.y), test.name)


def lowpass(test: StepTest, cutoff_hz: float, order: int = 4) -> StepTest:
    """Filter input and output with a zero-phase Butterworth low-pass.

    ``scipy.signal.butter`` (second-order sections) applied forwards and backwards
    (``sosfiltfilt``): no phase lag, magnitude squared. Input and output get the same
    filter (as MATLAB's ``idfilt``), so an LTI input-output relation is kept.

    Parameters
    ----------
    test : StepTest
        On a uniform grid (see :func:`resample`).
    cutoff_hz : float
        -3 dB frequency of one pass [Hz], within (0, Nyquist).
    order : int, >= 1
        Butterworth order of one pass.

    Returns
    -------
    StepTest

    Raises
    ------
    IdentificationError
        For a non-uniform grid, a cutoff outside (0, Nyquist), a bad order or a record
        too short for the filter's edge padding.
    """
    if not test.is_uniform:
        raise IdentificationError(
            f"{test.name}: low-pass filtering needs a uniform grid; call resample() first"
        )
    nyquist = 0.5 / test.sample_time_s
    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < nyquist):
        raise IdentificationError(
            f"{test.name}: cutoff_hz must be within (0, {nyquist:g}) Hz (the Nyquist "
            f"frequency), got {cutoff_hz!r}"
        )
    if isinstance(order, bool) or not isinstance(order, int) or order < 1:
        raise IdentificationError(f"low-pass order must be an integer >= 1, got {order!r}")
    sos = signal.butter(order, cutoff_hz / nyquist, output="sos")
    try:
        u, y = signal.sosfiltfilt(sos, test.u), signal.sosfiltfilt(sos, test.y)
    except ValueError as err:
        raise IdentificationError(
            f"{test.name}: {test.time_s.size} samples are too few for a zero-phase filter "
            f"of order {order} ({err})"
        ) from err
    return StepTest(test.time_s, u, y, test.name)


# -------------------------------------------------------------------------- models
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
        if not np.max(np.abs(np.diff(t) - h)) <= _UNIFORM_RTOL * h:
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
        return {k: _json_float(v) for k, v in self.__dict__.items()}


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


# ---------------------------------------------------------------------- structures
@dataclass(frozen=True)
class Structure:
    """A candidate structure K (b1 s + 1) / (a_n s^n + ... + a1 s + 1) e^(-Td s).

    Parameters
    ----------
    n_poles : int within [1, 3]
    n_zeros : int within [0, 1]
    delay : bool
        True: the dead time Td is a fitted parameter.
    """

    n_poles: int
    n_zeros: int
    delay: bool

    def __post_init__(self) -> None:
        if self.n_poles not in (1, 2, 3) or self.n_zeros not in (0, 1):
            raise IdentificationError(
                f"structures have 1 to 3 poles and 0 or 1 zero, got {self.n_poles} poles and "
                f"{self.n_zeros} zeros"
            )

    @property
    def name(self) -> str:
        """Return e.g. ``P3`` (3 poles), ``P2Z1`` (2 poles, 1 zero), ``P1D`` (dead time)."""
        return f"P{self.n_poles}" + ("Z1" if self.n_zeros else "") + ("D" if self.delay else "")

    @property
    def n_params(self) -> int:
        """Return the number of fitted parameters: K, a1..an, b1, Td as present."""
        return 1 + self.n_poles + self.n_zeros + int(self.delay)

    def model(self, theta: np.ndarray) -> ContinuousModel:
        """Return the model of the parameter vector [K, a1..an, (b1), (Td)]."""
        k, n = theta[0], self.n_poles
        den = np.r_[theta[n:0:-1], 1.0]
        num = k * np.r_[theta[n + 1], 1.0] if self.n_zeros else np.array([k])
        return ContinuousModel(num, den, float(theta[-1]) if self.delay else 0.0)

    def theta(self, model: ContinuousModel) -> np.ndarray:
        """Return the parameter vector of a model of this structure."""
        k = model.dc_gain
        out = [k, *model.den[-2::-1]]
        if self.n_zeros:
            out.append(model.num[0] / k if model.num.size == 2 else 0.0)
        if self.delay:
            out.append(model.delay_s)
        return np.array(out, dtype=float)


PAPER_STRUCTURE = Structure(3, 0, False)
"""The structure of paper eq. 9: K / (a3 s^3 + a2 s^2 + a1 s + 1)."""


def candidate_structures() -> tuple[Structure, ...]:
    """Return the 12 candidates: 1-3 poles, 0 or 1 zero, without and with dead time."""
    return tuple(Structure(n, z, d) for d in (False, True) for n in (1, 2, 3) for z in (0, 1))


# ---------------------------------------------------------------------- estimation
def _require_ready(tests: Sequence[StepTest], role: str) -> None:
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
        n = max(1, _first_change(test.u))
        for label, x in (("input", test.u), ("output", test.y)):
            span = float(np.max(x) - np.min(x))
            initial = float(np.mean(x[:n]))
            if abs(initial) > _OFFSET_FRAC * span:
                raise IdentificationError(
                    f"{test.name}: the initial {label} (mean before the input step) is "
                    f"{initial!r}, more than 1 % of its range {span:g} away from 0; the "
                    "model is simulated from rest, so call remove_offsets() first"
                )


def _default_max_delay(tests: Sequence[StepTest]) -> float:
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
    _require_ready(tests, "estimation")
    h = tests[0].sample_time_s
    if any(abs(t.sample_time_s - h) > _UNIFORM_RTOL * h for t in tests):
        raise IdentificationError(
            "estimation tests must share one sample interval, got "
            f"{[t.sample_time_s for t in tests]} s; resample() them to a common step"
        )
    max_delay = _default_max_delay(tests) if max_delay_s is None else max_delay_s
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
    max_delay = _default_max_delay(tests) if max_delay_s is None else float(max_delay_s)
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


# ------------------------------------------------------------------------ checking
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


def _pooled_fit(tests: Sequence[StepTest], sims: Sequence[np.ndarray]) -> float:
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


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _json_complex(values: np.ndarray) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in np.asarray(values, dtype=complex)]


@dataclass(frozen=True, eq=False)
class CandidateFit:
    """One fitted candidate structure with its checks.

    Parameters
    ----------
    structure : Structure
    model : ContinuousModel
        The output-error fit.
    initial : ContinuousModel
        The start the fit was reached from: the ARX estimate or a nested fit.
    fit_percent : float
        NRMSE fit on the pooled estimation data [%].
    validation_fit_percent : float
        NRMSE fit on the pooled validation data [%].
    test_fit_percent : tuple of (str, float)
        NRMSE fit of every test, estimation then validation [%].
    bic, aic : float
        N ln(V) + d ln(N) and N ln(V) + 2 d on the validation data (N samples,
        V mean squared residual, d = ``structure.n_params``).
    residual_checks : tuple of ResidualCheck
        On every validation test.
    nfev : int
        Residual evaluations of the optimiser.
    optimizer_message : str
    """

    structure: Structure
    model: ContinuousModel
    initial: ContinuousModel
    fit_percent: float
    validation_fit_percent: float
    test_fit_percent: tuple[tuple[str, float], ...]
    bic: float
    aic: float
    residual_checks: tuple[ResidualCheck, ...]
    nfev: int
    optimizer_message: str

    @property
    def name(self) -> str:
        """Return the structure name, e.g. ``P3``."""
        return self.structure.name

    def as_dict(self) -> dict[str, object]:
        """Return a JSON-ready description (complex numbers as [re, im])."""
        m = self.model
        stable = m.is_stable
        return {
            "structure": self.name,
            "n_poles": self.structure.n_poles,
            "n_zeros": self.structure.n_zeros,
            "dead_time": self.structure.delay,
            "n_params": self.structure.n_params,
            "num": [float(v) for v in m.num],
            "den": [float(v) for v in m.den],
            "delay_s": m.delay_s,
            "dc_gain": m.dc_gain,
            "poles": _json_complex(m.poles),
            "zeros": _json_complex(m.zeros),
            "stable": stable,
            "step": m.step_metrics().as_dict() if stable else None,
            "fit_percent": _json_float(self.fit_percent),
            "validation_fit_percent": _json_float(self.validation_fit_percent),
            "test_fit_percent": [
                {"name": n, "fit_percent": _json_float(f)} for n, f in self.test_fit_percent
            ],
            "bic": _json_float(self.bic),
            "aic": _json_float(self.aic),
            "residual_checks": [r.as_dict() for r in self.residual_checks],
            "nfev": self.nfev,
            "optimizer_message": self.optimizer_message,
        }


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Result of :func:`identify`.

    The top-level numbers (K, a3, a2, a1, poles, fits) are those of the paper's
    structure K / (a3 s^3 + a2 s^2 + a1 s + 1), always fitted; ``structure`` names the
    selected candidate, whose own numbers are in ``selected``.

    Parameters
    ----------
    candidates : tuple of CandidateFit
        Every fitted candidate, by number of poles, then of parameters.
    selected : CandidateFit
        The candidate chosen by BIC with the parsimony rule of :func:`identify`.
    paper : CandidateFit
        The candidate of :data:`PAPER_STRUCTURE`.
    fit_tolerance_percent : float
        The parsimony tolerance used [percentage points].
    """

    candidates: tuple[CandidateFit, ...]
    selected: CandidateFit
    paper: CandidateFit
    fit_tolerance_percent: float

    @property
    def structure(self) -> str:
        """Return the name of the selected structure."""
        return self.selected.name

    @property
    def K(self) -> float:  # noqa: N802 (the paper's symbol)
        """Return K of the paper's structure [output unit / input unit]."""
        return self.paper.model.dc_gain

    @property
    def a3(self) -> float:
        """Return a3 of the paper's structure [s^3]."""
        return float(self.paper.model.den[0])

    @property
    def a2(self) -> float:
        """Return a2 of the paper's structure [s^2]."""
        return float(self.paper.model.den[1])

    @property
    def a1(self) -> float:
        """Return a1 of the paper's structure [s]."""
        return float(self.paper.model.den[2])

    @property
    def poles(self) -> np.ndarray:
        """Return the poles of the paper's structure [1/s]."""
        return self.paper.model.poles

    @property
    def fit_percent(self) -> float:
        """Return the estimation fit of the paper's structure [%]."""
        return self.paper.fit_percent

    @property
    def validation_fit_percent(self) -> float:
        """Return the validation fit of the paper's structure [%]."""
        return self.paper.validation_fit_percent

    def as_dict(self) -> dict[str, object]:
        """Return a JSON-ready dict: the paper's structure, the selection, the table."""
        return {
            "K": self.K,
            "a3": self.a3,
            "a2": self.a2,
            "a1": self.a1,
            "poles": _json_complex(self.poles),
            "dc_gain": self.K,
            "fit_percent": _json_float(self.fit_percent),
            "validation_fit_percent": _json_float(self.validation_fit_percent),
            "structure": self.structure,
            "information_criterion": BIC_FORMULA,
            "fit_tolerance_percent": self.fit_tolerance_percent,
            "selected": self.selected.as_dict(),
            "candidates": [c.as_dict() for c in self.candidates],
        }


def _evaluate(
    structure: Structure,
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    lags: int,
    max_delay_s: float | None,
    nested: Sequence[ContinuousModel],
) -> CandidateFit:
    model, initial, info = fit_structure(structure, estimation, max_delay_s, nested)
    sims_e = [model.simulate(t.time_s, t.u) for t in estimation]
    sims_v = [model.simulate(t.time_s, t.u) for t in validation]
    n = sum(t.y.size for t in validation)
    v = sum(float(np.sum((t.y - s) ** 2)) for t, s in zip(validation, sims_v, strict=True)) / n
    log_v = math.log(v) if v > 0.0 else -math.inf
    d = structure.n_params
    return CandidateFit(
        structure=structure,
        model=model,
        initial=initial,
        fit_percent=_pooled_fit(estimation, sims_e),
        validation_fit_percent=_pooled_fit(validation, sims_v),
        test_fit_percent=tuple(
            (t.name, fit_percent(t.y, s))
            for t, s in zip([*estimation, *validation], [*sims_e, *sims_v], strict=True)
        ),
        bic=n * log_v + d * math.log(n),
        aic=n * log_v + 2.0 * d,
        residual_checks=tuple(
            residual_check(t.y - s, t.u, min(lags, t.y.size - 1), t.name)
            for t, s in zip(validation, sims_v, strict=True)
        ),
        nfev=info.nfev,
        optimizer_message=info.message,
    )


def identify(
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    structures: Sequence[Structure] | None = None,
    lags: int = 25,
    fit_tolerance_percent: float = 0.1,
    max_delay_s: float | None = None,
) -> IdentificationResult:
    """Fit every candidate structure, check it, and select one.

    Each structure is fitted by :func:`fit_structure` on the estimation tests and
    judged on the held-out validation tests: NRMSE fit (:func:`fit_percent`), BIC
    (:data:`BIC_FORMULA`) and residual correlations (:func:`residual_check`).
    Selection: among the stable candidates, take the one with the lowest BIC; then
    prefer the candidate with the fewest parameters (ties: lower BIC) whose validation
    fit is within ``fit_tolerance_percent`` of that one's, because a smaller
    improvement is not a meaningful one (on noise-free data V is round-off and BIC
    alone would reward it). :data:`PAPER_STRUCTURE` is always fitted.

    Parameters
    ----------
    estimation, validation : sequence of StepTest
        At least one each; offset-free (:func:`remove_offsets`), uniform grid
        (:func:`resample`); the estimation tests share one sample interval.
    structures : sequence of Structure or None
        Candidates; None: :func:`candidate_structures`.
    lags : int, >= 1
        Largest lag of the residual checks [samples].
    fit_tolerance_percent : float, >= 0
        Parsimony tolerance [percentage points of validation fit].
    max_delay_s : float or None
        Largest dead time [s]; None: 20 % of the shortest estimation record.

    Returns
    -------
    IdentificationResult

    Raises
    ------
    IdentificationError
        For missing, non-uniform or offset data, bad settings, or no stable candidate.
    """
    _require_ready(estimation, "estimation")
    _require_ready(validation, "validation")
    if not (math.isfinite(fit_tolerance_percent) and fit_tolerance_percent >= 0.0):
        raise IdentificationError(
            f"fit_tolerance_percent must be finite and >= 0, got {fit_tolerance_percent!r}"
        )
    chosen = list(candidate_structures() if structures is None else structures)
    if PAPER_STRUCTURE not in chosen:
        chosen.append(PAPER_STRUCTURE)
    chosen.sort(key=lambda s: (s.n_poles, s.n_params, s.delay))
    fits: list[CandidateFit] = []
    for structure in chosen:
        nested = [
            f.model
            for f in fits
            if f.structure.n_poles == structure.n_poles
            and f.structure.n_zeros <= structure.n_zeros
            and f.structure.delay <= structure.delay
        ]
        fits.append(_evaluate(structure, estimation, validation, lags, max_delay_s, nested))
    stable = [f for f in fits if f.model.is_stable and math.isfinite(f.validation_fit_percent)]
    if not stable:
        raise IdentificationError(
            f"no candidate structure gave a stable model: {[f.name for f in fits]}"
        )
    best = min(stable, key=lambda f: f.bic)
    close = [
        f
        for f in stable
        if f.validation_fit_percent >= best.validation_fit_percent - fit_tolerance_percent
    ]
    selected = min(close, key=lambda f: (f.structure.n_params, f.bic))
    paper = next(f for f in fits if f.structure == PAPER_STRUCTURE)
    return IdentificationResult(tuple(fits), selected, paper, float(fit_tolerance_percent))


# -------------------------------------------------------------------------- figure
def plot_identification(
    result: IdentificationResult,
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    path: str | PathLike,
    reference_poles: Sequence[complex] = (),
    reference_label: str = "reference",
    dpi: int = 120,
) -> Path:
    """Write measured vs model step responses and the pole map as a PNG.

    Left: every test (measured, thin) with the selected model (solid) and the paper's
    structure (dashed). Right: poles of both models and optional reference poles.

    Parameters
    ----------
    result : IdentificationResult
    estimation, validation : sequence of StepTest
        The data passed to :func:`identify`.
    path : str or path-like
        The PNG file.
    reference_poles : sequence of complex
        Poles drawn for comparison [1/s], e.g. those of paper eq. 9.
    reference_label : str
        Legend text of the reference poles.
    dpi : int
        Resolution.

    Returns
    -------
    Path
        The PNG file.
    """
    fig = Figure(figsize=(11.0, 4.6))
    FigureCanvasAgg(fig)  # the Agg backend, independent of pyplot's global state
    ax_t, ax_p = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    models = [(result.selected, "-")]
    if result.selected is not result.paper:
        models.append((result.paper, "--"))
    for role, tests in (("est.", estimation), ("val.", validation)):
        for test in tests:
            (line,) = ax_t.plot(
                test.time_s, test.y, linewidth=0.7, alpha=0.6, label=f"{test.name} ({role})"
            )
            for cand, style in models:
                ax_t.plot(
                    test.time_s,
                    cand.model.simulate(test.time_s, test.u),
                    style,
                    color=line.get_color(),
                    linewidth=1.4,
                )
    ax_t.set_xlabel("time [s]")
    ax_t.set_ylabel("output change from the initial value")
    names = " (solid), ".join(c.name for c, _ in models)
    ax_t.set_title(f"Measured (thin) and model: {names}" + (" (dashed)" if len(models) > 1 else ""))
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(fontsize=7)
    for (cand, _), marker in zip(models, ("x", "+"), strict=False):
        p = cand.model.poles
        ax_p.plot(p.real, p.imag, marker, markersize=9, linestyle="none", label=cand.name)
    if len(reference_poles):
        r = np.asarray(reference_poles, dtype=complex)
        ax_p.plot(r.real, r.imag, "o", markerfacecolor="none", markersize=9, label=reference_label)
    ax_p.axvline(0.0, color="k", linewidth=0.6)
    ax_p.axhline(0.0, color="k", linewidth=0.6)
    ax_p.set_xlabel("real part [1/s]")
    ax_p.set_ylabel("imaginary part [1/s]")
    ax_p.set_title("Poles")
    ax_p.grid(True, alpha=0.3)
    ax_p.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi)
    return out
