"""The HM0 -> HM1 shift of fuzzy_ctrl.shift, through StartController's public API."""

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest
from fmpy.util import read_csv

from fuzzy_ctrl import (
    PAPER_CALIBRATION,
    ControllerError,
    ParameterError,
    ShiftParams,
    ShiftPhase,
    StartController,
    paper_calibration,
    params_from_flat,
    ramp_rate,
)
from fuzzy_ctrl.shift import UNWIRED_NOTICE

N_SET = 1640 * math.pi / 30  # governor set point at 50 % pedal [rad/s]
P = paper_calibration()
T = P.control.sample_period
DATA = Path(__file__).resolve().parent / "data"


class Drive:
    """Steps a controller one period at a time; the engine at a chosen fraction of n_t."""

    def __init__(self, c, pedal=0.5):
        self.c, self.pedal, self.k = c, pedal, 0
        self.n_t = None
        self.rows = []

    def step(self, slip=None, engine=1.0, pedal=None):
        """One sample; engine speed = `engine` x the last target speed (n_t at first)."""
        pedal = self.pedal if pedal is None else pedal
        n_t = self.c.outputs()["engine_speed_reference"] or N_SET * (1 - 0.105 * 0.55)
        u = {
            "pedal": pedal,
            "engine_speed": engine * n_t,
            "engine_speed_target": N_SET,
            "speed_ratio": 0.25,
        }
        if slip is not None:
            u["c1_slip_speed"] = slip
        period = self.c.sample_time_s
        self.c.step(self.k * period, period, u)
        self.k += 1
        self.rows.append(self.c.outputs())
        return self.rows[-1]

    def until(self, phase, slip=50.0, limit=2000):
        """Step until ``shift_phase`` is `phase`; return the number of samples taken."""
        for n in range(1, limit + 1):
            if self.step(slip)["shift_phase"] == phase:
                return n
        raise AssertionError(f"phase {phase} not reached in {limit} samples")


def _controller(**shift):
    p = paper_calibration()
    return StartController(dataclasses.replace(p, shift=dataclasses.replace(p.shift, **shift)))


def test_shift_phases_and_pressures_at_every_sample():
    """Defaults at T = 60 ms: pulse ceil(0.05/T) = 1, fill 2, torque 5, inertia ramp 5."""
    d = Drive(StartController(P))
    d.until(ShiftPhase.FILL)
    s0 = len(d.rows) - 1
    for _ in range(14):
        d.step(slip=50.0)
    d.step(slip=0.5)  # within shift_sync_slip_speed = 1 rad/s
    d.step(slip=0.0)
    rows = d.rows[s0:]
    phases = [r["shift_phase"] for r in rows]
    assert phases == [1, 1] + [2] * 5 + [3] * 8 + [4, 4]
    # hand-computed: c0 2 MPa (N - j)/N; c1 kiss + (1.4 - 0.25) MPa j/N; then 1.4 + 0.6 i/5
    c0 = [2e6, 2e6, 1.6e6, 1.2e6, 0.8e6, 0.4e6, 0.0] + [0.0] * 10
    c1 = [1e6, 2.5e5, 4.8e5, 7.1e5, 9.4e5, 1.17e6, 1.4e6]
    c1 += [1.52e6, 1.64e6, 1.76e6, 1.88e6, 2e6, 2e6, 2e6, 2e6, 2e6, 2e6]
    assert [r["c0_pressure_cmd"] for r in rows] == pytest.approx(c0, rel=1e-12, abs=1e-6)
    assert [r["c1_pressure_cmd"] for r in rows] == pytest.approx(c1, rel=1e-12)
    assert [r["c1_engage"] for r in rows] == [True] * 17
    assert [r["c0_release"] for r in rows] == [False, False] + [True] * 15
    before = d.rows[s0 - 1]
    assert (before["c0_pressure_cmd"], before["c1_pressure_cmd"]) == (2e6, 0.0)
    assert not before["start_complete"] and rows[0]["start_complete"]


