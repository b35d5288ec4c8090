"""Tests of the planetary train and the wet clutches against analytic truths."""

import dataclasses
import math

import numpy as np
import pytest

from hmcvt_plant import Plant, PlantError, clutch, planetary
from hmcvt_plant.plant_ports import CLUTCH_START
from hmcvt_plant.transmission import TransmissionConstants


def test_planetary_willis_relation_holds_for_any_speeds(params):
    g = params.planetary
    rng = np.random.default_rng(19)
    for w_e, w_m in rng.uniform(-300.0, 300.0, size=(20, 2)):
        w_c = planetary.carrier_speed(w_e, w_m, g)
        w_ring, w_sun = w_e / g.ring_gear_ratio, -w_m / g.sun_gear_ratio
        k = g.ring_sun_ratio
        assert w_sun + k * w_ring == pytest.approx((1.0 + k) * w_c, rel=1e-14, abs=1e-12)


def test_planetary_torque_split_conserves_power(params):
    """T_c w_c = T_ring w_ring + T_sun w_sun whenever the Willis relation holds."""
    g = params.planetary
    w_e, w_m, t_c = 170.0, -40.0, 900.0
    t_ring, t_sun = planetary.ring_sun_torques(t_c, g)
    w_c = planetary.carrier_speed(w_e, w_m, g)
    w_ring, w_sun = w_e / g.ring_gear_ratio, -w_m / g.sun_gear_ratio
    assert t_ring * w_ring + t_sun * w_sun == pytest.approx(t_c * w_c, rel=1e-14)


def test_planetary_shift_at_sigma_one_is_synchronous_with_the_ideal_unit(params):
    """Leak-free: w_m = sigma w_e q_pmax / (i4 q_m); at sigma = 1 both c1 halves agree."""
    h, d, g = params.hydraulic, params.driveline, params.planetary
    w_e = 160.0
    w_m = 1.0 * w_e * h.pump_displacement / (h.pump_gear_ratio * h.motor_displacement)
    assert planetary.c1_input_speed(w_e, w_m, g) == pytest.approx(w_m / d.gear_ratio, rel=1e-14)
    assert planetary.synchronous_motor_speed(w_e, g, d) == pytest.approx(w_m, rel=1e-14)
    # HM1 end (sigma = -1): three times the HM0 end ratio 1 / i
    assert planetary.c1_input_speed(w_e, -w_m, g) / w_e == pytest.approx(3.0 / d.gear_ratio)
    # and the ratio rises monotonically as sigma goes back from +1 to -1
    ratios = [planetary.c1_input_speed(w_e, s * w_m, g) / w_e for s in np.linspace(1, -1, 9)]
    assert np.all(np.diff(ratios) > 0.0)


def test_planetary_leak_free_plant_reaches_c1_synchronism_at_sigma_one(params):
    """The physical plant without leakage settles at sigma = 1 with c1's slip at 0."""
    # no leakage; damping from the motor instead of the bleed, so the loop settles
    h = dataclasses.replace(
        params.hydraulic, leakage_coefficient=0.0, bleed_coefficient=0.0, motor_damping=1.0
    )
    v = dataclasses.replace(params.vehicle, drawbar_force=5000.0)  # room for the damping
    plant = Plant(dataclasses.replace(params, hydraulic=h, vehicle=v))
    for k in range(700):
        t = 0.02 * k
        plant.step(t, 0.02, {"pedal": 0.6, "sigma_cmd": min(1.0, t / 6.0), **CLUTCH_START})
    out = plant.outputs()
    assert abs(out["c1_slip_speed"]) < 1e-5 * out["output_speed"]
    loaded = Plant(params)  # with leakage: c1's carrier half runs ahead (must slip)
    for k in range(1600):
        t = 0.005 * k
        loaded.step(t, 0.005, {"pedal": 0.6, "sigma_cmd": min(1.0, t / 4.0), **CLUTCH_START})
    assert loaded.outputs()["c1_slip_speed"] > 0.3 * loaded.outputs()["output_speed"]


def test_clutch_friction_goes_from_static_to_kinetic_smoothly(params):
    c = params.c0
    assert clutch.friction_coefficient(0.0, c) == c.static_friction
    assert clutch.friction_coefficient(-1e3, c) == pytest.approx(c.kinetic_friction)
    mus = [clutch.friction_coefficient(w, c) for w in np.linspace(0.0, 20.0, 50)]
    assert np.all(np.diff(mus) < 0.0)


