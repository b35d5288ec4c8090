"""Benchmark: co-simulation error against a tight solve_ivp reference vs its cost."""

import dataclasses
import math

import numpy as np
from _report import Context, Section, repository_module, table
from _timing import BenchError, interleave, median

__all__ = ["TITLE", "run"]

TITLE = "Accuracy vs cost (`bench/bench_accuracy.py`)"

STEPS_MS = (1, 2, 5, 10, 20, 50, 100)
"""Communication steps of the open-loop runs [ms]; all divide the 1 ms reference grid."""
PEDAL = 0.5
RISE_S = 10.0
"""sigma_cmd ramps 0 -> 1 from t = 0 over this time [s] (its kink on a 0.5 s segment end)."""
T_END_S = 20.0
CLOSED_LOOP_STEPS_MS = (1.0, 2.5, 5.0)
SOURCE = "source"
"""Instance name of the PedalSource that plays the sigma_cmd ramp."""


def _ramp():
    """The sigma_cmd profile: PedalSource's ramp from 0 to 1 over RISE_S."""
    from hmcvt_plant.driver import RAMP, PedalParams

    return PedalParams(
        profile=RAMP,
        initial_opening=0.0,
        ramp_opening=1.0,
        ramp_start_time=0.0,
        ramp_rise_time=RISE_S,
    )


def _plant_params():
    from hmcvt_plant import InitialParams, default_params

    return dataclasses.replace(default_params(), initial=InitialParams(pedal=PEDAL))


def _changed(flat: dict, default: dict) -> dict:
    return {k: v for k, v in flat.items() if v != default[k]}


def _system(fmus: dict, h_s: float):
    """PedalSource (the ramp) -> plant.sigma_cmd; plant.pedal held at PEDAL."""
    from cosim.engine.system import PLANT, Component, Connection, Experiment, System
    from hmcvt_plant import Plant, default_params, params_to_flat
    from hmcvt_plant.driver import PedalProfile, default_pedal_params, pedal_params_to_flat

    source = _changed(pedal_params_to_flat(_ramp()), pedal_params_to_flat(default_pedal_params()))
    plant = _changed(params_to_flat(_plant_params()), params_to_flat(default_params()))
    plant[Plant.ports.pedal.name] = PEDAL
    return System(
        "accuracy",
        (
            Component(SOURCE, fmus["PedalSource"], source),
            Component(PLANT, fmus["HmcvtPlant"], plant),
        ),
        (Connection(SOURCE, PedalProfile.ports.pedal.name, PLANT, Plant.ports.sigma_cmd.name),),
        Experiment(T_END_S, h_s),
    )


def _record() -> list[str]:
    from cosim.engine.system import PLANT
    from hmcvt_plant import Plant

    return [f"{PLANT}.{Plant.ports.engine_speed.name}", f"{PLANT}.{Plant.ports.output_speed.name}"]


def _open_loop(ctx: Context, fmus: dict) -> tuple[list[list[str]], dict[str, float], int]:
    """Errors and walls of the open-loop runs; the reference timed beside them."""
    from cosim.engine.master import simulate
    from hmcvt_plant.driver import PedalProfile

    reference = repository_module("tests/hmcvt_plant/plant_reference.py")
    results: dict[object, object] = {}
    ramp = PedalProfile(_ramp()).value

    def solve() -> None:
        results["ref"] = reference.reference_solve_ivp(
            _plant_params(), PEDAL, T_END_S, 1e-3, sigma_cmd=ramp
        )

    contenders = {"ref": solve}
    for ms in STEPS_MS:
        system = _system(fmus, ms / 1000)

        def cosim(ms=ms, system=system) -> None:
            results[ms] = simulate(system, record=_record())

        contenders[ms] = cosim
    rounds = min(ctx.rounds, 3)
    walls = median(interleave(contenders, rounds))
    ref = results["ref"]
    span = ref.max(axis=0) - ref.min(axis=0)
    errors = {}
    for ms in STEPS_MS:
        rec = results[ms]
        got = np.c_[rec[_record()[0]], rec[_record()[1]]][1:]
        expected = ref[ms - 1 :: ms]
        if got.shape != expected.shape:
            raise BenchError(f"{ms} ms run: {got.shape[0]} samples, expected {expected.shape[0]}")
        errors[ms] = np.max(np.abs(got - expected), axis=0) / span
    rows, figures = [], {}
    for k, ms in enumerate(STEPS_MS):
        order = ["", ""]
        if k > 0:
            prev = STEPS_MS[k - 1]
            p = np.log(errors[ms] / errors[prev]) / math.log(ms / prev)
            order = [f"{v:.2f}" for v in p]
        rows.append(
            [
                f"{ms} ms",
                f"{errors[ms][0]:.2e}",
                order[0],
                f"{errors[ms][1]:.2e}",
                order[1],
                f"{walls[ms]:.3f} s",
                f"{walls[ms] / walls[5]:.2f}",
            ]
        )
    fit = np.polyfit(np.log(STEPS_MS), np.log([errors[ms] for ms in STEPS_MS]), 1)[0]
    figures["order of convergence, engine speed (fit)"] = float(fit[0])
    figures["order of convergence, output speed (fit)"] = float(fit[1])
    figures["error 5 ms / error 1 ms, output speed"] = float(errors[5][1] / errors[1][1])
    figures["wall 1 ms / wall 5 ms"] = walls[1] / walls[5]
    figures["solve_ivp reference / co-simulation at 5 ms"] = walls["ref"] / walls[5]
    rows.append(
        [
            "solve_ivp reference (1 ms output)",
            "",
            "",
            "",
            "",
            f"{walls['ref']:.3f} s",
            f"{walls['ref'] / walls[5]:.2f}",
        ]
    )
    return rows, figures, rounds