def test_shift_sample_counts_round_up_at_another_period():
    """T = 50 ms: pulse ceil(0.07/T) = 2, fill ceil(0.16/T) = 4, torque 0.2 s = 4, step."""
    p = paper_calibration()
    p = dataclasses.replace(
        p,
        control=dataclasses.replace(p.control, sample_period=0.05),
        shift=dataclasses.replace(
            p.shift, fill_pulse_time=0.07, fill_time=0.16, overlap=0.2, inertia_ramp_time=0.0
        ),
    )
    c = StartController(p)
    d = Drive(c)
    d.until(ShiftPhase.FILL)
    s0 = len(d.rows) - 1
    for _ in range(9):
        d.step(slip=50.0)
    rows = d.rows[s0:]
    assert [r["shift_phase"] for r in rows] == [1] * 4 + [2] * 4 + [3] * 2
    assert [r["c1_pressure_cmd"] for r in rows[:4]] == [1e6, 1e6, 2.5e5, 2.5e5]
    assert [r["c0_pressure_cmd"] for r in rows[4:8]] == pytest.approx([1.5e6, 1e6, 5e5, 0.0])
    assert [r["c1_pressure_cmd"] for r in rows[8:]] == [2e6, 2e6]  # the step to apply


def test_shift_unwired_never_enters_hm1():
    d = Drive(StartController(P))
    d.until(ShiftPhase.INERTIA, slip=None)
    for _ in range(500):
        out = d.step(slip=None)
    assert out["shift_phase"] == ShiftPhase.INERTIA and out["sigma_cmd"] == 1.0
    assert (out["c0_pressure_cmd"], out["c1_pressure_cmd"]) == (0.0, 2e6)


def _replay(slip=None):
    """The stored reference inputs of main cfb7f8e (before the shift), as fmpy steps them."""
    inp = read_csv(DATA / "hm0_controller_in.csv")
    ref = read_csv(DATA / "hm0_controller_out.csv")
    c, t, rows = StartController(P), ref["time"], []
    for i in range(len(t) - 1):
        u = {n: float(np.interp(t[i], inp["time"], inp[n])) for n in inp.dtype.names[1:]}
        if slip is not None:
            u["c1_slip_speed"] = slip(t[i])
        c.step(t[i], t[i + 1] - t[i], u)
        rows.append(c.outputs())
    return ref[1:], rows


def test_shift_unwired_equals_the_controller_before_the_shift():
    """Every old output of today's controller (stored reference of main) sample for sample.

    rtol 1e-12 on the floats: fmpy interpolated the stored run's inputs, np.interp here,
    with last-bit differences (main's own controller replays the same way, 4e-14 at most);
    the flags must be equal.
    """
    ref, rows = _replay()
    for name in ref.dtype.names[1:]:
        got = np.array([float(r[name]) for r in rows])
        if name in ("start_complete", "c0_release", "c1_engage", "protection_active"):
            np.testing.assert_array_equal(got, ref[name], err_msg=name)
        else:
            np.testing.assert_allclose(got, ref[name], rtol=1e-12, atol=1e-12, err_msg=name)
    phases = [r["shift_phase"] for r in rows]
    assert sorted(set(phases)) == [0, 1, 2, 3]  # the shift runs: only the clutch commands


def test_shift_slip_changes_nothing_before_hm1():
    """Wired slip (the FMU reference profile) and unwired: bit-identical until HM1."""
    _, unwired = _replay()
    _, wired = _replay(lambda t: float(np.interp(t, (0.0, 9.3, 9.6), (25.0, 25.0, 0.0))))
    first = next(k for k, r in enumerate(wired) if r["shift_phase"] == ShiftPhase.HM1)
    assert wired[:first] == unwired[:first]
    assert wired[-1]["sigma_cmd"] < 1.0 < unwired[-1]["sigma_cmd"] + 1e-15  # HM1 law acts


