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


def test_start_time_is_sigma_cmds_arrival_at_one_before_the_shift():
    t = np.linspace(0.0, 30.0, 30001)
    t_step = 1.0
    sigma = np.clip((t - t_step) / 10.0, 0.0, 1.0)  # reaches 1 at 11 s
    assert start_time(t, sigma, t_step, 12.5) == pytest.approx(10.0, abs=1e-9)
    assert math.isnan(start_time(t, sigma, t_step, math.nan))  # no shift: no start


def test_start_time_counts_from_the_last_return_of_sigma_to_one():
    t = np.linspace(0.0, 30.0, 3001)
    sigma = np.clip(t / 5.0, 0.0, 1.0)
    sigma[(t > 8.0) & (t < 12.0)] = 0.9  # backed off by the stall protection, back at 12 s
    assert start_time(t, sigma, 0.0, 14.0) == pytest.approx(12.0, abs=1e-9)
    sigma[t >= 20.0] = 0.5  # what follows the shift (HM1) does not count
    assert start_time(t, sigma, 0.0, 14.0) == pytest.approx(12.0, abs=1e-9)


def test_start_time_nan_when_sigma_below_one_at_the_shift():
    t = np.linspace(0.0, 10.0, 101)
    assert math.isnan(start_time(t, np.full_like(t, 0.5), 0.0, 8.0))
    sigma = (t >= 9.5).astype(float)
    assert math.isnan(start_time(t, sigma, 0.0, 9.0))


def test_engine_speed_drop_up_to_the_shift():
    t = np.linspace(0.0, 10.0, 1001)
    w = 130.0 - np.where(t > 6.0, 50.0, 0.0) - 5.0 * np.sin(np.pi * np.clip(t - 2.0, 0, 2) / 2)
    assert engine_speed_drop(t, w, 1.0, until_s=5.0) == (
        pytest.approx(5.0),
        130.0,
        pytest.approx(125.0),
    )
    assert engine_speed_drop(t, w, 1.0)[0] == pytest.approx(50.0)  # the dip after 6 s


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


_PLANT_SHIFT = (
    "plant.shift_start_time",
    "plant.shift_end_time",
    "plant.slip_energy_c0",
    "plant.slip_energy_c1",
    "plant.peak_acceleration",
    "plant.shift_peak_jerk",
    "plant.shift_start_output_torque",
    "plant.shift_min_output_torque",
    "plant.shift_start_engine_speed",
    "plant.shift_min_engine_speed",
    "plant.transmission_range",
)


def _recording(t: np.ndarray) -> np.ndarray:
    """A zero study recording with the columns start_metrics reads (no shift yet)."""
    floats = (
        "time",
        "controller.sigma_cmd",
        "plant.speed_ratio",
        "plant.engine_speed",
        "plant.vehicle_jerk",
        "plant.pressure_difference",
        "controller.intention",
        "controller.speed_deviation",
        "controller.shift_phase",
        *_PLANT_SHIFT,
    )
    flags = ("controller.c0_release", "controller.c1_engage")
    rec = np.zeros(t.size, [(n, float) for n in floats] + [(n, bool) for n in flags])
    rec["time"] = t
    rec["plant.shift_start_time"] = rec["plant.shift_end_time"] = -1.0  # the plant's "not yet"
    return rec


