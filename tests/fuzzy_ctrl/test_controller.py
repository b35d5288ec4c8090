import functools
import math
import pickle

import numpy as np
import pytest

from fuzzy_ctrl import (
    PAPER_CALIBRATION,
    ControllerError,
    ParameterError,
    RampParams,
    StartController,
    paper_calibration,
    params_from_flat,
    ramp_rate,
    reference_speed,
)
from hmcvt_plant.driver import RAMP, PedalParams, PedalProfile

N_SET = 1640 * math.pi / 30  # governor set point at 50 % pedal [rad/s]
P = paper_calibration()
T = P.control.sample_period
BAND = P.reference.droop * N_SET  # the droop band: E = 10 (n_e - n_t) / BAND


@functools.cache
def n_t(pedal=0.5, p=P):
    """Target speed at a steady pedal (intention from the table, pedal rate 0)."""
    intention = StartController(p).intention_table.bilinear(pedal, 0.0)
    return reference_speed(N_SET, intention, p.reference)


def inputs(pedal=0.5, n_e=None, n_set=N_SET, ratio=0.0):
    n_e = n_t(pedal) if n_e is None else n_e
    return {"pedal": pedal, "engine_speed": n_e, "engine_speed_target": n_set, "speed_ratio": ratio}


def run(c, pedal, t_end, h=0.005, e=0.0, ratio_gain=0.25):
    """Drive with a lag-free plant stand-in: E held at ``e``, speed ratio = 0.25 sigma_cmd."""
    n_e = n_t(pedal, c.params) + e * BAND / 10.0
    t = 0.0
    while t < t_end - 1e-12 and not c.outputs()["c0_release"]:
        ratio = ratio_gain * c.outputs()["sigma_cmd"]
        c.step(t, h, inputs(pedal, n_e=n_e, ratio=ratio))
        t += h
    return t


@pytest.fixture
def ctrl():
    return StartController(paper_calibration())


def test_controller_outputs_names_and_initial_values(ctrl):
    out = ctrl.outputs()
    assert tuple(out) == StartController.ports.output_names
    assert out["sigma_cmd"] == 0.0 and not out["start_complete"]
    assert out["engine_speed_reference"] == 0.0
    assert ctrl.sample_time_s == 0.06


def test_controller_first_sample_at_zero_uses_table(ctrl):
    ctrl.step(0.0, 0.001, inputs())  # engine at the target speed: E = 0
    out = ctrl.outputs()
    assert out["intention"] == pytest.approx(4.0)
    assert out["speed_deviation"] == pytest.approx(0.0, abs=1e-12)
    assert out["sigma_cmd"] == pytest.approx(0.001 * 5.0)  # query table (I, E) = (4, 0)
    assert out["sigma_rate"] == pytest.approx(0.001 * 5.0 / T)


def test_controller_target_speed_and_deviation_on_the_droop_line(ctrl):
    """n_t = n_set (1 - droop f(I)), f(4) = 0.55; E = 10 (n_e - n_t) / (droop n_set)."""
    n_e = 0.93 * N_SET
    ctrl.step(0.0, T, inputs(n_e=n_e))
    out = ctrl.outputs()
    target = N_SET * (1.0 - 0.105 * 0.55)
    assert out["engine_speed_reference"] == pytest.approx(target, rel=1e-12)
    assert out["speed_deviation"] == pytest.approx(10 * (n_e - target) / (0.105 * N_SET))


def test_controller_deviation_takes_both_signs_around_the_target(ctrl):
    ctrl.step(0.0, T, inputs(n_e=N_SET))  # no-load engine: above n_t
    assert ctrl.outputs()["speed_deviation"] == 5.0  # 10 * 0.55 = 5.5, clamped
    ctrl.step(T, T, inputs(n_e=(1 - 0.105) * N_SET))  # full governor torque: below n_t
    assert ctrl.outputs()["speed_deviation"] == pytest.approx(-4.5)


@pytest.mark.parametrize("h", [0.001, 0.005, 0.012, 0.06, 0.2, 1.2])
def test_controller_samples_independent_of_step_size(h):
    ref = StartController(paper_calibration())
    ref.step(0.0, 2.4, inputs())  # samples k = 0..39
    c = StartController(paper_calibration())
    t = 0.0
    for _ in range(round(2.4 / h)):
        c.step(t, h, inputs())
        t += h
    assert c.get_state()["next_sample"] == 40
    assert c.outputs() == ref.outputs()