def _in_hm1(c):
    d = Drive(c)
    d.until(ShiftPhase.INERTIA)
    d.until(ShiftPhase.HM1, slip=0.0)
    return d


@pytest.mark.parametrize("strategy", ["fuzzy", "ramp", "pi"])
def test_shift_hm1_reverses_the_increment_of_each_strategy(strategy):
    """E = 0, pedal 0.5 (I = 4): fuzzy -0.001 U(4, 0) = -0.005; ramp and PI -T r(0.5)."""
    c = StartController(params_from_flat({**PAPER_CALIBRATION, "control_strategy": strategy}))
    d = _in_hm1(c)
    assert d.rows[-1]["sigma_cmd"] == 1.0
    expected = 0.001 * 5.0 if strategy == "fuzzy" else T * ramp_rate(0.5, P.ramp)
    for k in range(1, 4):
        out = d.step(slip=0.0)
        assert out["sigma_cmd"] == pytest.approx(1.0 - k * expected, rel=1e-12)
        assert out["sigma_rate"] == pytest.approx(-expected / T, rel=1e-9)
    for _ in range(800):  # on through 0 to the HM1 end, -1
        out = d.step(slip=0.0)
    assert out["sigma_cmd"] == -1.0 and out["shift_phase"] == ShiftPhase.HM1


def test_shift_hm1_pi_reverses_its_correction():
    """Engine 2 % above n_t in HM1: -T r (1 + K_p (dev + reset z)), z the state's integral."""
    c = StartController(params_from_flat({**PAPER_CALIBRATION, "control_strategy": "pi"}))
    d = _in_hm1(c)
    z, sigma = c.get_state()["pi_integral"], c.outputs()["sigma_cmd"]
    out = d.step(slip=0.0, engine=1.02)
    dev = 0.02  # (n_e - n_t) / n_t, n_t unchanged at a steady pedal
    z_new = z + T * dev
    rate = ramp_rate(0.5, P.ramp) * (1 + 2.5 * (dev + 0.11 * z_new))
    assert out["sigma_cmd"] == pytest.approx(sigma - T * rate, rel=1e-12)


def test_shift_hm1_back_off_lowers_the_ratio_and_downshifts():
    """In HM1 the back-off raises sigma_cmd (towards +1, the lowest ratio) and downshifts."""
    d = _in_hm1(StartController(P))
    for _ in range(20):
        d.step(slip=0.0)
    sigma = d.rows[-1]["sigma_cmd"]
    out = d.step(slip=0.0, engine=0.55)  # relative deviation -0.45: back-off
    assert out["protection_active"]
    assert out["sigma_cmd"] == pytest.approx(sigma + 0.1 * T, rel=1e-12)
    assert out["shift_phase"] == ShiftPhase.ABORTED
    assert (out["c0_pressure_cmd"], out["c1_pressure_cmd"]) == (P.shift.apply_pressure, 0.0)
    after = d.step(slip=0.0, engine=0.55)  # HM0 control again: the back-off lowers sigma
    assert after["sigma_cmd"] == pytest.approx(out["sigma_cmd"] - 0.1 * T, rel=1e-12)


def test_shift_hm1_lugging_engine_holds_the_ratio():
    """Engine 5 % below n_t (no protection): the law's ratio increase is dropped in HM1."""
    d = _in_hm1(StartController(P))
    sigma = d.rows[-1]["sigma_cmd"]
    for _ in range(5):
        out = d.step(slip=0.0, engine=0.95)
        assert not out["protection_active"] and out["sigma_cmd"] == sigma
    assert d.step(slip=0.0, engine=1.02)["sigma_cmd"] < sigma  # above n_t: the ratio rises