def test_start_metrics_from_recording():
    t = np.linspace(0.0, 20.0, 2001)
    rec = _recording(t)
    rec["controller.sigma_cmd"] = np.clip(t / 5.0, 0, 1)
    rec["plant.speed_ratio"] = 0.25 * np.clip(t / 5.0, 0, 1)
    rec["plant.engine_speed"] = 150.0 - 10.0 * np.exp(-((t - 3.0) ** 2))
    rec["plant.engine_speed"][t > 5.6] -= 30.0  # the shift's dip: not the start's drop
    rec["plant.vehicle_jerk"] = np.where(t < 0.5, 4.0, np.where(t > 5.6, 99.0, 0.0))
    rec["plant.pressure_difference"] = 2e7 * np.exp(-((t - 1.0) ** 2))
    rec["controller.c1_engage"] = t >= 5.5
    rec["controller.c0_release"] = t >= 6.0
    rec["controller.shift_phase"] = np.where(t >= 7.0, 4.0, np.where(t >= 5.5, 1.0, 0.0))
    rec["plant.transmission_range"] = t >= 7.0
    last = rec[-1:]
    for name, value in {
        "plant.shift_start_time": 5.6,
        "plant.shift_end_time": 7.0,
        "plant.slip_energy_c0": 120.0,
        "plant.slip_energy_c1": 440.0,
        "plant.peak_acceleration": 2.5,
        "plant.shift_peak_jerk": 99.0,
        "plant.shift_start_output_torque": 1400.0,
        "plant.shift_min_output_torque": 420.0,
        "plant.shift_start_engine_speed": 150.0,
        "plant.shift_min_engine_speed": 120.0,
    }.items():
        last[name] = value
    rec[-1:] = last
    rec["controller.intention"] = 4.0  # row M of Table 1
    rec["controller.speed_deviation"] = np.where(t > 0.0, np.clip(t - 4.0, -5.0, 5.0), 9.0)
    m = start_metrics(rec, 0.5, 0.0, "fuzzy")
    assert m.pedal == 0.5 and m.end_mode == "HM1" and m.start_complete
    assert m.start_time_s == pytest.approx(5.0, abs=1e-9)
    assert m.engine_speed_drop_rad_s == pytest.approx(10.0 - 10.0 * math.exp(-9.0), abs=1e-3)
    assert m.max_jerk_mps3 == 4.0
    assert m.max_pressure_difference_pa == pytest.approx(2e7)
    assert m.sigma_full_time_s == pytest.approx(5.0)
    assert m.hm0_end_time_s == pytest.approx(6.0)
    assert m.min_engine_speed_time_s == pytest.approx(3.0)
    recovery = 10.0 - 10.0 * math.exp(-6.25)  # engine at the shift begin, 5.5 s, minus its min
    assert m.engine_speed_recovery_rad_s == pytest.approx(recovery, abs=1e-3)
    # E over the start (t = 0 unsampled, up to the shift begin at 5.5 s)
    assert (m.deviation_min, m.deviation_max) == (pytest.approx(-3.99), pytest.approx(1.5))
    assert m.rules_fired == (15, 16, 17, 18, 19)  # row M of Table 1 up to E = 1.5
    assert m.strategy == "fuzzy" and m.display()["rules_fired"] == list(m.rules_fired)
    assert (m.shift_start_s, m.shift_end_s) == (5.6, 7.0)
    assert (m.slip_energy_c0_j, m.slip_energy_c1_j, m.peak_acceleration_mps2) == (120, 440, 2.5)
    assert m.shift_peak_jerk_mps3 == 99.0 and m.torque_interruption_ratio == pytest.approx(0.3)
    assert m.display()["shift_engine_speed_drop_rpm"] == pytest.approx(30.0 * 30.0 / math.pi)
    assert set(m.as_dict()) >= {"start_time_s", "max_jerk_mps3", "end_mode"}


@pytest.mark.parametrize(
    ("phase", "mode"), [(0.0, "HM0"), (2.0, "shifting"), (4.0, "shifting"), (5.0, "aborted")]
)
def test_start_metrics_of_a_run_not_ending_in_hm1_is_not_complete(phase, mode):
    t = np.linspace(0.0, 10.0, 101)
    rec = _recording(t)
    rec["controller.sigma_cmd"], rec["plant.engine_speed"] = 1.0, 150.0
    rec["controller.c1_engage"] = phase > 0.0
    rec["controller.shift_phase"] = phase
    m = start_metrics(rec, 0.5, 0.0)
    assert m.end_mode == mode and not m.start_complete and math.isnan(m.start_time_s)
    assert math.isnan(m.shift_start_s) and math.isnan(m.torque_interruption_ratio)
    assert start_metrics(rec, 0.5, 0.0, stall_time_s=9.0).end_mode == "stalled"
