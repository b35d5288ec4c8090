import math
import pickle

import pytest

from fuzzy_ctrl import (
    ControllerError,
    StartController,
    default_controller_params,
    params_from_flat,
)

N_T = 1640 * math.pi / 30  # 50 % pedal target [rad/s]


def inputs(pedal=0.5, n_e=N_T, n_t=N_T, ratio=0.0):
    return {"pedal": pedal, "engine_speed": n_e, "engine_speed_target": n_t, "speed_ratio": ratio}


def run(c, pedal, t_end, h=0.005, n_e=N_T, ratio_gain=0.25):
    """Drive with a lag-free plant stand-in: speed ratio = 0.25 * sigma_cmd."""
    t = 0.0
    while t < t_end - 1e-12 and not c.outputs()["c0_release"]:
        ratio = ratio_gain * c.outputs()["sigma_cmd"]
        c.step(t, h, inputs(pedal, n_e=n_e, ratio=ratio))
        t += h
    return t


@pytest.fixture
def ctrl():
    return StartController(default_controller_params())


def test_controller_outputs_names_and_initial_values(ctrl):
    out = ctrl.outputs()
    assert tuple(out) == StartController.ports.output_names
    assert out["sigma_cmd"] == 0.0 and not out["start_complete"]
    assert ctrl.sample_time_s == 0.055


def test_controller_first_sample_at_zero_uses_table(ctrl):
    ctrl.step(0.0, 0.001, inputs())
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(0.001 * ctrl.table.rows[4][5])
    assert ctrl.outputs()["sigma_rate"] == pytest.approx(0.001 * 5.0 / 0.055)
    assert ctrl.outputs()["intention"] == pytest.approx(4.0)


@pytest.mark.parametrize("h", [0.001, 0.005, 0.011, 0.055, 0.2, 1.1])
def test_controller_samples_independent_of_step_size(h):
    ref = StartController(default_controller_params())
    ref.step(0.0, 2.2, inputs())  # samples k = 0..39
    c = StartController(default_controller_params())
    t = 0.0
    for _ in range(round(2.2 / h)):
        c.step(t, h, inputs())
        t += h
    assert c.get_state()["next_sample"] == 40
    assert c.outputs() == ref.outputs()


def test_controller_small_step_holds_output_between_samples(ctrl):
    ctrl.step(0.0, 0.01, inputs())
    first = ctrl.outputs()["sigma_cmd"]
    ctrl.step(0.01, 0.04, inputs())
    assert ctrl.outputs()["sigma_cmd"] == first
    ctrl.step(0.05, 0.01, inputs())
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(2 * first)


def test_controller_state_round_trip_is_bit_identical(ctrl):
    run(ctrl, 0.5, 3.0)
    state = pickle.loads(pickle.dumps(ctrl.get_state()))
    other = StartController(default_controller_params())
    other.set_state(state)
    for k in range(200):
        t = 3.0 + 0.005 * k
        for c in (ctrl, other):
            c.step(t, 0.005, inputs(ratio=0.2))
    assert ctrl.get_state() == other.get_state()
    assert ctrl.outputs() == other.outputs()


def test_controller_reset_restores_initial_state(ctrl):
    fresh = ctrl.get_state()
    run(ctrl, 0.5, 1.0)
    ctrl.reset()
    assert ctrl.get_state() == fresh


@pytest.mark.parametrize(
    ("pedal", "low", "high"), [(0.25, 21.0, 23.5), (0.5, 10.5, 12.0), (0.75, 6.8, 7.8)]
)
def test_controller_start_time_near_paper_with_10_percent_drop(pedal, low, high):
    # E = -1 (engine 10 % below target) all along: rows 1 / 4 / 7 of the table.
    c = StartController(default_controller_params())
    t = run(c, pedal, 40.0, n_e=0.9 * N_T)
    out = c.outputs()
    assert out["sigma_cmd"] == 1.0 and out["start_complete"] and out["c1_engage"]
    assert low < t < high