def test_shift_hm1_released_pedal_lowers_the_ratio():
    d = _in_hm1(StartController(P))
    for _ in range(10):
        d.step(slip=0.0)
    sigma = d.rows[-1]["sigma_cmd"]
    out = d.step(slip=0.0, pedal=0.0)
    assert out["sigma_cmd"] == pytest.approx(min(1.0, sigma + 0.5 * T), rel=1e-12)


def _frozen_rows(mode, engine, phase):
    """Enter `phase`, then lug the engine for 4 samples; return (rows before, rows lugging)."""
    c = _controller(protection=mode)
    d = Drive(c)
    d.until(ShiftPhase.FILL)
    if phase != ShiftPhase.FILL:
        d.until(phase)
    d.step()
    before = d.rows[-1]
    return d, before, [d.step(engine=engine) for _ in range(4)]


@pytest.mark.parametrize("phase", [ShiftPhase.TORQUE, ShiftPhase.INERTIA])
@pytest.mark.parametrize("mode", ["hold", "abort"])
def test_shift_protection_hold_freezes_the_phase_and_pressures(mode, phase):
    d, before, lugging = _frozen_rows(mode, 0.65, phase)  # deviation -0.35: hold
    for row in lugging:
        assert row["protection_active"]
        for key in ("shift_phase", "c0_pressure_cmd", "c1_pressure_cmd"):
            assert row[key] == before[key]
    for _ in range(2):
        d.step()  # recovered: the ramp goes on
    assert d.rows[-1]["c1_pressure_cmd"] > before["c1_pressure_cmd"]


def test_shift_protection_abort_at_back_off_then_a_new_fill():
    d, before, lugging = _frozen_rows("abort", 0.55, ShiftPhase.TORQUE)  # -0.45: back-off
    assert before["shift_phase"] == ShiftPhase.TORQUE
    for row in lugging:
        assert row["shift_phase"] == ShiftPhase.ABORTED
        assert (row["c0_pressure_cmd"], row["c1_pressure_cmd"]) == (2e6, 0.0)
        assert row["c0_release"] and row["c1_engage"] and row["start_complete"]  # latched
    assert lugging[-1]["sigma_cmd"] == pytest.approx(1.0 - 4 * 0.1 * T)  # back-off, as in HM0
    n = d.until(ShiftPhase.FILL)  # sigma back to 1, settled 0.3 s: the shift again
    assert d.rows[-1]["c1_pressure_cmd"] == 1e6 and 6 <= n < 60


def test_shift_protection_hold_mode_freezes_at_back_off():
    _, before, lugging = _frozen_rows("hold", 0.55, ShiftPhase.TORQUE)
    assert {r["shift_phase"] for r in lugging} == {ShiftPhase.TORQUE}
    assert {r["c0_pressure_cmd"] for r in lugging} == {before["c0_pressure_cmd"]}


def test_shift_protection_at_the_fill_end_waits_at_kiss_pressure():
    c = StartController(P)
    d = Drive(c)
    d.until(ShiftPhase.FILL)
    lugging = [d.step(engine=0.65) for _ in range(4)]  # hold from the pulse's second sample
    assert [r["shift_phase"] for r in lugging] == [1, 1, 1, 1]
    assert [r["c1_pressure_cmd"] for r in lugging] == [2.5e5] * 4
    assert not any(r["c0_release"] for r in lugging)
    d.step(engine=0.8)  # still held: the release threshold is -0.25
    assert d.step()["shift_phase"] == ShiftPhase.TORQUE


def test_shift_sync_is_seen_while_frozen():
    d, _, lugging = _frozen_rows("abort", 0.65, ShiftPhase.INERTIA)
    assert lugging[-1]["shift_phase"] == ShiftPhase.INERTIA
    assert d.step(slip=-0.9, engine=0.65)["shift_phase"] == ShiftPhase.HM1