def test_clutch_capacity_and_design_margin(params):
    """2.0 MPa holds both clutches against the largest loads the relief valve allows."""
    c0, c1, h, d, g = params.c0, params.c1, params.hydraulic, params.driveline, params.planetary
    assert clutch.capacity(0.1e6, 0.0, c0) == 0.0  # below the kiss point
    cap0 = clutch.capacity(2.0e6, 0.0, c0)
    assert cap0 == pytest.approx(0.13 * (2.0e6 * 4.5e-3 - 900.0) * 8 * 0.10)
    motor_max = h.motor_displacement * h.relief_pressure  # at the motor shaft = c0's shaft
    assert cap0 > 1.6 * motor_max
    carrier_max = (1.0 + g.ring_sun_ratio) * motor_max / g.sun_gear_ratio
    assert clutch.capacity(2.0e6, 0.0, c1) > 1.35 * carrier_max
    assert d.gear_ratio * cap0 == pytest.approx(3159.0, rel=1e-12)


def test_clutch_pressure_crossing_is_the_analytic_instant(params):
    c = params.c1
    t = clutch.pressure_crossing(0.0, 1.0e6, clutch.kiss_pressure(c), c)
    assert t == pytest.approx(-c.fill_time_constant * math.log(1.0 - 0.2), rel=1e-14)
    assert clutch.lagged_pressure(0.0, 1.0e6, t, c) == pytest.approx(0.2e6, rel=1e-14)
    assert clutch.pressure_crossing(0.0, 0.1e6, 0.2e6, c) == math.inf


def test_clutch_dead_time_queue_and_state():
    line = clutch.DeadTime(0.05, 2.0e6)
    line.receive(1.0, 2.0e6)  # no change: nothing pending
    assert line.next_change() == math.inf
    line.receive(1.0, 1.0e6)
    line.receive(1.02, 0.0)
    assert line.next_change() == pytest.approx(1.05)
    copy = clutch.DeadTime(0.05, 0.0)
    copy.set_state(line.get_state())
    line.advance(1.06)
    assert line.effective == 1.0e6 and line.next_change() == pytest.approx(1.07)
    assert copy.effective == 2.0e6
    copy.advance(1.1)
    assert copy.effective == 0.0


@pytest.mark.parametrize("h_s", [0.005, 0.02, 0.06])
def test_clutch_fill_lag_and_dead_time_match_the_step_response(params, h_s):
    """c1's pressure after a command step at 0.6 s: 0 for one dead time, then 1 - e^(-t/tau)."""
    plant = Plant(params)
    c = params.c1
    for k in range(round(1.2 / h_s)):
        t = k * h_s
        cmd = 1.0e6 if t >= 0.6 - 1e-12 else 0.0
        plant.step(t, h_s, {"pedal": 0.6, "sigma_cmd": 0.0, **CLUTCH_START, "c1_pressure_cmd": cmd})
        t_end = (k + 1) * h_s
        lag = t_end - 0.6 - c.dead_time
        expected = 0.0 if lag <= 0.0 else 1.0e6 * (1.0 - math.exp(-lag / c.fill_time_constant))
        assert plant.outputs()["c1_pressure"] == pytest.approx(expected, rel=1e-12, abs=1e-6)
        assert plant.outputs()["c0_pressure"] == 2.0e6


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("c0_pressure_cmd", -1.0, r"c0_pressure_cmd must be within \[0, 4e\+06\] \[Pa\], got -1.0"),
        (
            "c1_pressure_cmd",
            float("nan"),
            r"c1_pressure_cmd must be a finite number within \[0, 4e\+06\] \[Pa\], got nan",
        ),
        ("c1_pressure_cmd", 5.0e6, r"c1_pressure_cmd must be within \[0, 4e\+06\] \[Pa\]"),
    ],
)
def test_clutch_bad_pressure_command_is_refused(params, name, value, match):
    for model in ("physical", "identified"):
        plant = Plant(params, model=model)
        before = plant.get_state()
        inputs = {"pedal": 0.6, "sigma_cmd": 0.1, **CLUTCH_START, name: value}
        with pytest.raises(PlantError, match=match):
            plant.step(0.0, 0.01, inputs)
        assert plant.get_state() == before


def test_transmission_constants_refer_the_vehicle_to_the_output_shaft(params):
    k = TransmissionConstants.from_params(params)
    d, v = params.driveline, params.vehicle
    j_out = d.output_inertia + v.mass * v.wheel_radius**2 / (d.final_drive_ratio**2 * d.efficiency)
    assert k.inertias[2] == pytest.approx(j_out, rel=1e-14)
    assert k.inertias[1] + k.inertias[2] / d.gear_ratio**2 == pytest.approx(
        k.base.inertia, rel=1e-14
    )
