"""Robustness of the closed loop to a heavier start load (library level, no FMUs).

The study's loop (``library_loop``: PedalProfile -> StartController -> Plant, stepped like
the Gauss-Seidel master) with the drawbar pull raised by 10 % and 20 %, and a small part of
the fuzzy / ramp / PI comparison (docs/controller.md, "Robustness" and "Strategies compared").
"""

import functools
import math

import numpy as np
import pytest
from library_loop import held_pedal, plant_params, run

from cosim.study.settings import PAPER_PEDALS, StudySettings
from fuzzy_ctrl import ControllerParams, default_controller_params, params_from_flat, params_to_flat
from hmcvt_plant import PlantParams, engine
from hmcvt_plant.driveline import resistance_torque
from hmcvt_plant.hydraulics import pump_torque
from hmcvt_plant.linear import operating_point

LOAD_FACTORS = (1.1, 1.2)
"""Drawbar pull relative to the calibrated default (+10 %, +20 %)."""

RPM = 30.0 / math.pi

#: A legitimate way to switch the protection off: no relative deviation is below -1
#: (that would need a negative engine speed), so hold and back-off never trigger.
NO_PROTECTION = {
    "protection_hold_deviation": -1.0,
    "protection_release_deviation": -1.0,
    "protection_backoff_deviation": -1.0,
}


def controller_params(protection: bool = True, **changes) -> ControllerParams:
    """Default controller parameters, optionally without protection or with changes."""
    flat = params_to_flat(default_controller_params()) | changes
    return params_from_flat(flat | ({} if protection else NO_PROTECTION))


def hm0_end_engine_load_nm(p: PlantParams) -> float:
    """Engine torque needed to drive the moving vehicle at sigma = 1, viscous losses aside [N*m].

    The Coulomb load fixes dp = T_R / ((1 - C_f) q_m) once moving; the engine then carries
    the pump torque at sigma = 1 (through i4) plus its accessories.
    """
    h = p.hydraulic
    dp = resistance_torque(p.driveline, p.vehicle) / (
        (1.0 - h.motor_torque_loss) * h.motor_displacement
    )
    return pump_torque(1.0, dp, h) / h.pump_gear_ratio + p.engine.accessory_torque


def hm0_end_is_reachable(p: PlantParams) -> bool:
    """True if the engine's peak torque can carry the HM0-end load at all."""
    return hm0_end_engine_load_nm(p) < p.engine.peak_torque


@functools.cache
def closed_loop(
    pedal: float, drawbar_factor: float, protection: bool = True, strategy: int = 0, **changes
):
    """One study start (pedal held from t = 0) with the drawbar pull scaled."""
    c = controller_params(protection, control_strategy=strategy, **changes)
    return run(held_pedal(pedal), c, plant_params(pedal, drawbar_factor))


def test_robustness_reachability_of_the_hm0_end():
    """+10 %: the engine can carry the HM0-end load; +20 %: no engine speed can."""
    assert hm0_end_is_reachable(plant_params(0.5, 1.0))
    assert hm0_end_is_reachable(plant_params(0.5, 1.1))
    assert not hm0_end_is_reachable(plant_params(0.5, 1.2))


