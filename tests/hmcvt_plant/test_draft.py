"""The draft rise: an implement entering the soil after breakaway (vehicle_draft_rise_*)."""

import dataclasses

import numpy as np
import pytest
from plant_reference import reference_solve_ivp, staircase

from hmcvt_plant import ParameterError, Plant, default_params

#: A 20 kN pull rising by 6 kN between 0.5 m and 3.5 m (below the default 26.5 kN at the
#: end, so the open-loop staircase does not stall the engine).
RISE = {
    "drawbar_force": 20000.0,
    "draft_rise_force": 6000.0,
    "draft_rise_start": 0.5,
    "draft_rise_distance": 3.0,
}


def with_draft(p, pedal=0.5, **vehicle):
    """Return ``p`` at ``pedal``'s no-load speed with the vehicle fields changed."""
    return dataclasses.replace(
        p,
        vehicle=dataclasses.replace(p.vehicle, **vehicle),
        initial=dataclasses.replace(p.initial, pedal=pedal),
    )


def test_draft_rise_matches_solve_ivp(params, simulate):
    """The plant with a rising draft follows a tight solve_ivp of its ODE (1e-4)."""
    p = with_draft(params, **RISE)
    ref = reference_solve_ivp(p, 0.5, 30.0, 0.05)
    rec = simulate(p, lambda t: 0.5, staircase, 30.0, 0.05)
    got = np.c_[rec["engine_speed"], rec["output_speed"]]
    err = np.max(np.abs(got - ref), axis=0) / np.max(np.abs(ref), axis=0)
    assert np.all(err < 1e-4), err


def test_draft_rise_acts_after_the_start_distance(params, simulate):
    """drawbar_pull: the drawbar force until s_0, the full rise past s_0 + L; it slows."""
    plain = simulate(
        with_draft(params, drawbar_force=20000.0), lambda t: 0.5, staircase, 30.0, 0.05
    )
    drawn = simulate(with_draft(params, **RISE), lambda t: 0.5, staircase, 30.0, 0.05)
    travelled = np.cumsum(drawn["vehicle_speed"]) * 0.05  # rectangle rule: a bound
    before = travelled < RISE["draft_rise_start"] - 0.1
    past = travelled > RISE["draft_rise_start"] + RISE["draft_rise_distance"] + 0.1
    assert before.any() and past.any()
    np.testing.assert_array_equal(drawn["drawbar_pull"][before], 20000.0)
    np.testing.assert_array_equal(drawn["drawbar_pull"][past], 20000.0 + RISE["draft_rise_force"])
    np.testing.assert_array_equal(plain["drawbar_pull"], 20000.0)
    assert drawn["vehicle_speed"][-1] < plain["vehicle_speed"][-1] - 0.01


def test_draft_rise_keeps_the_energy_balance(params, simulate, energy_terms):
    p = with_draft(params, **RISE)
    r = simulate(p, lambda t: 0.5, lambda t: min(1.0, t / 10.6), 13.0, 0.01)
    supplied, terms = energy_terms(p, r)
    assert abs(sum(terms.values()) - supplied) < 0.01 * supplied


def test_no_draft_rise_leaves_the_plant_bit_for_bit(params, simulate):
    """A rise that starts beyond the run's travel changes no output bit."""
    far = with_draft(params, draft_rise_force=6000.0, draft_rise_start=1.0e6)
    a = simulate(with_draft(params), lambda t: 0.5, staircase, 12.0, 0.05)
    b = simulate(far, lambda t: 0.5, staircase, 12.0, 0.05)
    for name in ("engine_speed", "output_speed", "vehicle_jerk", "pressure_difference"):
        np.testing.assert_array_equal(a[name], b[name])


def test_identified_model_refuses_a_draft_rise():
    p = with_draft(default_params(), draft_rise_force=100.0)
    with pytest.raises(ParameterError, match=r"vehicle_draft_rise_force must be 0.*100\.0"):
        Plant(p, model="identified")


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [("draft_rise_force", -1.0, r"\[0, inf\)"), ("draft_rise_distance", 0.0, r"\(0, inf\)")],
)
def test_draft_rise_parameters_are_checked(field, value, allowed):
    with pytest.raises(ParameterError, match=f"{field}.*{allowed}"):
        with_draft(default_params(), **{field: value})
