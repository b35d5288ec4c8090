"""Bench step tests of the plant FMU through the master (acquisition, paper section 3.2).

The plant FMU is put on a simulated transmission test bench (docs/identify.md, bench
conditions): the vehicle is replaced at the output shaft by a constant load torque and a
flywheel, the engine is held at its governed speed (``engine_bench_mode`` 1, as a
dynamometer would) or left free on its governor. Two PedalSource FMUs drive it: one holds
the pedal, the other (profile 2, a table) ramps the pump command ``sigma_cmd`` to its
initial value, holds it and steps it. Everything runs through :func:`cosim.engine.master.simulate`
over a :class:`cosim.engine.system.System`; the bench sets FMU parameters only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cosim.engine.master import simulate
from cosim.engine.system import (
    PEDAL,
    PLANT,
    STUDY_INSTANCES,
    Component,
    Connection,
    Experiment,
    System,
)
from cosim.errors import ConfigurationError
from cosim.identify.data import StepTest
from hmcvt_plant import PlantParams, default_params, params_from_flat, params_to_flat
from hmcvt_plant.driver import PIECEWISE_LINEAR, STEP, PedalProfile, pedal_params_to_flat
from hmcvt_plant.driver import default_pedal_params as _default_pedal_params
from hmcvt_plant.model import MODEL_PARAMETER, Plant

__all__ = [
    "BENCH_ENGINE",
    "BENCH_MASS_KG",
    "COMMAND",
    "BenchConditions",
    "BenchRun",
    "BenchStep",
    "bench_params",
    "bench_plant_parameters",
    "bench_system",
    "run_bench",
]

BENCH_ENGINE = {"held": 1, "free": 0}
"""Engine condition on the bench -> ``engine_bench_mode``: held by the bench, or free."""

COMMAND = "command"
"""Instance name of the PedalSource FMU that generates ``sigma_cmd``."""

BENCH_MASS_KG = 1e-6
"""Vehicle mass on the bench [kg]: the vehicle is removed, PlantParams needs a positive mass."""

_SET_BY_BENCH = {
    "engine_bench_mode": "--bench, BenchConditions.engine",
    "initial_pedal": "--pedal, BenchConditions.pedal",
}

#: The bench's signals, read from the library declarations (docs/architecture.md).
_SOURCE = PedalProfile.ports.pedal.name
_PORTS = Plant.ports
_RECORDED = (
    _PORTS.speed_ratio.name,
    _PORTS.sigma.name,
    _PORTS.engine_speed.name,
    _PORTS.pressure_difference.name,
)


@dataclass(frozen=True)
class BenchStep:
    """One step of the pump command, ``sigma_before -> sigma_after``.

    Parameters
    ----------
    sigma_before, sigma_after : float within [0, 1], different
        Command before and after the step [1].
    """

    sigma_before: float
    sigma_after: float

    @property
    def name(self) -> str:
        """Return e.g. ``sigma 0.5 -> 0.6``."""
        return f"sigma {self.sigma_before:g} -> {self.sigma_after:g}"

    def problems(self) -> list[str]:
        """Return what is wrong with the step (empty if nothing)."""
        found = []
        for label, value in (("before", self.sigma_before), ("after", self.sigma_after)):
            if not _number_within(value, 0.0, 1.0):
                found.append(
                    f"bench step: sigma {label} the step must be within [0, 1], got {value!r}"
                )
        if not found and self.sigma_before == self.sigma_after:
            found.append(f"bench step: sigma must change at the step, got {self.name}")
        return found


def _number_within(value: object, lo: float, hi: float) -> bool:
    return (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and lo <= value <= hi
    )


@dataclass(frozen=True)
class BenchConditions:
    """The simulated test bench and its step tests (docs/identify.md).

    Each test: the plant starts at rest at the no-load governed engine speed of
    ``pedal``; sigma_cmd rises linearly from 0 to the step's initial value over
    ``ramp_s``, is held, and steps at ``step_time_s``; the record covers ``pre_s``
    before and ``post_s`` after the step, sampled every ``sample_s`` (the macro step).

    Parameters
    ----------
    engine : {"held", "free"}
        Held at its initial governed speed by the bench (``engine_bench_mode`` 1, the
        paper's linearisation assumption) or free on its governor (0).
    pedal : float within [0, 1]
        Constant pedal opening: the operating point of the engine [1].
    estimation, validation : tuple of BenchStep
        At least two estimation steps and one held-out validation step. The default
        amplitudes (0.1 to 0.15) keep the pressure transient below the relief setting.
    sample_s : float, > 0
        Macro step = sample interval [s].
    ramp_s, step_time_s, pre_s, post_s : float, > 0
        Ramp duration, step instant, record before and after the step [s];
        ``ramp_s + pre_s <= step_time_s``.
    """

    engine: str = "held"
    pedal: float = 0.5
    estimation: tuple[BenchStep, ...] = (BenchStep(0.5, 0.6), BenchStep(0.3, 0.45))
    validation: tuple[BenchStep, ...] = (BenchStep(0.4, 0.52),)
    sample_s: float = 0.005
    ramp_s: float = 3.0
    step_time_s: float = 8.5
    pre_s: float = 0.5
    post_s: float = 3.0

    def __post_init__(self) -> None:
        found = []
        if self.engine not in BENCH_ENGINE:
            found.append(
                f"bench engine must be one of {', '.join(BENCH_ENGINE)}, got {self.engine!r}"
            )
        if not _number_within(self.pedal, 0.0, 1.0):
            found.append(f"bench pedal opening must be within [0, 1], got {self.pedal!r}")
        for name in ("sample_s", "ramp_s", "step_time_s", "pre_s", "post_s"):
            value = getattr(self, name)
            if not _number_within(value, 0.0, math.inf) or value == 0.0:
                found.append(f"bench {name} must be a finite number > 0 s, got {value!r}")
        if not found and self.ramp_s + self.pre_s > self.step_time_s:
            found.append(
                f"bench ramp_s + pre_s ({self.ramp_s + self.pre_s:g} s) must not exceed "
                f"step_time_s ({self.step_time_s:g} s): the record starts after the ramp"
            )
        for name in ("step_time_s", "pre_s", "post_s"):
            n = getattr(self, name) / self.sample_s if not found else 0.0
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                found.append(
                    f"bench {name} ({getattr(self, name):g} s) must be a whole number of "
                    f"samples of sample_s = {self.sample_s:g} s"
                )
        steps = (*self.estimation, *self.validation)
        if len(self.estimation) < 2 or len(self.validation) < 1:
            found.append(
                "the bench needs at least two estimation steps and one validation step, got "
                f"{len(self.estimation)} and {len(self.validation)}"
            )
        for step in steps:
            if isinstance(step, BenchStep):
                found += step.problems()
            else:
                found.append(
                    f"bench steps must be BenchStep(sigma_before, sigma_after), got {step!r}"
                )
        if found:
            raise ConfigurationError(found)

    @classmethod
    def from_options(cls, **options: object) -> BenchConditions:
        """Return conditions with the given fields; a None value keeps the default.

        The command line passes every option, None where the user gave none (as
        :meth:`cosim.study.settings.StudySettings.from_options`).
        """
        return cls(**{k: v for k, v in options.items() if v is not None})

    @property
    def steps(self) -> tuple[tuple[str, BenchStep], ...]:
        """Return every test as (role, step): estimation first, then validation."""
        return tuple(("estimation", s) for s in self.estimation) + tuple(
            ("validation", s) for s in self.validation
        )

    def as_dict(self) -> dict[str, object]:
        """Return the conditions as JSON-ready values (SI units)."""
        return {
            "engine": self.engine,
            "engine_bench_mode": BENCH_ENGINE[self.engine],
            "pedal": self.pedal,
            "input": _PORTS.sigma_cmd.name,
            "output": _PORTS.speed_ratio.name,
            "estimation": [[s.sigma_before, s.sigma_after] for s in self.estimation],
            "validation": [[s.sigma_before, s.sigma_after] for s in self.validation],
            "sample_s": self.sample_s,
            "ramp_s": self.ramp_s,
            "step_time_s": self.step_time_s,
            "pre_s": self.pre_s,
            "post_s": self.post_s,
        }


def bench_params(p: PlantParams, engine: str, pedal: float) -> PlantParams:
    """Return the plant with the vehicle replaced by the bench.

    At the output shaft a constant load torque equal to the tractor's start load
    ``(f_r m g + F_db) r / (i_f eta)`` (plus any ``vehicle_bench_torque`` already set)
    and a flywheel equal to the tractor's equivalent inertia
    ``J_o + m r^2 / (i_f^2 eta)``, so that the load torque T_R and the inertia J_eq at
    the motor shaft are unchanged; the vehicle mass is :data:`BENCH_MASS_KG`. The engine
    is held or free (``engine_bench_mode``); the plant starts at the no-load governed
    speed of ``pedal``.

    Parameters
    ----------
    p : PlantParams
        The tractor's parameters.
    engine : {"held", "free"}
    pedal : float within [0, 1]

    Returns
    -------
    PlantParams
    """
    v, d = p.vehicle, p.driveline
    force = v.rolling_resistance * v.mass * v.gravity + v.drawbar_force
    load_nm = force * v.wheel_radius / (d.final_drive_ratio * d.efficiency) + v.bench_torque
    per_kg = v.wheel_radius**2 / (d.final_drive_ratio**2 * d.efficiency)
    flywheel = d.output_inertia + (v.mass - BENCH_MASS_KG) * per_kg
    return dataclasses.replace(
        p,
        engine=dataclasses.replace(p.engine, bench_mode=BENCH_ENGINE[engine]),
        vehicle=dataclasses.replace(
            v, mass=BENCH_MASS_KG, rolling_resistance=0.0, drawbar_force=0.0, bench_torque=load_nm
        ),
        driveline=dataclasses.replace(d, output_inertia=flywheel),
        initial=dataclasses.replace(p.initial, pedal=pedal),
    )


def bench_plant_parameters(
    conditions: BenchConditions, plant_overrides: Mapping[str, float | int | bool] | None = None
) -> dict[str, float | int | bool]:
    """Return the plant FMU's parameter values on the bench (those that differ from default).

    Parameters
    ----------
    conditions : BenchConditions
    plant_overrides : mapping or None
        Checked plant FMU parameters (``cosim.study.overrides.check_overrides(...)["plant"]``)
        describing the tractor, applied before the bench replaces the vehicle;
        ``plant_model`` passes through. ``engine_bench_mode`` and ``initial_pedal``
        are set by the conditions and refused here.

    Returns
    -------
    dict
        FMU parameter name -> value.

    Raises
    ------
    ConfigurationError
        For a parameter that the bench sets.
    """
    changes = dict(plant_overrides or {})
    refused = [
        f"plant.{name} is set by the bench ({how}); leave it out of the overrides"
        for name, how in _SET_BY_BENCH.items()
        if name in changes
    ]
    if refused:
        raise ConfigurationError(refused)
    extra = {k: changes.pop(k) for k in [MODEL_PARAMETER.name] if k in changes}
    default = params_to_flat(default_params())
    tractor = params_from_flat({**default, **changes})
    flat = params_to_flat(bench_params(tractor, conditions.engine, conditions.pedal))
    return {**{k: v for k, v in flat.items() if v != default[k]}, **extra}


def _command_parameters(conditions: BenchConditions, step: BenchStep) -> dict[str, float | int]:
    """PedalSource table: 0 -> sigma_before over ramp_s, held, sigma_after at step_time_s.

    The step is a table segment of a thousandth of the sample interval, which no
    communication point falls inside.
    """
    t_step = conditions.step_time_s
    times = (0.0, conditions.ramp_s, t_step, t_step + 1e-3 * conditions.sample_s)
    values = (0.0, step.sigma_before, step.sigma_before, step.sigma_after)
    table = {f"pwl_time_{i}": t for i, t in enumerate(times, 1)}
    table |= {f"pwl_opening_{i}": v for i, v in enumerate(values, 1)}
    return {"profile": PIECEWISE_LINEAR, "pwl_points": len(times), **table}


def bench_system(
    fmus: Mapping[str, Path],
    conditions: BenchConditions,
    step: BenchStep,
    plant_parameters: Mapping[str, float | int | bool],
) -> System:
    """Return the bench of one step test as a system of three FMUs.

    ``pedal`` (PedalSource, constant) -> ``plant.pedal``; ``command`` (PedalSource,
    table) -> ``plant.sigma_cmd``; ``plant`` (HmcvtPlant) with the bench parameters.
    The run ends one sample after the record (see :func:`run_bench`).

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU file by model identifier (``cosim.study.locate.find_fmus``).
    conditions : BenchConditions
    step : BenchStep
    plant_parameters : mapping
        From :func:`bench_plant_parameters`.

    Returns
    -------
    System
    """
    pedal = pedal_params_to_flat(
        dataclasses.replace(
            _default_pedal_params(),
            profile=STEP,
            initial_opening=conditions.pedal,
            step_opening=conditions.pedal,
            step_time=0.0,
        )
    )
    stop = conditions.step_time_s + conditions.post_s + conditions.sample_s
    source = STUDY_INSTANCES[PEDAL]  # the PedalSource FMU, twice
    components = (
        Component(PEDAL, Path(fmus[source]), pedal),
        Component(COMMAND, Path(fmus[source]), _command_parameters(conditions, step)),
        Component(PLANT, Path(fmus[STUDY_INSTANCES[PLANT]]), dict(plant_parameters)),
    )
    connections = (
        Connection(PEDAL, _SOURCE, PLANT, _PORTS.pedal.name),
        Connection(COMMAND, _SOURCE, PLANT, _PORTS.sigma_cmd.name),
    )
    experiment = Experiment(stop_time_s=stop, step_size_s=conditions.sample_s)
    return System(f"bench_{step.name.replace(' ', '')}", components, connections, experiment)


@dataclass(frozen=True, eq=False)
class BenchRun:
    """The record of one bench step test.

    Parameters
    ----------
    role : {"estimation", "validation"}
    step : BenchStep
    data : numpy.ndarray
        Structured array over the record window, raw (offsets not removed): ``time``
        [s], ``sigma_cmd`` (the command held over [t, t + h)) [1], ``speed_ratio`` [1],
        ``sigma`` [1], ``engine_speed`` [rad/s], ``pressure_difference`` [Pa] at t.
    """

    role: str
    step: BenchStep
    data: np.ndarray = field(repr=False)

    @property
    def test(self) -> StepTest:
        """Return the step test sigma_cmd -> speed ratio (raw)."""
        d = self.data
        return StepTest(d["time"], d[_PORTS.sigma_cmd.name], d[_PORTS.speed_ratio.name], self.name)

    @property
    def name(self) -> str:
        """Return the step's name, e.g. ``sigma 0.5 -> 0.6``."""
        return self.step.name


def run_bench(
    fmus: Mapping[str, Path],
    conditions: BenchConditions | None = None,
    plant_overrides: Mapping[str, float | int | bool] | None = None,
) -> tuple[BenchRun, ...]:
    """Run every step test of the bench through the master.

    The master's Gauss-Seidel order steps the command source before the plant
    (docs/conventions.md), so the plant holds over [t, t + h) the source's value at
    t + h: the recorded ``command.pedal`` one row later. Each :class:`BenchRun` pairs
    that held command with the plant's outputs at t, the convention of
    :meth:`cosim.identify.ContinuousModel.simulate` (exact for a held input).

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU file by model identifier (``cosim.study.locate.find_fmus``).
    conditions : BenchConditions or None
        Default: ``BenchConditions()`` (engine held, 50 % pedal).
    plant_overrides : mapping or None
        Checked plant FMU parameters of the tractor (:func:`bench_plant_parameters`).

    Returns
    -------
    tuple of BenchRun
        Estimation runs first, then validation, in the order of the conditions.
    """
    cond = conditions or BenchConditions()
    parameters = bench_plant_parameters(cond, plant_overrides)
    h = cond.sample_s
    first = round((cond.step_time_s - cond.pre_s) / h)
    last = round((cond.step_time_s + cond.post_s) / h)
    record = [f"{COMMAND}.{_SOURCE}", *(f"{PLANT}.{n}" for n in _RECORDED)]
    runs = []
    for role, step in cond.steps:
        rec = simulate(bench_system(fmus, cond, step, parameters), record=record)
        window = rec[first : last + 1]
        names = ("time", _PORTS.sigma_cmd.name, *_RECORDED)
        data = np.zeros(window.size, [(n, np.float64) for n in names])
        data["time"] = window["time"]
        data[_PORTS.sigma_cmd.name] = rec[record[0]][first + 1 : last + 2]
        for name in _RECORDED:
            data[name] = window[f"{PLANT}.{name}"]
        runs.append(BenchRun(role, step, data))
    return tuple(runs)
