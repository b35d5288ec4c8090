"""Robustness of the closed loop to a heavier start load (library level, no FMUs).

hmcvt_plant.Plant and fuzzy_ctrl.StartController are stepped in Python exactly as the
study's master steps their FMUs (docs/conventions.md): every macro step t -> t + H the
controller, at its sample instants, reads the pedal now and the plant outputs from t and
steps; then the plant steps with the new sigma_cmd. Settings mirror cosim.study: pedal held
from t = 0, plant started at the no-load speed of that pedal, H = StudySettings().step_size_s,
controller period = its default ``control_sample_period``, run length
StudySettings().stop_time_s; start time and drop from cosim.metrics.

PAPER.md section 8 found that with the table alone all three starts stall at +10 % load.
Here the drawbar pull is raised by 10 % and 20 % (docs/controller.md, "Robustness").
"""

import dataclasses
import functools
import math

import numpy as np
import pytest

from cosim.metrics import engine_speed_drop, start_time
from cosim.study import PAPER_PEDALS, PEDAL_STEP_TIME_S, StudySettings
from fuzzy_ctrl import (
    ControllerParams,
    StartController,
    default_controller_params,
    params_from_flat,
    params_to_flat,
)
from hmcvt_plant import InitialParams, Plant, PlantError, PlantParams, default_params
from hmcvt_plant.driveline import resistance_torque
from hmcvt_plant.hydraulics import pump_torque

LOAD_FACTORS = (1.1, 1.2)
"""Drawbar pull relative to the calibrated default (+10 %, +20 %)."""

#: A legitimate way to switch the protection off: no relative deviation is below -1
#: (that would need a negative engine speed), so hold and back-off never trigger.
NO_PROTECTION = {
    "protection_hold_deviation": -1.0,
    "protection_release_deviation": -1.0,
    "protection_backoff_deviation": -1.0,
}


def controller_params(protection: bool = True, lookup_mode: int = 0) -> ControllerParams:
    """Default controller parameters, optionally without protection or another lookup."""
    changes = {"control_lookup_mode": lookup_mode} | ({} if protection else NO_PROTECTION)
    return params_from_flat(params_to_flat(default_controller_params()) | changes)


def loaded_plant_params(pedal: float, drawbar_factor: float) -> PlantParams:
    """Study plant parameters (initial pedal = pedal) with the drawbar pull scaled."""
    p = default_params()
    vehicle = dataclasses.replace(p.vehicle, drawbar_force=drawbar_factor * p.vehicle.drawbar_force)
    return dataclasses.replace(p, initial=InitialParams(pedal=pedal), vehicle=vehicle)


