"""Tests of the identified eq. 9 model and the numpy-only ZOH discretization."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from hmcvt_plant.identified import (
    EQ9_DENOMINATOR,
    EQ9_GAIN,
    eq9_factors,
    eq9_state_space,
    expm,
    zoh_discretize,
)

EQ9 = scipy.signal.TransferFunction([EQ9_GAIN], list(EQ9_DENOMINATOR))


@pytest.mark.parametrize("scale", [1e-6, 0.3, 1.0, 7.0, 60.0])
def test_expm_matches_scipy(scale):
    rng = np.random.default_rng(42)
    a = rng.normal(size=(5, 5)) * scale
    ref = scipy.linalg.expm(a)
    assert np.max(np.abs(expm(a) - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.parametrize("h_s", [1e-4, 0.005, 0.055, 0.5, 3.0])
def test_zoh_discretize_matches_cont2discrete(h_s):
    a, b = eq9_state_space()
    phi, gamma = zoh_discretize(a, b, h_s)
    phi_ref, gamma_ref, *_ = scipy.signal.cont2discrete(
        (a, b.reshape(3, 1), np.eye(3), np.zeros((3, 1))), h_s, method="zoh"
    )
    np.testing.assert_allclose(phi, phi_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(gamma, gamma_ref.ravel(), rtol=0, atol=1e-13)


def test_eq9_factors_reproduce_denominator():
    t_act, a, b = eq9_factors()
    np.testing.assert_allclose(np.polymul([t_act, 1.0], [a, b, 1.0]), EQ9_DENOMINATOR, rtol=1e-12)
    assert t_act == pytest.approx(0.1041, abs=5e-4)


def test_identified_step_response_matches_scipy_step(params, simulate):
    h = 0.005
    rec = simulate(params, lambda t: 0.5, lambda t: 1.0, 3.0, h, model="identified")
    _, y_ref = scipy.signal.step(EQ9, T=np.r_[0.0, rec["time"]])
    np.testing.assert_allclose(rec["speed_ratio"], y_ref[1:], rtol=0, atol=1e-9)
    assert rec["hm0_end_speed_ratio"][-1] == EQ9_GAIN
    assert rec["speed_ratio"].max() == pytest.approx(EQ9_GAIN * 1.116, rel=0.01)


def test_identified_lsim_with_changing_input_and_step(params, simulate):
    """A piecewise-constant ramp with two step sizes, against scipy.signal.lsim (ZOH)."""

    def u_of_t(t):
        return min(1.0, round(t / 0.055) * 0.013)

    rec = simulate(params, lambda t: 0.25, u_of_t, 0.055 * 120, 0.055, model="identified")
    t = np.r_[0.0, rec["time"]]
    u = np.array([u_of_t(tk) for tk in t])
    _, y_ref, _ = scipy.signal.lsim(EQ9, u, t, interp=False)
    np.testing.assert_allclose(rec["speed_ratio"], y_ref[1:], rtol=0, atol=1e-9)


def test_identified_outputs_derived_from_eps(params, simulate):
    rec = simulate(params, lambda t: 0.5, lambda t: 1.0, 2.0, 0.005, model="identified")
    d, v = params.driveline, params.vehicle
    np.testing.assert_allclose(rec["output_speed"], rec["speed_ratio"] * rec["engine_speed"])
    np.testing.assert_allclose(rec["motor_speed"], rec["output_speed"] * d.gear_ratio)
    np.testing.assert_allclose(
        rec["vehicle_speed"], rec["output_speed"] * v.wheel_radius / d.final_drive_ratio
    )
    t = np.r_[0.0, rec["time"]]
    a = np.r_[0.0, rec["vehicle_acceleration"]]
    j = np.r_[rec["vehicle_jerk"][0], rec["vehicle_jerk"]]
    v_int = np.cumsum(np.r_[0.0, 0.5 * (a[1:] + a[:-1]) * np.diff(t)])
    a_int = np.cumsum(np.r_[0.0, 0.5 * (j[1:] + j[:-1]) * np.diff(t)])
    v_max, a_max = rec["vehicle_speed"].max(), np.abs(a).max()
    np.testing.assert_allclose(v_int[1:], rec["vehicle_speed"], rtol=0, atol=5e-4 * v_max)
    np.testing.assert_allclose(a_int, a, rtol=0, atol=5e-3 * a_max)
