"""The study's three starts at library level: paper numbers, E, rules, smoothness, strategies.

``library_loop`` steps PedalProfile -> StartController -> Plant exactly like the study's
Gauss-Seidel master, so these are the numbers the FMU study reports (docs/controller.md,
"Calibration").
"""

import functools
import math

import numpy as np
import pytest
from library_loop import held_pedal, run

from cosim.study.settings import PAPER_PEDALS, PAPER_RESULTS
from fuzzy_ctrl import default_controller_params, params_from_flat

RPM = 30.0 / math.pi
PERIOD = default_controller_params().control.sample_period


@functools.cache
def start(pedal: float, strategy: int = 0):
    return run(held_pedal(pedal), params_from_flat({"control_strategy": strategy}))


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_closed_loop_reproduces_the_paper_within_15_percent(pedal):
    paper_time, paper_drop = PAPER_RESULTS[pedal]
    r = start(pedal)
    assert r.start_time_s == pytest.approx(paper_time, rel=0.15)
    assert r.drop_rad_s * RPM == pytest.approx(paper_drop, rel=0.15)


def test_closed_loop_keeps_the_paper_trends():
    times = [start(p).start_time_s for p in PAPER_PEDALS]
    drops = [start(p).drop_rad_s for p in PAPER_PEDALS]
    assert times == sorted(times, reverse=True) and drops == sorted(drops)


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_closed_loop_deviation_takes_both_signs(pedal):
    """Both halves of Table 1 act: E reaches +0.35 and -0.35 in every start."""
    e_min, e_max = start(pedal).deviation_range()
    assert e_min <= -0.35 and e_max >= 0.35


def test_closed_loop_fires_at_least_12_rules_over_the_three_starts():
    fired = [set(start(p).rules()) for p in PAPER_PEDALS]
    assert all(len(f) >= 6 for f in fired)  # measured 14 / 7 / 14
    assert len(set().union(*fired)) >= 12  # measured 35


@pytest.mark.slow
def test_closed_loop_start_time_is_smooth_in_the_pedal():
    """Issue 22's aim for the defaults, pedal 20-100 % in 1 % steps: every start completes,
    from one step to the next the start time never rises by more than the larger of 1 % and
    one controller period, never falls by more than 5 % (measured: -4.65 % at 49 -> 50 %)."""
    times = np.array([start(p).start_time_s for p in np.round(np.arange(0.20, 1.001, 0.01), 2)])
    assert np.all(np.isfinite(times))
    rise = np.diff(times)
    assert np.all(rise <= np.maximum(0.01 * times[:-1], PERIOD) + 1e-9)
    assert np.min(rise / times[:-1]) >= -0.05


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_closed_loop_ramp_starts_as_fast_as_the_fuzzy(pedal):
    """The ramp law is calibrated to the fuzzy nominal start times (to one period)."""
    assert start(pedal, 1).start_time_s == pytest.approx(start(pedal).start_time_s, abs=PERIOD)


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_closed_loop_pi_meets_its_tuning_constraint(pedal):
    """The PI gains were searched subject to start times within 5 % of the fuzzy ones."""
    assert start(pedal, 2).start_time_s == pytest.approx(start(pedal).start_time_s, rel=0.05)


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_closed_loop_engine_minimum_comes_at_the_hm0_end(pedal):
    """Fig. 5 honestly: a steady sag whose minimum is where sigma_cmd reaches 1.

    The engine load grows with sigma under the constant (Coulomb) start load, so the
    engine speed falls until the HM0 end; it recovers less than 10 r/min before the shift
    begins (the c1 fill, ``shift_begin_time``).
    """
    r = start(pedal)
    t, w = r.rec["time"], r.rec["engine_speed"]
    before_shift = t <= r.rec["shift_begin_time"][-1] + 1e-9  # up to the first c1 command
    k = int(np.argmin(w[before_shift]))
    sigma_full = t[np.flatnonzero(r.rec["sigma_cmd"] >= 1.0)[0]]
    assert abs(t[k] - sigma_full) < 0.3
    assert (w[before_shift][-1] - w[k]) * RPM < 10.0
    assert r.metrics.min_engine_speed_rad_s == w[k]