def test_shift_pedal_release_during_the_shift_goes_on():
    d = Drive(StartController(P))
    d.until(ShiftPhase.TORQUE)
    rows = [d.step(pedal=0.0) for _ in range(6)]
    assert [r["shift_phase"] for r in rows] == [2, 2, 2, 2, 3, 3]
    assert {r["sigma_cmd"] for r in rows} == {1.0}


def test_shift_state_round_trip_mid_shift_is_bit_identical():
    d = Drive(StartController(P))
    d.until(ShiftPhase.TORQUE)
    d.step()
    other = StartController(P)
    other.set_state(pickle.loads(pickle.dumps(d.c.get_state())))
    e = Drive(other)
    e.k = d.k
    for k in range(30):
        slip = 50.0 if k < 10 else 0.0
        assert d.step(slip=slip) == e.step(slip=slip)
    assert d.rows[-1]["shift_phase"] == ShiftPhase.HM1
    assert d.c.get_state() == other.get_state()


@pytest.mark.parametrize(
    ("slip", "match"),
    [
        (math.nan, r"c1_slip_speed must be a finite number within \[-10000, 10000\] \[rad/s\]"),
        (math.inf, r"c1_slip_speed must be a finite number within .*, got inf"),
        (2e4, r"c1_slip_speed must be within \[-10000, 10000\] \[rad/s\], got 20000.0"),
    ],
)
def test_shift_rejects_bad_slip_speed(slip, match):
    with pytest.raises(ControllerError, match=match):
        Drive(StartController(P)).step(slip=slip)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"kiss_pressure": 2.5e6}, r"shift_kiss_pressure must be <= shift_fill_pressure"),
        ({"fill_pressure": 3e6}, r"shift_fill_pressure must be <= shift_apply_pressure"),
        ({"torque_pressure": 2e5}, r"shift_kiss_pressure must be <= shift_torque_pressure"),
        ({"torque_pressure": 2.1e6}, r"shift_torque_pressure must be <= shift_apply_pressure, "),
        ({"fill_pulse_time": 0.2}, r"shift_fill_pulse_time must be <= shift_fill_time, got 0.2"),
        ({"apply_pressure": 0.0}, r"shift_apply_pressure must be within \[100000, 1e\+07\]"),
        ({"protection": 2}, r"shift_protection must be one of 0 = hold, 1 = abort"),
    ],
)
def test_shift_rejects_bad_parameters(change, match):
    with pytest.raises(ParameterError, match=match):
        ShiftParams(**change)


def test_shift_kiss_above_apply_names_both_problems():
    with pytest.raises(ParameterError) as info:
        ShiftParams(kiss_pressure=2.5e6, fill_pressure=2.4e6, torque_pressure=2.5e6)
    text = str(info.value)
    assert (
        "shift_kiss_pressure must be <= shift_fill_pressure, got 2500000.0 > 2400000.0 Pa" in text
    )
    assert "shift_torque_pressure must be <= shift_apply_pressure" in text


def test_shift_slip_of_exactly_zero_throughout_is_taken_as_unwired():
    """A master that starts its connectors at 0.0 and leaves the slip unwired: never HM1."""
    c = StartController(P)
    d = Drive(c)
    d.until(ShiftPhase.INERTIA, slip=0.0)
    for _ in range(100):
        out = d.step(slip=0.0)
    assert out["shift_phase"] == ShiftPhase.INERTIA and out["sigma_cmd"] == 1.0
    assert c.drain_notices() == [UNWIRED_NOTICE] and c.drain_notices() == []


def test_shift_a_slip_seen_during_the_fill_then_zero_is_synchronised():
    c = StartController(P)
    d = Drive(c)
    d.until(ShiftPhase.FILL, slip=0.0)
    d.step(slip=3.0)  # the open c1 slips
    d.until(ShiftPhase.INERTIA, slip=0.0)
    assert d.step(slip=0.0)["shift_phase"] == ShiftPhase.HM1
    assert c.drain_notices() == []