@pytest.mark.parametrize("drawbar_factor", LOAD_FACTORS)
@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_default_protection_prevents_stall(pedal, drawbar_factor):
    r = closed_loop(pedal, drawbar_factor)
    p = plant_params(pedal, drawbar_factor)
    protection_share = float(np.mean(r.rec["protection_active"]))
    assert not r.stalled
    assert r.min_engine_speed_rad_s > 1.3 * p.engine.stall_speed
    m = r.metrics
    if hm0_end_is_reachable(p) and (pedal, drawbar_factor) != (0.25, 1.1):
        # the start completes in HM1, without needing the protection
        assert m.end_mode == "HM1" and math.isfinite(r.start_time_s)
        assert protection_share == 0.0
    elif hm0_end_is_reachable(p):
        # 25 %, +10 %: the engine carries the HM0 end barely (+0.03 m/s^2); HM1 at its lowest
        # ratio (sigma = 1) carries 1 % less output torque (leakage), the tractor slows with
        # the engine, and the protection's back-off downshifts to HM0 (docs/controller.md)
        phase = r.rec["shift_phase"]
        hm1 = np.flatnonzero(phase == 4)
        assert hm1.size and m.shift_end_s < StudySettings().stop_time_s
        assert m.end_mode == "aborted" and np.all(phase[hm1[-1] + 1 :] == 5)
        assert not np.any(r.rec["protection_active"][r.rec["time"] <= m.shift_end_s])
    else:  # no shift; the protection holds sigma_cmd below the HM0 end, engine running
        assert math.isnan(r.c0_release_time_s)
        assert math.isnan(r.start_time_s)  # no start: sigma_cmd does not stay at 1
        assert protection_share > 0.1


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_without_protection_stalls_at_20_percent(pedal):
    """Same start, protection switched off: the engine stalls, so the protection saves it."""
    r = closed_loop(pedal, 1.2, protection=False)
    assert not np.any(r.rec["protection_active"])
    assert 0.0 < r.stall_time_s < StudySettings().stop_time_s


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_pedal_released_mid_start_stops_the_tractor(pedal):
    """Pedal to 0 at 5 s (a table profile): sigma_cmd returns to 0, the tractor stops."""
    from hmcvt_plant.driver import PIECEWISE_LINEAR, PedalParams

    release = PedalParams(
        profile=PIECEWISE_LINEAR,
        pwl_points=3,
        pwl_time=(0.0, 5.0, 5.005, 6.0, 7.0, 8.0, 9.0, 10.0),
        pwl_opening=(pedal, pedal, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    )
    r = run(release, controller_params(), plant_params(pedal))
    w_o = r.rec["output_speed"]
    assert not r.stalled and math.isnan(r.c0_release_time_s)
    assert r.rec["sigma_cmd"][-1] == 0.0
    assert w_o.max() > 0.0 and w_o[-1] == 0.0 and np.all(w_o >= 0.0)
    assert r.min_engine_speed_rad_s > 1.3 * plant_params(pedal).engine.stall_speed


def test_robustness_lookup_modes_barely_move_the_start():
    """Nearest / bilinear / inference of the rate in the closed loop (docs/controller.md)."""
    for pedal in PAPER_PEDALS:
        times = [closed_loop(pedal, 1.0, control_lookup_mode=m).start_time_s for m in (0, 1, 2)]
        assert max(times) - min(times) < 0.6  # measured 0.06 / 0.54 / 0.12 s (tuned sets)
        r = closed_loop(pedal, 1.0)  # the shift follows the post-hoc start within 0.5 s
        assert 0.0 < r.c0_release_time_s - r.start_time_s < 0.5


def test_robustness_plus_10_percent_drop_is_the_hm0_end_equilibrium():
    """A start's drop is the sag towards the steady state of sigma = 1: physics.

    At 25 / 50 % pedal the +10 % drop is that equilibrium's (within 3 %, measured 1.005 /
    1.020) and within 20 % of the nominal drop; at 75 % the equilibrium lies on the falling
    full-load curve, 518 r/min below the no-load speed, and the shift begins while the engine
    still sags towards it (at 0.89 of it), twice the nominal drop.
    """
    for pedal in PAPER_PEDALS:
        p = plant_params(pedal, 1.1)
        w_end = operating_point(p, pedal, 1.0)[0]
        physical = engine.no_load_speed(pedal, p.engine, p.governor) - w_end
        r, nominal = closed_loop(pedal, 1.1), closed_loop(pedal, 1.0)
        ratio = r.drop_rad_s / nominal.drop_rad_s
        if pedal < 0.75:
            assert r.drop_rad_s == pytest.approx(physical, rel=0.03)
            assert ratio < 1.2  # measured 1.08 / 1.08
        else:
            assert 0.85 * physical < r.drop_rad_s < physical
            assert ratio > 2.0  # measured 2.04


@pytest.mark.parametrize("strategy", [0, 1, 2])
@pytest.mark.parametrize("drawbar_factor", [1.0, 1.1, 1.2])
def test_robustness_strategies_at_50_percent_pedal(strategy, drawbar_factor):
    """The CI slice of the comparison: three loads, one pedal, each strategy.

    A completed start ends at the sigma = 1 equilibrium whatever the strategy, so the drops
    differ only by the sag below it while sigma_cmd arrives (fuzzy 167.0, ramp 169.6, PI
    168.6 r/min at +10 %); an impossible one (+20 %) is bounded by the shared protection.
    """
    r = closed_loop(0.5, drawbar_factor, strategy=strategy)
    fuzzy = closed_loop(0.5, drawbar_factor)
    assert not r.stalled
    completes = drawbar_factor < 1.2
    assert math.isfinite(r.start_time_s) == completes
    if completes:
        p = plant_params(0.5, drawbar_factor)
        physical = engine.no_load_speed(0.5, p.engine, p.governor) - operating_point(p, 0.5, 1.0)[0]
        assert physical < r.drop_rad_s < 1.05 * physical
        assert fuzzy.drop_rad_s <= r.drop_rad_s + 1e-9  # the fuzzy sags least
    else:
        assert r.drop_rad_s == pytest.approx(fuzzy.drop_rad_s, rel=0.01)
