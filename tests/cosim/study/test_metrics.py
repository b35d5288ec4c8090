"""Tests of cosim.study.metrics against synthetic signals with analytic answers."""

import math

import numpy as np
import pytest

from cosim.study.metrics import (
    engine_speed_drop,
    first_time_at_or_above,
    first_true_time,
    peak_abs,
    settling_time,
    start_metrics,
    start_time,
)


def test_settling_time_first_order_analytic():
    tau = 0.7
    t = np.linspace(0.0, 10.0, 20001)
    x = 1.0 - np.exp(-t / tau)
    # |x - 1| = exp(-t/tau) <= 0.02  <=>  t >= tau ln 50
    assert settling_time(t, x, 0.02, final=1.0) == pytest.approx(tau * math.log(50.0), abs=1e-6)


def test_settling_time_underdamped_uses_last_exit():
    zeta, wn = 0.375, 12.03
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, 5.0, 50001)
    x = 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    ts = settling_time(t, x, 0.02, final=1.0)
    after = t > ts + 1e-4
    assert np.all(np.abs(x[after] - 1) <= 0.02)
    assert abs(x[np.searchsorted(t, ts) - 1] - 1) > 0.02 - 1e-4
    # the 2 % envelope bound: exp(-zeta wn t)/sqrt(1-zeta^2) = 0.02
    bound = -math.log(0.02 * math.sqrt(1 - zeta**2)) / (zeta * wn)
    assert ts <= bound


def test_settling_time_already_settled_and_never():
    t = np.arange(5.0)
    assert settling_time(t, np.ones(5)) == 0.0
    assert math.isnan(settling_time(t, np.array([1.0, 1, 1, 1, 2]), final=1.0))


def test_first_time_and_flags():
    t = np.arange(0.0, 1.0, 0.1)
    x = np.minimum(t / 0.5, 1.0)
    assert first_time_at_or_above(t, x, 1.0) == pytest.approx(0.5)
    assert math.isnan(first_time_at_or_above(t, x, 2.0))
    assert first_true_time(t, t > 0.65) == pytest.approx(0.7)


def test_start_time_is_later_of_sigma_and_ratio():
    t = np.linspace(0.0, 30.0, 30001)
    t_step = 1.0
    sigma = np.clip((t - t_step) / 10.0, 0.0, 1.0)  # reaches 1 at 11 s
    ratio = 0.25 * (1 - np.exp(-np.maximum(t - 12.0, 0.0) / 0.2))  # settles at 12 + 0.2 ln 50
    ratio[t < 12.0] = 0.0
    expected = 12.0 + 0.2 * math.log(50.0) - t_step
    assert start_time(t, sigma, ratio, t_step) == pytest.approx(expected, abs=1e-4)
    early_ratio = np.full_like(t, 0.25)
    assert start_time(t, sigma, early_ratio, t_step) == pytest.approx(10.0, abs=1e-9)


def test_start_time_counts_from_the_last_return_of_sigma_to_one():
    t = np.linspace(0.0, 30.0, 3001)
    sigma = np.clip(t / 5.0, 0.0, 1.0)
    sigma[(t > 8.0) & (t < 12.0)] = 0.9  # backed off by the stall protection, back at 12 s
    assert start_time(t, sigma, np.full_like(t, 0.2), 0.0) == pytest.approx(12.0, abs=1e-9)
    sigma[t >= 12.0] = 0.9  # never back at 1: no start
    assert math.isnan(start_time(t, sigma, np.full_like(t, 0.2), 0.0))


def test_start_time_nan_when_sigma_never_full_or_run_too_short():
    t = np.linspace(0.0, 10.0, 101)
    assert math.isnan(start_time(t, np.full_like(t, 0.5), np.ones_like(t), 0.0))
    sigma = (t >= 9.5).astype(float)
    assert math.isnan(start_time(t, sigma, np.ones_like(t), 0.0, min_hold_s=1.0))


def test_engine_speed_drop_analytic():
    t = np.linspace(0.0, 10.0, 1001)
    w0, dip = 130.0, 12.0
    w = w0 - dip * np.sin(np.pi * np.clip(t - 2.0, 0, 4) / 4)
    drop, before, minimum = engine_speed_drop(t, w, 2.0)
    assert before == w0
    assert minimum == pytest.approx(w0 - dip)
    assert drop == pytest.approx(dip)