def hm0_end_engine_load_nm(p: PlantParams) -> float:
    """Engine torque needed to drive the moving vehicle at sigma = 1 [N*m].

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
    pedal: float,
    drawbar_factor: float,
    protection: bool = True,
    release_at_s: float = math.inf,
    lookup_mode: int = 0,
) -> dict:
    """Run one study start; return its figures and the stall instant (nan if none).

    The pedal is held at ``pedal`` from t = 0 and released to 0 at ``release_at_s``.
    """
    settings = StudySettings()
    p = loaded_plant_params(pedal, drawbar_factor)
    plant = Plant(p)
    ctrl = StartController(controller_params(protection, lookup_mode))
    h = settings.step_size_s
    every = round(ctrl.sample_time_s / h)
    assert math.isclose(every * h, ctrl.sample_time_s)
    out, c_out = plant.outputs(), ctrl.outputs()
    rows = [(0.0, out["engine_speed"], c_out["sigma_cmd"], out["speed_ratio"], 0, 0, 0.0)]
    stall = math.nan
    for k in range(round(settings.stop_time_s / h)):
        t = k * h
        u = pedal if t + h <= release_at_s else 0.0  # the pedal source's value after its step
        if k % every == 0:  # controller: pedal now, plant outputs from t
            feedback = {n: out[n] for n in ("engine_speed", "engine_speed_target", "speed_ratio")}
            ctrl.step(t, ctrl.sample_time_s, {"pedal": u, **feedback})
        c_out = ctrl.outputs()
        try:
            plant.step(t, h, {"pedal": u, "sigma_cmd": c_out["sigma_cmd"]})
        except PlantError:
            stall = t + h
            break
        out = plant.outputs()
        rows.append(
            (
                t + h,
                out["engine_speed"],
                c_out["sigma_cmd"],
                out["speed_ratio"],
                c_out["protection_active"],
                c_out["c0_release"],
                out["output_speed"],
            )
        )
    a = np.array(rows, dtype=float)
    time, w_e, sigma_cmd, ratio = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    _, _, w_min = engine_speed_drop(time, w_e, PEDAL_STEP_TIME_S)
    c0 = np.flatnonzero(a[:, 5] > 0.5)
    return {
        "params": p,
        "stall_time_s": stall,
        "min_engine_speed_rad_s": w_min,
        "start_time_s": start_time(time, sigma_cmd, ratio, PEDAL_STEP_TIME_S),
        "c0_release_time_s": float(time[c0[0]]) if c0.size else math.nan,
        "protection_share": float(np.mean(a[:, 4])),
        "final_sigma_cmd": float(sigma_cmd[-1]),
        "output_speed_rad_s": a[:, 6],
    }


def test_robustness_reachability_of_the_hm0_end():
    """+10 %: the engine can carry the HM0-end load; +20 %: no engine speed can."""
    assert hm0_end_is_reachable(loaded_plant_params(0.5, 1.0))
    assert hm0_end_is_reachable(loaded_plant_params(0.5, 1.1))
    assert not hm0_end_is_reachable(loaded_plant_params(0.5, 1.2))


@pytest.mark.parametrize("drawbar_factor", LOAD_FACTORS)
@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_default_protection_prevents_stall(pedal, drawbar_factor):
    r = closed_loop(pedal, drawbar_factor)
    p = r["params"]
    assert math.isnan(r["stall_time_s"])
    assert r["min_engine_speed_rad_s"] > 1.3 * p.engine.stall_speed
    if hm0_end_is_reachable(p):  # the start completes, without needing the protection
        assert r["c0_release_time_s"] < StudySettings().stop_time_s
        assert math.isfinite(r["start_time_s"])
        assert r["protection_share"] == 0.0
    else:  # no shift; the protection holds sigma_cmd below the HM0 end, engine running
        assert math.isnan(r["c0_release_time_s"])
        assert math.isnan(r["start_time_s"])  # no start: sigma_cmd does not stay at 1
        assert r["protection_share"] > 0.1


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_without_protection_stalls_at_20_percent(pedal):
    """Same start, protection switched off: the engine stalls, so the protection saves it."""
    r = closed_loop(pedal, 1.2, protection=False)
    assert r["protection_share"] == 0.0
    assert 0.0 < r["stall_time_s"] < StudySettings().stop_time_s


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_robustness_pedal_released_mid_start_stops_the_tractor(pedal):
    """Pedal to 0 halfway through the start: sigma_cmd returns to 0, the tractor stops."""
    r = closed_loop(pedal, 1.0, release_at_s=5.0)
    w_o = r["output_speed_rad_s"]
    assert math.isnan(r["stall_time_s"]) and math.isnan(r["c0_release_time_s"])
    assert r["final_sigma_cmd"] == 0.0
    assert w_o.max() > 0.0 and w_o[-1] == 0.0 and np.all(w_o >= 0.0)
    assert r["min_engine_speed_rad_s"] > 1.3 * r["params"].engine.stall_speed


def test_robustness_lookup_mode_moves_only_the_25_percent_start():
    """Nearest / bilinear / inference in the closed loop (docs/controller.md, lookup modes)."""
    times = {
        pedal: [closed_loop(pedal, 1.0, lookup_mode=m)["start_time_s"] for m in (0, 1, 2)]
        for pedal in PAPER_PEDALS
    }
    spread = {pedal: max(t) - min(t) for pedal, t in times.items()}
    assert 0.5 < spread[0.25] < 1.5  # row 1 of the table: flat in E only after rounding
    assert spread[0.5] < 0.01  # I = 4 and integer E: all three modes agree
    assert spread[0.75] < 0.2
    for pedal in PAPER_PEDALS:  # the shift follows the post-hoc start within 0.5 s
        r = closed_loop(pedal, 1.0)
        assert 0.0 < r["c0_release_time_s"] - r["start_time_s"] < 0.5
