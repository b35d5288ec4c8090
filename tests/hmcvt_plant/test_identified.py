"""Tests of the identified third-order model and the numpy-only ZOH discretization."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from hmcvt_plant.identified import (
    EQ9_DENOMINATOR,
    EQ9_GAIN,
    expm,
    lag_factors,
    lag_state_space,
    zoh_discretize,
)
from hmcvt_plant.params import IdentifiedParams, ParameterError, params_from_flat

EQ9 = scipy.signal.TransferFunction([EQ9_GAIN], list(EQ9_DENOMINATOR))


@pytest.mark.parametrize("scale", [1e-6, 0.3, 1.0, 7.0, 60.0])
def test_expm_matches_scipy(scale):
    rng = np.random.default_rng(42)
    a = rng.normal(size=(5, 5)) * scale
    ref = scipy.linalg.expm(a)
    assert np.max(np.abs(expm(a) - ref)) <= 1e-12 * max(1.0, np.max(np.abs(ref)))


@pytest.mark.parametrize("h_s", [1e-4, 0.005, 0.055, 0.5, 3.0])
def test_zoh_discretize_matches_cont2discrete(h_s):
    a, b = lag_state_space(EQ9_GAIN, lag_factors(EQ9_DENOMINATOR, 0.1041))
    phi, gamma = zoh_discretize(a, b, h_s)
    phi_ref, gamma_ref, *_ = scipy.signal.cont2discrete(
        (a, b.reshape(3, 1), np.eye(3), np.zeros((3, 1))), h_s, method="zoh"
    )
    np.testing.assert_allclose(phi, phi_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(gamma, gamma_ref.ravel(), rtol=0, atol=1e-13)


def test_eq9_factors_reproduce_denominator():
    t_act, a, b = lag_factors(EQ9_DENOMINATOR, 0.1041)
    np.testing.assert_allclose(np.polymul([t_act, 1.0], [a, b, 1.0]), EQ9_DENOMINATOR, rtol=1e-12)
    assert t_act == pytest.approx(0.1041, abs=5e-4)


#: Stable cubics (a3, a2, a1, 1) from their roots [1/s]: three real, a faster pair, a triple root.
CUBICS = {
    "three real": (-3.0, -9.0, -40.0),
    "fast pair": (-20.0, -2.0 + 30.0j, -2.0 - 30.0j),
    "triple": (-10.0, -10.0, -10.0),
}


def _den(roots):
    den = np.real(np.poly(roots))
    return tuple(float(v) for v in den / den[-1])


@pytest.mark.parametrize("roots", CUBICS.values(), ids=CUBICS.keys())
def test_lag_factors_reproduce_any_stable_cubic(roots):
    den = _den(roots)
    t_act, a, b = lag_factors(den, 0.1041)
    np.testing.assert_allclose(np.polymul([t_act, 1.0], [a, b, 1.0]), den, rtol=1e-7)
    assert t_act > 0.0 and a > 0.0 and b > 0.0


def test_lag_factors_with_three_real_roots_take_the_one_nearest_the_actuator():
    den = _den(CUBICS["three real"])
    assert lag_factors(den, 0.1041)[0] == pytest.approx(1.0 / 9.0)  # -9 is nearest -9.6
    assert lag_factors(den, 0.4)[0] == pytest.approx(1.0 / 3.0)
    assert lag_factors(den, 0.01)[0] == pytest.approx(1.0 / 40.0)


@pytest.mark.parametrize("roots", CUBICS.values(), ids=CUBICS.keys())
def test_identified_plant_follows_its_parameters_exactly(params, simulate, roots):
    """Any stable cubic and gain: the ZOH steps match scipy.signal.lsim to 1e-9."""
    a3, a2, a1, _ = _den(roots)
    p = dataclasses.replace(params, identified=IdentifiedParams(gain=0.31, a3=a3, a2=a2, a1=a1))

    def u_of_t(t):
        return 0.2 + 0.6 * (t >= 0.1) - 0.3 * (t >= 0.7)

    rec = simulate(p, lambda t: 0.5, u_of_t, 1.5, 0.005, model="identified")
    t = np.r_[0.0, rec["time"]]
    tf = scipy.signal.TransferFunction([0.31], [a3, a2, a1, 1.0])
    _, y_ref, _ = scipy.signal.lsim(tf, [u_of_t(tk) for tk in t], t, interp=False)
    np.testing.assert_allclose(rec["speed_ratio"], y_ref[1:], rtol=0, atol=1e-9)
    assert rec["hm0_end_speed_ratio"][-1] == 0.31


def test_identified_params_default_to_eq9_and_are_fmu_parameters():
    i = IdentifiedParams()
    assert (i.gain, i.a3, i.a2, i.a1) == (EQ9_GAIN, *EQ9_DENOMINATOR[:3])
    p = params_from_flat({"identified_gain": 0.2, "identified_a1": 0.2})
    assert p.identified.gain == 0.2 and p.identified.a1 == 0.2


@pytest.mark.parametrize(
    ("values", "match"),
    [
        (
            {"a3": 0.01, "a2": 0.01341, "a1": 0.16653},
            r"unstable: the Hurwitz criterion needs identified_a2 \* identified_a1 > "
            r"identified_a3, got identified_a2 = 0.01341 s\^2, identified_a1 = 0.16653 s "
            r"\(product 0.00223\d* s\^3\), identified_a3 = 0.01 s\^3",
        ),
        ({"a3": -0.00072}, r"identified_a3 must be within \(0, inf\) \[s3\], got -0.00072"),
        ({"a2": 0.0}, r"identified_a2 must be within \(0, inf\) \[s2\], got 0.0"),
        ({"gain": float("nan")}, r"identified_gain .* got nan"),
    ],
)
def test_identified_params_refuse_unstable_or_bad_values(values, match):
    with pytest.raises(ParameterError, match=match):
        IdentifiedParams(**values)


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