def test_engine_speed_drop_needs_samples_before_step():
    with pytest.raises(ValueError, match="after the pedal step"):
        engine_speed_drop(np.array([1.0, 2.0]), np.array([1.0, 1.0]), 0.5)


def test_peak_abs_after_time():
    t = np.arange(6.0)
    assert peak_abs(t, np.array([-9.0, 1, -3, 2, 0, 1]), 1.0) == 3.0


def test_metrics_reject_bad_arrays():
    with pytest.raises(ValueError, match="strictly increasing"):
        peak_abs(np.array([0.0, 0.0]), np.array([1.0, 2.0]), 0.0)
    with pytest.raises(ValueError, match="equal non-zero length"):
        peak_abs(np.array([0.0, 1.0]), np.array([1.0]), 0.0)


def test_start_metrics_from_recording():
    t = np.linspace(0.0, 20.0, 2001)
    dtype = [
        (n, float)
        for n in (
            "time",
            "controller.sigma_cmd",
            "plant.speed_ratio",
            "plant.engine_speed",
            "plant.vehicle_jerk",
            "plant.pressure_difference",
            "controller.intention",
            "controller.speed_deviation",
        )
    ] + [("controller.c0_release", bool)]
    rec = np.zeros(t.size, dtype=dtype)
    rec["time"] = t
    rec["controller.sigma_cmd"] = np.clip(t / 5.0, 0, 1)
    rec["plant.speed_ratio"] = 0.25 * np.clip(t / 5.0, 0, 1)
    rec["plant.engine_speed"] = 150.0 - 10.0 * np.exp(-((t - 3.0) ** 2))
    rec["plant.vehicle_jerk"] = np.where(t < 0.5, 4.0, 0.0)
    rec["plant.pressure_difference"] = 2e7 * np.exp(-((t - 1.0) ** 2))
    rec["controller.c0_release"] = t >= 6.0
    rec["controller.intention"] = 4.0  # row M of Table 1
    rec["controller.speed_deviation"] = np.where(t > 0.0, np.clip(t - 4.0, -5.0, 5.0), 9.0)
    m = start_metrics(rec, 0.5, 0.0, "fuzzy")
    assert m.pedal == 0.5
    assert m.start_time_s == pytest.approx(5.0, abs=1e-9)
    assert m.engine_speed_drop_rad_s == pytest.approx(10.0 - 10.0 * math.exp(-9.0), abs=1e-3)
    assert m.max_jerk_mps3 == 4.0
    assert m.max_pressure_difference_pa == pytest.approx(2e7)
    assert m.sigma_full_time_s == pytest.approx(5.0)
    assert m.hm0_end_time_s == pytest.approx(6.0)
    assert m.min_engine_speed_time_s == pytest.approx(3.0)
    recovery = 10.0 - 10.0 * math.exp(-9.0)  # engine at 6 s (150 - 10 e^-9) minus its min 140
    assert m.engine_speed_recovery_rad_s == pytest.approx(recovery, abs=1e-3)
    assert (m.deviation_min, m.deviation_max) == (pytest.approx(-3.99), 5.0)  # t = 0 unsampled
    assert m.rules_fired == (15, 16, 17, 18, 19, 20, 21)  # row M (rules 15..21), all E sets
    assert m.strategy == "fuzzy" and m.display()["rules_fired"] == list(m.rules_fired)
    assert set(m.as_dict()) >= {"start_time_s", "max_jerk_mps3"}


def test_start_metrics_without_c0_release_is_not_complete():
    t = np.linspace(0.0, 10.0, 101)
    names = ("time", "controller.sigma_cmd", "plant.speed_ratio", "plant.engine_speed")
    names += ("plant.vehicle_jerk", "plant.pressure_difference", "controller.intention")
    rec = np.zeros(t.size, [(n, float) for n in (*names, "controller.speed_deviation")]
                   + [("controller.c0_release", bool)])  # fmt: skip
    rec["time"], rec["controller.sigma_cmd"], rec["plant.engine_speed"] = t, 1.0, 150.0
    m = start_metrics(rec, 0.5, 0.0)
    assert not m.start_complete and math.isnan(m.start_time_s)  # settled, but never shifted
