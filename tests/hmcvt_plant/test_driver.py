"""hmcvt_plant.driver: pedal profiles of the PedalSource FMU."""

import pytest

from hmcvt_plant.driver import (
    PROFILE_NAMES,
    PWL_MAX_POINTS,
    TIP_IN,
    TRACE,
    PedalParams,
    PedalProfile,
    default_pedal_params,
    pedal_params_from_flat,
    pedal_params_to_flat,
    profile_parameters,
)
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.trace import PedalTrace


def values(profile, times):
    """The profile's opening at each of ``times`` [s]."""
    return [profile.value(t) for t in times]


def test_pedal_profile_step_switches_at_step_time():
    profile = PedalProfile(PedalParams(profile=0, initial_opening=0.1, step_time=2.0))
    assert values(profile, [1.999, 2.0, 5.0]) == [0.1, 0.6, 0.6]


def test_pedal_profile_ramp_is_linear_between_start_and_end():
    profile = PedalProfile(PedalParams(profile=1, ramp_start_time=1.0, ramp_rise_time=2.0))
    assert values(profile, [0.0, 1.0, 2.0, 3.0, 9.0]) == pytest.approx([0, 0, 0.3, 0.6, 0.6])


def test_pedal_profile_ramp_without_rise_time_is_a_step():
    profile = PedalProfile(PedalParams(profile=1, ramp_rise_time=0.0, ramp_opening=0.4))
    assert values(profile, [0.99, 1.0]) == [0.0, 0.4]


def test_pedal_profile_table_interpolates_and_holds_the_ends():
    p = PedalParams(profile=2, pwl_points=3)
    profile = PedalProfile(p)
    assert values(profile, [-1.0, 2.0, 3.0, 50.0]) == pytest.approx([0.0, 0.25, 0.5, 0.5])


def test_pedal_profile_tip_in_presses_holds_and_partly_releases():
    p = PedalParams(
        profile=TIP_IN,
        initial_opening=0.1,
        tipin_opening=0.9,
        tipin_start_time=1.0,
        tipin_rise_time=0.4,
        tipin_hold_time=2.0,
        tipin_release_opening=0.3,
        tipin_release_time=1.0,
    )
    t = [0.0, 1.0, 1.1, 1.4, 3.0, 3.4, 3.9, 4.4, 20.0]
    # press 0.1 -> 0.9 over 1.0..1.4 s, hold to 3.4 s, release to 0.3 over 3.4..4.4 s
    expected = [0.1, 0.1, 0.3, 0.9, 0.9, 0.9, 0.6, 0.3, 0.3]
    assert values(PedalProfile(p), t) == pytest.approx(expected)


def test_pedal_profile_tip_in_with_zero_durations_steps():
    p = PedalParams(profile=TIP_IN, tipin_rise_time=0.0, tipin_release_time=0.0)
    # defaults: press to 0.8 at 1 s, held 2 s, released to 0.5 at 3 s
    assert values(PedalProfile(p), [0.999, 1.0, 2.999, 3.0]) == [0.0, 0.8, 0.8, 0.5]


def test_pedal_profile_steps_to_the_end_of_the_step():
    profile = PedalProfile(default_pedal_params(), start_time_s=1.5)
    assert profile.outputs() == {"pedal": pytest.approx(0.15)}
    profile.step(1.5, 0.5, {})
    state = profile.get_state()
    assert profile.outputs()["pedal"] == pytest.approx(0.3)
    profile.step(2.0, 1.0)
    profile.set_state(state)
    assert profile.outputs()["pedal"] == pytest.approx(0.3)
    profile.reset()
    assert profile.get_state() == {"time_s": 1.5}


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"profile": 5}, r"profile must be one of 0 = step, .*, 4 = trace; got 5"),
        ({"tipin_hold_time": -0.1}, r"tipin_hold_time must be within \[0, inf\)"),
        ({"tipin_release_opening": 0.8}, "tipin_release_opening must be below tipin_opening"),
        ({"step_opening": 1.2}, r"step_opening must be within \[0, 1\]"),
        ({"ramp_rise_time": -1.0}, r"ramp_rise_time must be within \[0, inf\)"),
        ({"ramp_start_time": float("nan")}, "ramp_start_time"),
        ({"pwl_points": 9}, r"pwl_points must be within \[2, 8\]"),
        ({"pwl_time": (0.0, 2.0, 1.0, 3.0, 4.0, 5.0, 6.0, 7.0)}, "pwl_time_3 must be >"),
        ({"pwl_opening": (0.0,) * 3}, "pwl_opening must have 8 entries"),
        ({"profile": 1.5}, "profile must be one of .*; got 1.5"),
    ],
)
def test_pedal_params_reject_bad_values(changes, match):
    with pytest.raises(ParameterError, match=match):
        PedalParams(**changes)


def test_pedal_params_flat_round_trip():
    p = PedalParams(profile=2, pwl_points=4, ramp_opening=0.3)
    flat = pedal_params_to_flat(p)
    assert len([k for k in flat if k.startswith("pwl_time_")]) == PWL_MAX_POINTS
    assert pedal_params_from_flat(flat) == p


def test_pedal_params_from_flat_names_missing_and_unknown():
    flat = pedal_params_to_flat(default_pedal_params())
    del flat["step_time"]
    flat["step_tim"] = 1.0
    with pytest.raises(ParameterError, match=r"missing \['step_time'\], unknown \['step_tim'\]"):
        pedal_params_from_flat(flat)


def test_pedal_profile_rejects_inputs_and_bad_times():
    profile = PedalProfile(default_pedal_params())
    with pytest.raises(ParameterError, match="no inputs"):
        profile.step(0.0, 0.1, {"pedal": 0.5})
    with pytest.raises(ParameterError, match="h_s must be within"):
        profile.step(0.0, -0.1)
    with pytest.raises(ParameterError, match="params must be PedalParams"):
        PedalProfile({"profile": 1})
    assert type(profile.value(0.5)) is float


def _changed(params: PedalParams, name: str) -> PedalParams:
    """`params` with field `name` moved a little, still valid."""
    from dataclasses import replace

    value = getattr(params, name)
    if name == "pwl_points":
        return replace(params, pwl_points=value + 1)
    step = 0.05 if name.endswith("opening") else 0.25
    if isinstance(value, tuple):
        return replace(params, **{name: tuple(v + step for v in value)})
    return replace(params, **{name: value + step})


@pytest.mark.parametrize("code", sorted(PROFILE_NAMES))
def test_profile_parameters_are_exactly_those_that_shape_the_profile(code):
    from dataclasses import fields

    params = PedalParams(profile=code)
    trace = PedalTrace((0.5, 2.0, 5.0), (0.1, 0.7, 0.3)) if code == TRACE else None
    listed = profile_parameters(params)
    times = [k * 0.01 for k in range(1500)]
    shape = values(PedalProfile(params, trace=trace), times)
    for f in fields(PedalParams):
        if f.name == "profile":
            continue
        moved = values(PedalProfile(_changed(params, f.name), trace=trace), times) != shape
        assert moved == (f.name in listed), f"{PROFILE_NAMES[code]}: {f.name}"
    table = profile_parameters(PedalParams(profile=2, pwl_points=3))
    assert table["pwl_time"] == [0.0, 1.0, 3.0] and table["pwl_opening"] == [0.0, 0.0, 0.5]