def test_controller_c0_release_follows_c1_engage_by_overlap(ctrl):
    samples = []
    t = 0.0
    while not ctrl.outputs()["c0_release"]:
        ctrl.step(t, 0.055, inputs(pedal=0.75, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        samples.append((ctrl.outputs()["c1_engage"], ctrl.outputs()["c0_release"]))
        t += 0.055
    first_engage = next(k for k, (c1, _) in enumerate(samples) if c1)
    assert len(samples) - 1 - first_engage == 2  # ceil(0.1 / 0.055)


def test_controller_start_waits_for_settled_speed_ratio(ctrl):
    t = 0.0
    while ctrl.outputs()["sigma_cmd"] < 1.0:
        ctrl.step(t, 0.055, inputs(pedal=0.75, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        t += 0.055
    for k in range(20):  # ratio still oscillating by 10 %
        ctrl.step(t, 0.055, inputs(pedal=0.75, ratio=0.25 * (1.0 + 0.1 * (-1) ** k)))
        t += 0.055
    assert not ctrl.outputs()["start_complete"]
    for _ in range(7):
        ctrl.step(t, 0.055, inputs(pedal=0.75, ratio=0.25))
        t += 0.055
    assert ctrl.outputs()["start_complete"]


def test_controller_start_waits_for_settled_engine(ctrl):
    """A lugging engine (falling 1 % per sample) blocks the shift; a steady one allows it."""
    t, n_e = 0.0, 0.95 * N_T
    while ctrl.outputs()["sigma_cmd"] < 1.0:
        ctrl.step(t, 0.055, inputs(pedal=0.75, n_e=n_e, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        t += 0.055
    for _ in range(20):
        n_e *= 0.99  # 5.5 % over the 0.3 s window, ratio perfectly settled
        ctrl.step(t, 0.055, inputs(pedal=0.75, n_e=n_e, ratio=0.25))
        t += 0.055
    assert not ctrl.outputs()["start_complete"] and not ctrl.outputs()["protection_active"]
    for _ in range(7):
        ctrl.step(t, 0.055, inputs(pedal=0.75, n_e=n_e, ratio=0.25))
        t += 0.055
    assert ctrl.outputs()["start_complete"]


def test_controller_protection_stays_active_after_the_shift(ctrl):
    t = run(ctrl, 0.75, 12.0)
    assert ctrl.outputs()["c0_release"] and ctrl.outputs()["sigma_cmd"] == 1.0
    ctrl.step(t, 0.055, inputs(pedal=0.0))  # pedal released after the shift: ignored
    assert ctrl.outputs()["sigma_cmd"] == 1.0
    ctrl.step(t + 0.055, 0.055, inputs(pedal=0.75, n_e=0.55 * N_T, ratio=0.25))  # lugging
    assert ctrl.outputs()["protection_active"]
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(1.0 - 0.1 * 0.055)
    assert ctrl.outputs()["start_complete"] and ctrl.outputs()["c0_release"]  # flags latch
    ctrl.step(t + 0.11, 1.1, inputs(pedal=0.75, ratio=0.25))  # recovered: back to 1
    assert ctrl.outputs()["sigma_cmd"] == 1.0 and not ctrl.outputs()["protection_active"]


def test_controller_no_start_while_vehicle_stands(ctrl):
    run(ctrl, 0.75, 12.0, ratio_gain=0.0)
    assert ctrl.outputs()["sigma_cmd"] == 1.0 and not ctrl.outputs()["start_complete"]


def test_controller_slows_ramp_when_engine_drops(ctrl):
    ctrl.step(0.0, 0.055, inputs(n_e=0.85 * N_T))
    low = ctrl.outputs()["sigma_rate"]
    ctrl.reset()
    ctrl.step(0.0, 0.055, inputs(n_e=1.05 * N_T))
    assert ctrl.outputs()["sigma_rate"] > low > 0.0


def test_controller_protection_holds_then_backs_off_with_hysteresis(ctrl):
    run(ctrl, 0.5, 2.0)
    sigma = ctrl.outputs()["sigma_cmd"]
    ctrl.step(2.2, 0.055, inputs(n_e=0.65 * N_T))  # dev -0.35: hold
    assert ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_cmd"] == sigma
    ctrl.step(2.255, 0.055, inputs(n_e=0.55 * N_T))  # dev -0.45: back off
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(sigma - 0.1 * 0.055)
    ctrl.step(2.31, 0.055, inputs(n_e=0.72 * N_T))  # -0.28: still holding (hysteresis)
    assert ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_rate"] == 0.0
    ctrl.step(2.365, 0.055, inputs(n_e=0.8 * N_T))  # -0.2: released
    assert not ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_rate"] > 0.0


def test_controller_pedal_release_ramps_sigma_down_and_resumes(ctrl):
    run(ctrl, 0.5, 3.0)
    sigma = ctrl.outputs()["sigma_cmd"]
    ctrl.step(3.025, 0.55, inputs(pedal=0.0))  # 10 samples
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(sigma - 10 * 0.5 * 0.055)
    assert ctrl.outputs()["sigma_rate"] == pytest.approx(-0.5)
    ctrl.step(3.575, 0.055, inputs(pedal=0.5))
    assert ctrl.outputs()["sigma_rate"] > 0.0


def test_controller_pedal_released_from_start_keeps_sigma_zero(ctrl):
    ctrl.step(0.0, 1.0, inputs(pedal=0.0))
    assert ctrl.outputs()["sigma_cmd"] == 0.0


def test_controller_fast_press_raises_intention():
    c = StartController(default_controller_params())
    c.step(0.0, 0.055, inputs(pedal=0.0))
    c.step(0.055, 0.055, inputs(pedal=0.5))
    assert c.outputs()["intention"] > 5.0
    c.step(0.11, 1.0, inputs(pedal=0.5))
    assert c.outputs()["intention"] == pytest.approx(4.0, abs=0.01)


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_controller_lookup_modes_agree_on_integer_points(mode):
    c = StartController(params_from_flat({"control_lookup_mode": mode}))
    c.step(0.0, 0.055, inputs(pedal=0.5, n_e=N_T * 1.2))  # I = 4, E = 2
    assert c.outputs()["sigma_cmd"] == pytest.approx(0.001 * c.table.rows[4][7])


def test_controller_deviation_is_clamped(ctrl):
    ctrl.step(0.0, 0.055, inputs(n_e=2.0 * N_T))
    assert ctrl.outputs()["speed_deviation"] == 5.0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"pedal": 1.2}, r"input pedal must be within \[0, 1\] \[1\], got 1.2"),
        ({"pedal": float("nan")}, r"input pedal must be a finite number \[1\], got nan"),
        ({"engine_speed": -1.0}, r"engine_speed must be within \[0, inf\) \[rad/s\], got -1.0"),
        (
            {"engine_speed": float("nan")},
            r"engine_speed must be a finite number \[rad/s\], got nan",
        ),
        ({"engine_speed_target": 0.0}, r"engine_speed_target must be > 0 rad/s"),
        ({"engine_speed_target": -1.0}, r"engine_speed_target must be within \[0, inf\)"),
        ({"speed_ratio": float("inf")}, r"speed_ratio must be a finite number \[1\], got inf"),
    ],
)
def test_controller_rejects_bad_inputs(ctrl, change, match):
    with pytest.raises(ControllerError, match=match):
        ctrl.step(0.0, 0.055, {**inputs(), **change})


def test_controller_rejects_bad_step_and_state(ctrl):
    with pytest.raises(ControllerError, match="controller input 'engine_speed' missing"):
        ctrl.step(0.0, 0.055, {"pedal": 0.5})
    with pytest.raises(ControllerError, match="step size must be finite and >= 0 s"):
        ctrl.step(0.0, -1.0, inputs())
    with pytest.raises(ControllerError, match="start time"):
        ctrl.step(float("nan"), 1.0, inputs())
    with pytest.raises(ControllerError, match="state lacks keys"):
        ctrl.set_state({"sigma_cmd": 0.5})
    with pytest.raises(ControllerError, match="ControllerParams"):
        StartController({})