def _closed_loop(fmus: dict) -> tuple[list[list[str]], dict[str, float]]:
    """The study's 50 % start at macro steps of 1, 2.5 and 5 ms (controller at 60 ms)."""
    from cosim.study.runs import run_start
    from cosim.study.settings import StudySettings
    from hmcvt_plant.units import rad_s_to_rpm

    results = {}
    contenders = {}
    for ms in CLOSED_LOOP_STEPS_MS:

        def start(ms=ms) -> None:
            results[ms] = run_start(fmus, PEDAL, StudySettings(step_size_s=ms / 1000)).metrics

        contenders[ms] = start
    walls = median(interleave(contenders, 1))
    fine = results[CLOSED_LOOP_STEPS_MS[0]]
    rows = []
    for ms in CLOSED_LOOP_STEPS_MS:
        m = results[ms]
        drop_rpm = rad_s_to_rpm(m.engine_speed_drop_rad_s)
        rows.append(
            [
                f"{ms:g} ms",
                f"{m.start_time_s:.3f} s",
                f"{m.start_time_s - fine.start_time_s:+.3f} s",
                f"{drop_rpm:.3f} r/min",
                f"{drop_rpm - rad_s_to_rpm(fine.engine_speed_drop_rad_s):+.3f} r/min",
                f"{walls[ms] / walls[5.0]:.2f}",
            ]
        )
    coarse = results[5.0]
    figures = {
        "closed loop: start time 5 ms - 1 ms [s]": coarse.start_time_s - fine.start_time_s,
        "closed loop: drop 5 ms - 1 ms [r/min]": rad_s_to_rpm(
            coarse.engine_speed_drop_rad_s - fine.engine_speed_drop_rad_s
        ),
    }
    return rows, figures


def run(ctx: Context) -> Section:
    """Open loop (ramp) error and order vs step; the closed loop at three macro steps."""
    from cosim.study.locate import find_fmus

    fmus = find_fmus(ctx.fmu_dir, 2)
    rows, figures, rounds = _open_loop(ctx, fmus)
    loop_rows, loop_figures = _closed_loop(fmus)
    figures.update(loop_figures)
    body = f"""
**Open loop.** The plant FMU alone through our master, driven by a PedalSource FMU whose
ramp (0 -> 1 over {RISE_S:g} s from t = 0) is connected to `plant.sigma_cmd`; the plant's
pedal held at {PEDAL} (it starts at that pedal's no-load engine speed); {T_END_S:g} s, at
communication steps h. Reference: `scipy.integrate.solve_ivp` (DOP853, rtol 1e-10, atol
1e-12 of each state's scale, the breakaway as an event) of the plant's own ODE
(`hmcvt_plant.dynamics.derivatives`) with the same ramp as a continuous input
(`tests/hmcvt_plant/plant_reference.py`). Error = largest difference over the run at the
communication points, relative to the signal's range in the reference. Order = slope of
log(error) against log(h) from the row above. Wall: medians of {rounds} interleaved rounds
(each run loads its FMUs), and its ratio to the 5 ms run.

{
        table(
            [
                "h",
                "engine speed error",
                "order",
                "output speed error",
                "order",
                "wall",
                "wall / 5 ms",
            ],
            rows,
        )
    }

The master holds each input over a communication step (the source's value at the end of
the step, zero-order hold), so the error falls as h to the first power (fitted order:
engine speed {figures["order of convergence, engine speed (fit)"]:.2f}, output speed
{figures["order of convergence, output speed (fit)"]:.2f}); the plant's own RK4 sub-steps
(at most `numerics_max_step` = 5 ms, so h itself for h <= 5 ms) add a fourth-order error
that stays far below it.

**Closed loop.** The study's 50 % start (`cosim.study.runs.run_start`, the controller at its 60 ms
period) at macro steps of 1, 2.5 and 5 ms, against the 1 ms run (one round; wall relative to
the 5 ms run):

{
        table(
            ["macro step", "start time", "vs 1 ms", "engine speed drop", "vs 1 ms", "wall / 5 ms"],
            loop_rows,
        )
    }
"""
    return Section(TITLE, body, figures)