def test_controller_small_step_holds_output_between_samples(ctrl):
    ctrl.step(0.0, 0.01, inputs())
    first = ctrl.outputs()["sigma_cmd"]
    ctrl.step(0.01, 0.045, inputs())
    assert ctrl.outputs()["sigma_cmd"] == first
    ctrl.step(0.055, 0.01, inputs())
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(2 * first)


def test_controller_state_round_trip_is_bit_identical(ctrl):
    run(ctrl, 0.5, 3.0)
    state = pickle.loads(pickle.dumps(ctrl.get_state()))
    other = StartController(paper_calibration())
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


@pytest.mark.parametrize(("pedal", "u"), [(0.25, 2.500), (0.5, 5.000), (0.75, 7.637)])
def test_controller_time_base_is_per_period(pedal, u):
    """E held at -1: sigma_cmd rises by 0.001 U(I, -1) per period (query table rows 1/4/7)."""
    c = StartController(paper_calibration())
    t = run(c, pedal, 40.0, e=-1.0)
    out = c.outputs()
    assert out["sigma_cmd"] == 1.0 and out["start_complete"] and out["c1_engage"]
    full = math.ceil(1.0 / (0.001 * u)) * T  # first sample at sigma_cmd = 1
    assert full < t < full + 0.6  # settle window 0.3 s, fill 0.1 s, I within 0.01 of row


