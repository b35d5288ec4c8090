"""Tests of cosim.study.metrics against synthetic signals with analytic answers."""

import math

import numpy as np
import pytest

from cosim.study.metrics import (
    first_time_at_or_above,
    first_true_time,
    settling_time,
    start_metrics,
)
from fuzzy_ctrl import StartController
from hmcvt_plant import Plant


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


def test_metrics_reject_bad_arrays():
    with pytest.raises(ValueError, match="strictly increasing"):
        first_time_at_or_above(np.array([0.0, 0.0]), np.array([1.0, 2.0]), 0.0)
    with pytest.raises(ValueError, match="equal non-zero length"):
        first_time_at_or_above(np.array([0.0, 1.0]), np.array([1.0]), 0.0)


def _recording(t: np.ndarray) -> np.ndarray:
    """A zero study recording of every plant and controller output; instants "not yet"."""
    columns = [("time", float)]
    for instance, ports in (("plant", Plant.ports), ("controller", StartController.ports)):
        columns += [(f"{instance}.{q.name}", q.kind) for q in ports.outputs]
    rec = np.zeros(t.size, columns)
    rec["time"] = t
    for name, _ in columns:
        if name.endswith("_time") and name != "time":
            rec[name] = -1.0  # an instant's "not yet"
    return rec


def _set_last(rec: np.ndarray, values: dict[str, float]) -> None:
    last = rec[-1:]
    for name, value in values.items():
        last[name] = value
    rec[-1:] = last


def test_start_metrics_from_recording():
    t = np.linspace(0.0, 20.0, 2001)
    rec = _recording(t)
    rec["plant.engine_speed"][0] = 150.0
    rec["controller.c1_engage"] = t >= 5.5
    rec["controller.shift_phase"] = np.where(t >= 7.0, 4, np.where(t >= 5.5, 1, 0))
    rec["plant.transmission_range"] = t >= 7.0
    _set_last(
        rec,
        {
            "controller.sigma_full_time": 4.0,
            "controller.sigma_last_full_time": 5.0,
            "controller.shift_begin_time": 5.44,
            "controller.c0_release_time": 6.0,
            "plant.start_min_engine_speed": 140.0,
            "plant.start_min_engine_speed_time": 3.0,
            "plant.c1_command_time": 5.44,
            "plant.c1_command_engine_speed": 146.0,
            "plant.start_peak_jerk": 4.0,
            "plant.peak_pressure_difference": 2e7,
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
        },
    )
    rec["controller.intention"] = 4.0  # row M of Table 1
    rec["controller.speed_deviation"] = np.where(t > 0.0, np.clip(t - 4.0, -5.0, 5.0), 9.0)
    m = start_metrics(rec, 0.5, 0.0, "fuzzy")
    assert m.pedal == 0.5 and m.end_mode == "HM1" and m.start_complete
    assert m.start_time_s == 5.0 and m.sigma_full_time_s == 4.0 and m.hm0_end_time_s == 6.0
    assert (m.engine_speed_before_rad_s, m.min_engine_speed_rad_s) == (150.0, 140.0)
    assert m.engine_speed_drop_rad_s == 10.0 and m.min_engine_speed_time_s == 3.0
    assert m.engine_speed_recovery_rad_s == 6.0  # at the first c1 command, minus the minimum
    assert m.max_jerk_mps3 == 4.0 and m.max_pressure_difference_pa == 2e7
    # E over the start's rows: t = 0 unsampled, up to the first row with c1_engage (5.5 s)
    assert (m.deviation_min, m.deviation_max) == (pytest.approx(-3.99), pytest.approx(1.5))
    assert m.rules_fired == (15, 16, 17, 18, 19)  # row M of Table 1 up to E = 1.5
    assert m.strategy == "fuzzy" and m.display()["rules_fired"] == list(m.rules_fired)
    assert (m.shift_start_s, m.shift_end_s) == (5.6, 7.0)
    assert (m.slip_energy_c0_j, m.slip_energy_c1_j, m.peak_acceleration_mps2) == (120, 440, 2.5)
    assert m.shift_peak_jerk_mps3 == 99.0 and m.torque_interruption_ratio == pytest.approx(0.3)
    assert m.display()["shift_engine_speed_drop_rpm"] == pytest.approx(30.0 * 30.0 / math.pi)
    assert set(m.as_dict()) >= {"start_time_s", "max_jerk_mps3", "end_mode"}
    later = start_metrics(rec, 0.5, 1.0)  # instants count from the pedal step
    assert later.start_time_s == 4.0 and later.min_engine_speed_time_s == 2.0


def test_start_metrics_need_the_recording_to_start_by_the_pedal_step():
    with pytest.raises(ValueError, match="after the pedal step"):
        start_metrics(_recording(np.array([1.0, 2.0])), 0.5, 0.5)


@pytest.mark.parametrize(
    ("phase", "mode"), [(0.0, "HM0"), (2.0, "shifting"), (4.0, "shifting"), (5.0, "aborted")]
)
def test_start_metrics_of_a_run_not_ending_in_hm1_is_not_complete(phase, mode):
    t = np.linspace(0.0, 10.0, 101)
    rec = _recording(t)
    rec["controller.sigma_cmd"], rec["plant.engine_speed"] = 1.0, 150.0
    rec["controller.c1_engage"] = phase > 0.0
    rec["controller.shift_phase"] = phase
    rec["controller.sigma_last_full_time"] = 2.0
    rec["controller.shift_begin_time"] = 3.0 if phase > 0.0 else -1.0
    m = start_metrics(rec, 0.5, 0.0)
    assert m.end_mode == mode and not m.start_complete and math.isnan(m.start_time_s)
    assert math.isnan(m.shift_start_s) and math.isnan(m.torque_interruption_ratio)
    assert start_metrics(rec, 0.5, 0.0, stall_time_s=9.0).end_mode == "stalled"
