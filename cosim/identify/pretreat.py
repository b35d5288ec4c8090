"""Pre-treatment of step tests: offsets, trimming, resampling, low-pass."""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from cosim.errors import IdentificationError
from cosim.identify.data import MIN_SAMPLES, StepTest

__all__ = ["OFFSET_FRAC", "first_change", "lowpass", "remove_offsets", "resample", "trim"]

OFFSET_FRAC = 0.01
"""Fraction of its range by which an input first moves (the step) and by which an initial
value may differ from 0 in offset-free data."""


def first_change(u: np.ndarray) -> int:
    """Return the first index where u leaves u[0] by more than 1 % of its range."""
    span = float(np.max(u) - np.min(u))
    return int(np.flatnonzero(np.abs(u - u[0]) > OFFSET_FRAC * span)[0])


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
        n = max(1, first_change(test.u))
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