def test_controller_c0_release_follows_c1_engage_by_the_fill_time(ctrl):
    samples = []
    t = 0.0
    while not ctrl.outputs()["c0_release"]:
        ctrl.step(t, T, inputs(pedal=0.75, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        samples.append((ctrl.outputs()["c1_engage"], ctrl.outputs()["c0_release"]))
        t += T
    first_engage = next(k for k, (c1, _) in enumerate(samples) if c1)
    assert len(samples) - 1 - first_engage == 2  # shift_fill_time: ceil(0.1 / 0.06)


def test_controller_start_waits_for_settled_speed_ratio(ctrl):
    t = 0.0
    while ctrl.outputs()["sigma_cmd"] < 1.0:
        ctrl.step(t, T, inputs(pedal=0.75, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        t += T
    for k in range(20):  # ratio still oscillating by 10 %
        ctrl.step(t, T, inputs(pedal=0.75, ratio=0.25 * (1.0 + 0.1 * (-1) ** k)))
        t += T
    assert not ctrl.outputs()["start_complete"]
    for _ in range(6):  # 0.3 s window: 5 periods + 1 samples
        ctrl.step(t, T, inputs(pedal=0.75, ratio=0.25))
        t += T
    assert ctrl.outputs()["start_complete"]


def test_controller_start_waits_for_settled_engine(ctrl):
    """A lugging engine (falling 1 % per sample) blocks the shift; a steady one allows it."""
    t, n_e = 0.0, 0.95 * N_SET
    while ctrl.outputs()["sigma_cmd"] < 1.0:
        ctrl.step(t, T, inputs(pedal=0.75, n_e=n_e, ratio=0.25 * ctrl.outputs()["sigma_cmd"]))
        t += T
    for _ in range(15):
        n_e *= 0.99  # 5 % over the 0.3 s window, ratio perfectly settled
        ctrl.step(t, T, inputs(pedal=0.75, n_e=n_e, ratio=0.25))
        t += T
    assert not ctrl.outputs()["start_complete"] and not ctrl.outputs()["protection_active"]
    for _ in range(6):
        ctrl.step(t, T, inputs(pedal=0.75, n_e=n_e, ratio=0.25))
        t += T
    assert ctrl.outputs()["start_complete"]


def test_controller_protection_stays_active_after_the_shift(ctrl):
    t = run(ctrl, 0.75, 12.0)
    assert ctrl.outputs()["c0_release"] and ctrl.outputs()["sigma_cmd"] == 1.0
    ctrl.step(t, T, inputs(pedal=0.0))  # pedal released after the shift: ignored
    assert ctrl.outputs()["sigma_cmd"] == 1.0
    lugging = 0.55 * n_t(0.75)  # relative deviation -0.45: back-off
    ctrl.step(t + T, T, inputs(pedal=0.75, n_e=lugging, ratio=0.25))
    assert ctrl.outputs()["protection_active"]
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(1.0 - 0.1 * T)
    assert ctrl.outputs()["start_complete"] and ctrl.outputs()["c0_release"]  # flags latch
    ctrl.step(t + 2 * T, 1.2, inputs(pedal=0.75, ratio=0.25))  # recovered: back to 1
    assert ctrl.outputs()["sigma_cmd"] == 1.0 and not ctrl.outputs()["protection_active"]


def test_controller_no_start_while_vehicle_stands(ctrl):
    run(ctrl, 0.75, 12.0, ratio_gain=0.0)
    assert ctrl.outputs()["sigma_cmd"] == 1.0 and not ctrl.outputs()["start_complete"]


def test_controller_slows_ramp_when_engine_below_target(ctrl):
    ctrl.step(0.0, T, inputs(n_e=n_t() - 0.4 * BAND))  # E = -4
    low = ctrl.outputs()["sigma_rate"]
    ctrl.reset()
    ctrl.step(0.0, T, inputs(n_e=n_t() + 0.2 * BAND))  # E = +2
    high = ctrl.outputs()["sigma_rate"]
    assert high > 0.001 * 5.0 / T > low > 0.0  # both sides of U(4, 0) = 5
    assert high == pytest.approx(0.001 * 6.667 / T, rel=1e-3)  # query table (4, 2)
    assert low == pytest.approx(0.001 * 4.301 / T, rel=1e-3)  # query table (4, -4)


def test_controller_protection_holds_then_backs_off_with_hysteresis(ctrl):
    run(ctrl, 0.5, 2.0)
    sigma, target = ctrl.outputs()["sigma_cmd"], n_t()
    ctrl.step(2.4, T, inputs(n_e=0.65 * target))  # dev -0.35: hold
    assert ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_cmd"] == sigma
    ctrl.step(2.4 + T, T, inputs(n_e=0.55 * target))  # dev -0.45: back off
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(sigma - 0.1 * T)
    ctrl.step(2.4 + 2 * T, T, inputs(n_e=0.72 * target))  # -0.28: still holding (hysteresis)
    assert ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_rate"] == 0.0
    ctrl.step(2.4 + 3 * T, T, inputs(n_e=0.8 * target))  # -0.2: released
    assert not ctrl.outputs()["protection_active"] and ctrl.outputs()["sigma_rate"] > 0.0


def test_controller_pedal_release_ramps_sigma_down_and_resumes(ctrl):
    run(ctrl, 0.5, 3.0)
    sigma = ctrl.outputs()["sigma_cmd"]
    ctrl.step(3.03, 0.3, inputs(pedal=0.0))  # 5 samples
    assert ctrl.outputs()["sigma_cmd"] == pytest.approx(sigma - 5 * 0.5 * T)
    assert ctrl.outputs()["sigma_rate"] == pytest.approx(-0.5)
    ctrl.step(3.33, T, inputs(pedal=0.5))
    assert ctrl.outputs()["sigma_rate"] > 0.0


def test_controller_pedal_released_from_start_keeps_sigma_zero(ctrl):
    ctrl.step(0.0, 1.0, inputs(pedal=0.0))
    assert ctrl.outputs()["sigma_cmd"] == 0.0


def test_controller_fast_press_raises_intention():
    c = StartController(paper_calibration())
    c.step(0.0, T, inputs(pedal=0.0))
    c.step(T, T, inputs(pedal=0.5))
    assert c.outputs()["intention"] > 5.0
    c.step(2 * T, 1.2, inputs(pedal=0.5))
    assert c.outputs()["intention"] == pytest.approx(4.0, abs=0.01)


def _intentions(rise_time_s, t_end=4.0, h=0.005):
    """StartController driven by a pedal ramp 0 -> 0.5 from 0.5 s: (time, intention) per step."""
    pedal = PedalProfile(
        PedalParams(profile=RAMP, ramp_opening=0.5, ramp_start_time=0.5, ramp_rise_time=rise_time_s)
    )
    c = StartController(paper_calibration())
    out = []
    for k in range(round(t_end / h)):
        pedal.step(k * h, h)
        c.step(k * h, h, inputs(pedal=pedal.outputs()["pedal"], n_e=N_SET))
        out.append((k * h + h, c.outputs()["intention"]))
    return np.array(out).T


def test_controller_faster_press_to_the_same_opening_raises_early_intention():
    """The pedal-rate input of the intention FIS acts: 0.2 s press against a 2 s press.

    Early = from the start of the press to 0.5 s after its end; a steady 50 % pedal is I = 4.
    """
    peaks = {}
    for rise in (0.2, 2.0):
        t, intention = _intentions(rise)
        peaks[rise] = intention[(t > 0.5) & (t <= 0.5 + rise + 0.5)].max()
        assert intention[-1] == pytest.approx(4.0, abs=0.01)  # settled: steady 50 %
    assert peaks[0.2] > 5.5 and peaks[2.0] < 4.6  # measured 6.00 and 4.49
    assert peaks[0.2] > peaks[2.0] + 1.0


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_controller_lookup_modes_agree_on_integer_points(mode):
    c = StartController(params_from_flat({**PAPER_CALIBRATION, "control_lookup_mode": mode}))
    c.step(0.0, T, inputs(pedal=0.5, n_e=n_t() + 0.2 * BAND))  # I = 4, E = 2
    assert c.outputs()["sigma_cmd"] == pytest.approx(0.001 * c.table.rows[4][7])


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_controller_intention_lookup_modes_agree_on_grid_points(mode):
    c = StartController(params_from_flat({**PAPER_CALIBRATION, "intention_lookup_mode": mode}))
    c.step(0.0, T, inputs(pedal=0.62))
    assert c.outputs()["intention"] == pytest.approx(float(c.intention_fis.evaluate(0.62, 0.0)))


def test_controller_deviation_is_clamped(ctrl):
    ctrl.step(0.0, T, inputs(n_e=2.0 * N_SET))
    assert ctrl.outputs()["speed_deviation"] == 5.0


def test_ramp_rate_is_piecewise_linear_through_the_three_openings():
    p = RampParams(rate_pedal_25=0.05, rate_pedal_50=0.09, rate_pedal_75=0.15)
    assert [ramp_rate(x, p) for x in (0.25, 0.5, 0.75)] == pytest.approx([0.05, 0.09, 0.15])
    assert ramp_rate(0.375, p) == pytest.approx(0.07)
    assert ramp_rate(1.0, p) == pytest.approx(0.21)  # extended linearly
    assert ramp_rate(0.1, p) == pytest.approx(0.026)
    assert ramp_rate(0.0, RampParams(rate_pedal_25=0.01, rate_pedal_50=0.09)) == 0.0  # never < 0


@pytest.mark.parametrize("pedal", [0.25, 0.4, 0.75])
def test_ramp_strategy_is_open_loop(pedal):
    rates = []
    for n_e in (0.8, 0.9, 1.0):  # the engine speed does not matter (above the protection)
        c = StartController(params_from_flat({**PAPER_CALIBRATION, "control_strategy": "ramp"}))
        c.step(0.0, 10 * T, inputs(pedal=pedal, n_e=n_e * N_SET))
        rates.append(c.outputs()["sigma_rate"])
    assert rates == pytest.approx([ramp_rate(pedal, P.ramp)] * 3, rel=1e-12)


def test_ramp_strategy_is_clipped_to_the_common_rate_limits():
    c = StartController(
        params_from_flat({**PAPER_CALIBRATION, "control_strategy": 1, "ramp_rate_pedal_50": 50.0})
    )
    c.step(0.0, T, inputs())
    assert c.outputs()["sigma_rate"] == pytest.approx(c.rate_limits[1])
    assert c.rate_limits == pytest.approx((0.001 * 10 / 18 / T, 0.001 * 85 / 9 / T))  # 0.556, 9.444


def test_ramp_strategy_shares_the_stall_protection():
    c = StartController(params_from_flat({**PAPER_CALIBRATION, "control_strategy": 1}))
    c.step(0.0, 1.2, inputs())
    sigma = c.outputs()["sigma_cmd"]
    c.step(1.2, T, inputs(n_e=0.65 * n_t()))  # relative deviation -0.35: hold
    assert c.outputs()["protection_active"] and c.outputs()["sigma_cmd"] == sigma


def test_pi_strategy_law_and_integral():
    """rate = ramp (1 + K_p (dev + reset * integral dev dt)), dev = (n_e - n_t)/n_t."""
    p = params_from_flat(
        {
            **PAPER_CALIBRATION,
            "control_strategy": 2,
            "pi_proportional_gain": 4.0,
            "pi_reset_rate": 0.5,
        }
    )
    c = StartController(p)
    target, ff = n_t(p=p), ramp_rate(0.5, p.ramp)
    c.step(0.0, T, inputs(n_e=target))  # dev = 0: the feed-forward alone
    assert c.outputs()["sigma_rate"] == pytest.approx(ff)
    for k in (1, 2):
        c.step(k * T, T, inputs(n_e=0.95 * target))  # dev = -0.05
    z = -0.05 * 2 * T
    assert c.get_state()["pi_integral"] == pytest.approx(z)
    assert c.outputs()["sigma_rate"] == pytest.approx(ff * (1 + 4.0 * (-0.05 + 0.5 * z)))


def test_pi_strategy_freezes_the_integral_while_saturated():
    p = params_from_flat(
        {**PAPER_CALIBRATION, "control_strategy": "pi", "pi_proportional_gain": 50.0}
    )
    c = StartController(p)
    c.step(0.0, 5 * T, inputs(n_e=1.1 * n_t(p=p)))  # dev +0.1: rate far above the limit
    assert c.outputs()["sigma_rate"] == pytest.approx(c.rate_limits[1])
    assert c.get_state()["pi_integral"] == 0.0
    c.step(5 * T, 5 * T, inputs(n_e=0.8 * n_t(p=p)))  # dev -0.2: far below, clipped too
    assert c.outputs()["sigma_rate"] == pytest.approx(c.rate_limits[0])
    assert c.get_state()["pi_integral"] == 0.0


def test_pi_strategy_holds_the_integral_within_its_limit():
    """Anti-windup: z stays within +-pi_integral_limit; the law reads the held z."""
    p = params_from_flat({**PAPER_CALIBRATION, "control_strategy": "pi", "pi_integral_limit": 0.01})
    c = StartController(p)
    target, ff = n_t(p=p), ramp_rate(0.5, p.ramp)
    c.step(0.0, T, inputs(n_e=target))
    for k in range(1, 6):  # dev -0.05: z would reach -0.05 * 5 T = -0.015 s
        c.step(k * T, T, inputs(n_e=0.95 * target))
    assert c.get_state()["pi_integral"] == -0.01
    gain, reset = p.pi.proportional_gain, p.pi.reset_rate
    assert c.outputs()["sigma_rate"] == pytest.approx(ff * (1 + gain * (-0.05 + reset * -0.01)))
    with pytest.raises(ParameterError, match=r"pi_integral_limit must be within \(0, 1000"):
        params_from_flat({**PAPER_CALIBRATION, "pi_integral_limit": 0.0})


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"pedal": 1.2}, r"input pedal must be within \[0, 1\] \[1\], got 1.2"),
        (
            {"pedal": float("nan")},
            r"input pedal must be a finite number within \[0, 1\] \[1\], got nan",
        ),
        ({"engine_speed": -1.0}, r"engine_speed must be within \[0, inf\) \[rad/s\], got -1.0"),
        (
            {"engine_speed": float("nan")},
            r"engine_speed must be a finite number within \[0, inf\) \[rad/s\], got nan",
        ),
        ({"engine_speed_target": 0.0}, r"engine_speed_target must be > 0 rad/s"),
        ({"engine_speed_target": -1.0}, r"engine_speed_target must be within \[0, inf\)"),
        ({"speed_ratio": float("inf")}, r"speed_ratio must be a finite number \[1\], got inf"),
    ],
)
def test_controller_rejects_bad_inputs(ctrl, change, match):
    with pytest.raises(ControllerError, match=match):
        ctrl.step(0.0, T, {**inputs(), **change})


