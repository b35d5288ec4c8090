"""The study's closed loop at library level: PedalProfile -> StartController -> Plant.

Every macro step t -> t + H is stepped exactly as the study's Gauss-Seidel master steps the
three FMUs (docs/conventions.md): the pedal steps to t + H; the controller, at its sample
instants, reads the pedal now and the plant outputs from t and steps; then the plant steps
with the new sigma_cmd and clutch pressure commands. The wiring is the study's
(``cosim.engine.system.STUDY_CONNECTIONS``), so the library results equal the FMU study's,
and the metrics are the study's (:func:`cosim.study.metrics.start_metrics`). Defaults mirror
cosim.study.runs: pedal held from t = 0 (step profile at 0 s), plant started at the no-load speed
of that pedal, H = StudySettings().step_size_s, run length StudySettings().stop_time_s.
"""

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from cosim.engine.system import CONTROLLER, PLANT, STUDY_CONNECTIONS
from cosim.study.metrics import StartMetrics, start_metrics
from cosim.study.runs import stall_instant
from cosim.study.settings import PEDAL_STEP_TIME_S, StudySettings
from fuzzy_ctrl import ControllerParams, StartController, default_controller_params, rules_fired
from hmcvt_plant import InitialParams, Plant, PlantError, PlantParams, default_params
from hmcvt_plant.driver import STEP, PedalParams, PedalProfile

__all__ = ["Run", "held_pedal", "plant_params", "run"]

_FEEDBACK = {  # controller input <- plant output
    c.end_variable: c.start_variable
    for c in STUDY_CONNECTIONS
    if c.start_component == PLANT and c.end_component == CONTROLLER
}
_COMMANDS = {  # plant input <- controller output
    c.end_variable: c.start_variable
    for c in STUDY_CONNECTIONS
    if c.start_component == CONTROLLER and c.end_component == PLANT
}
RECORDED = (
    "pedal",
    *(f"{PLANT}.{n}" for n in Plant.ports.output_names),
    *(f"{CONTROLLER}.{n}" for n in StartController.ports.output_names),
)
"""Columns of :attr:`Run.rec` besides ``time``, named as the study's (plant outputs after the
step, controller outputs held); the short names of :data:`_SHORT` are kept beside them."""
_SHORT = {n: f"{PLANT}.{n}" for n in Plant.ports.output_names} | {
    n: f"{CONTROLLER}.{n}" for n in StartController.ports.output_names
}


@dataclass(frozen=True)
class Run:
    """One closed-loop run: the recording (dict of arrays, ``time`` first) and its figures."""

    rec: dict
    stall_time_s: float

    @property
    def stalled(self) -> bool:
        return math.isfinite(self.stall_time_s)

    @functools.cached_property
    def metrics(self) -> StartMetrics:
        """The study's metrics of this run (:func:`cosim.study.metrics.start_metrics`), once."""
        names = [k for k in self.rec if "." in k or k == "time"]
        table = np.rec.fromarrays([self.rec[k] for k in names], names=names)
        return start_metrics(
            table, float(self.rec["pedal"][-1]), PEDAL_STEP_TIME_S, "", self.stall_time_s
        )

    @property
    def start_time_s(self) -> float:
        return self.metrics.start_time_s

    @property
    def drop_rad_s(self) -> float:
        return self.metrics.engine_speed_drop_rad_s

    @property
    def min_engine_speed_rad_s(self) -> float:
        return float(np.min(self.rec["engine_speed"]))

    @property
    def peak_jerk_mps3(self) -> float:
        return self.metrics.max_jerk_mps3

    @property
    def c0_release_time_s(self) -> float:
        hit = np.flatnonzero(self.rec["c0_release"] > 0.5)
        return float(self.rec["time"][hit[0]]) if hit.size else math.nan

    def samples(self, period_s: float) -> dict:
        """Controller outputs at its sample instants (one row per period)."""
        every = round(period_s / (self.rec["time"][1] - self.rec["time"][0]))
        return {k: v[1::every] for k, v in self.rec.items()}

    def deviation_range(self) -> tuple[float, float]:
        e = self.rec["speed_deviation"][1:]
        return float(e.min()), float(e.max())

    def rules(self) -> tuple[int, ...]:
        return rules_fired(self.rec["intention"][1:], self.rec["speed_deviation"][1:])


def _row(plant_out: dict, ctrl_out: dict) -> list[float]:
    plant_part = [float(plant_out[n]) for n in Plant.ports.output_names]
    return plant_part + [float(ctrl_out[n]) for n in StartController.ports.output_names]


def held_pedal(opening: float) -> PedalParams:
    """The study's pedal: ``opening`` from t = 0 on."""
    return PedalParams(profile=STEP, initial_opening=opening, step_opening=opening, step_time=0.0)


def plant_params(
    initial_pedal: float, drawbar_factor: float = 1.0, mass_factor: float = 1.0
) -> PlantParams:
    """Default plant, started at the no-load speed of ``initial_pedal``, load scaled."""
    p = default_params()
    vehicle = dataclasses.replace(
        p.vehicle,
        drawbar_force=drawbar_factor * p.vehicle.drawbar_force,
        mass=mass_factor * p.vehicle.mass,
    )
    return dataclasses.replace(p, initial=InitialParams(pedal=initial_pedal), vehicle=vehicle)


def run(
    pedal: PedalParams,
    controller: ControllerParams | None = None,
    plant: PlantParams | None = None,
    stop_time_s: float | None = None,
) -> Run:
    """Run one start; a stall (PlantError) ends the recording at its step.

    Parameters
    ----------
    pedal : PedalParams
        The driver's profile.
    controller : ControllerParams, optional
        Default: the documented defaults.
    plant : PlantParams, optional
        Default: :func:`plant_params` at the profile's opening at t = 0.
    stop_time_s : float, optional
        Default: the study's run length.
    """
    settings = StudySettings()
    h = settings.step_size_s
    stop = settings.stop_time_s if stop_time_s is None else stop_time_s
    profile = PedalProfile(pedal)
    ctrl = StartController(default_controller_params() if controller is None else controller)
    plant_obj = Plant(plant_params(profile.value(0.0)) if plant is None else plant)
    every = round(ctrl.sample_time_s / h)
    if not math.isclose(every * h, ctrl.sample_time_s):
        raise ValueError(f"controller period {ctrl.sample_time_s} s is not a multiple of {h} s")
    out = plant_obj.outputs()
    rows = [[0.0, profile.value(0.0), *_row(out, ctrl.outputs())]]
    stall = math.nan
    for k in range(round(stop / h)):
        t = k * h
        profile.step(t, h)
        u = profile.outputs()["pedal"]
        if k % every == 0:
            feedback = {n: out[source] for n, source in _FEEDBACK.items()}
            ctrl.step(t, ctrl.sample_time_s, {"pedal": u, **feedback})
        c_out = ctrl.outputs()
        try:
            plant_obj.step(
                t, h, {"pedal": u, **{n: c_out[source] for n, source in _COMMANDS.items()}}
            )
        except PlantError as err:
            stall = stall_instant(str(err))  # the instant the plant located inside the step
            break
        out = plant_obj.outputs()
        rows.append([t + h, u, *_row(out, c_out)])
    a = np.array(rows, dtype=float)
    rec = {"time": a[:, 0]} | {name: a[:, i + 1] for i, name in enumerate(RECORDED)}
    return Run(rec | {short: rec[full] for short, full in _SHORT.items()}, stall)