def test_controller_rejects_bad_step_and_state(ctrl):
    with pytest.raises(ControllerError, match="controller input 'engine_speed' missing"):
        ctrl.step(0.0, T, {"pedal": 0.5})
    with pytest.raises(ControllerError, match="step size must be finite and >= 0 s"):
        ctrl.step(0.0, -1.0, inputs())
    with pytest.raises(ControllerError, match="start time"):
        ctrl.step(float("nan"), 1.0, inputs())
    with pytest.raises(ControllerError, match="state lacks keys"):
        ctrl.set_state({"sigma_cmd": 0.5})
    with pytest.raises(ControllerError, match="ControllerParams"):
        StartController({})


def test_controller_holds_while_no_measurement_arrived_yet(ctrl):
    """A master that starts connectors at 0 (fmpy.ssp) gets a hold and one notice."""
    zeros = inputs(n_e=0.0, n_set=0.0)
    ctrl.step(0.0, T, zeros)
    ctrl.step(T, T, zeros)
    assert ctrl.outputs()["sigma_cmd"] == 0.0 and ctrl.outputs()["intention"] == 0.0
    (notice,) = ctrl.drain_notices()
    assert "no measurement yet at t = 0.0 s" in notice and ctrl.drain_notices() == []
    ctrl.step(2 * T, T, inputs())  # the first real sample
    assert ctrl.outputs()["sigma_cmd"] > 0.0
    with pytest.raises(ControllerError, match="engine_speed_target must be > 0 rad/s"):
        ctrl.step(3 * T, T, zeros)  # after a real sample zeros are refused again
    state = ctrl.get_state()
    assert state["measured"] and state["waited"]
