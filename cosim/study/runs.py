"""Runs of the start study: one start, the three paper starts, the scenario systems."""

from __future__ import annotations

import math
import multiprocessing
import re
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from fmpy import read_model_description

from cosim.engine.master import simulate
from cosim.engine.observers import StopWhen
from cosim.engine.system import (
    CONTROLLER,
    PEDAL,
    PLANT,
    STUDY_INSTANCES,
    TICKS_PER_SECOND,
    Experiment,
    System,
    hmcvt_system,
    to_ticks,
)
from cosim.errors import ConfigurationError, CosimStepError, RunError
from cosim.study.locate import _controller_period_s
from cosim.study.metrics import start_metrics
from cosim.study.overrides import Overrides, _changed, check_overrides
from cosim.study.profiles import pedal_profile, study_step, trace_fmus
from cosim.study.provenance import provenance
from cosim.study.settings import (
    CONTROLLER_PERIOD_PARAMETER,
    COUPLING,
    PAPER_PEDALS,
    PEDAL_STEP_TIME_S,
    SETTLE_HOLD_S,
    StudyResult,
    StudySettings,
)
from cosim.study.strategies import strategy_name
from hmcvt_plant import Plant
from hmcvt_plant.driver import STEP, TRACE, default_pedal_params, pedal_params_to_flat
from hmcvt_plant.params import InitialParams, default_params, params_to_flat

__all__ = [
    "archive_pedal",
    "check_pedals",
    "coupling_step_s",
    "default_label",
    "run_start",
    "run_study",
    "run_to_stall",
    "scenario_system",
    "stall_instant",
]

if TYPE_CHECKING:
    from cosim.engine.pool import InstancePool


def archive_pedal(system: System) -> tuple[float, float] | None:
    """Return (pedal opening [1], step time [s]) if ``system`` is the study's, else None.

    The study's system has the instances of :data:`STUDY_INSTANCES` with those FMUs and
    the pedal source's step profile (as :func:`scenario_system` and ``hmcvt export-ssp``
    write it).
    """
    models = {}
    for comp in system.components:
        models[comp.name] = read_model_description(str(comp.fmu)).coSimulation.modelIdentifier
    if models != STUDY_INSTANCES:
        return None
    values, default = system.component(PEDAL).parameters, default_pedal_params()
    if values.get("profile", default.profile) != STEP:
        return None
    opening = values.get("step_opening", default.step_opening)
    return float(opening), float(values.get("step_time", default.step_time))


def _check_pedal(pedal: object) -> float:
    if (
        isinstance(pedal, bool)
        or not isinstance(pedal, int | float)
        or not math.isfinite(pedal)
        or not 0.0 <= pedal <= 1.0
    ):
        raise ConfigurationError([f"pedal opening must be within [0, 1], got {pedal!r}"])
    return float(pedal)


def check_pedals(pedals: Sequence[float]) -> tuple[float, ...]:
    """Return the pedal openings as floats; the study's one check of them.

    Raises
    ------
    ConfigurationError
        If there is none or one is not a number within [0, 1].
    """
    if isinstance(pedals, str) or not isinstance(pedals, Sequence) or not pedals:
        raise ConfigurationError([f"give at least one pedal opening, got {pedals!r}"])
    return tuple(_check_pedal(p) for p in pedals)


def scenario_system(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings | None = None,
    *,
    overrides: Overrides | None = None,
) -> System:
    """Return the study's system for one pedal opening.

    The pedal steps to ``pedal`` at :data:`PEDAL_STEP_TIME_S` (or plays the settings'
    ``pedal_trace``: a copy of the pedal source carrying it, with ``profile = 4``); the
    plant starts at the no-load governed speed of that pedal; the controller steps at its
    sample period, the plant and the pedal at the macro step.

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU by model identifier (:func:`find_fmus` or ``fmus.build.build_all``).
    pedal : float within [0, 1]
        Pedal opening.
    settings : StudySettings or None
        Default: ``StudySettings()``.
    overrides : mapping or None
        FMU parameter values by ``"component.variable"`` (:func:`check_overrides`); they
        are set after the scenario's own values, so they win.

    Returns
    -------
    System
    """
    return _scenario_system(
        fmus, _check_pedal(pedal), settings or StudySettings(), check_overrides(overrides)
    )


def _scenario_system(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
) -> System:
    pedal_default = default_pedal_params()
    pedal_params = study_step(pedal)
    plant_default = default_params()
    plant_params = replace(plant_default, initial=InitialParams(pedal=pedal))
    parameters = {
        PEDAL: _changed(pedal_params_to_flat(pedal_params), pedal_params_to_flat(pedal_default)),
        PLANT: _changed(params_to_flat(plant_params), params_to_flat(plant_default)),
    }
    for instance, values in overrides.items():
        parameters[instance] = {**parameters.get(instance, {}), **values}
    if settings.pedal_trace is not None:
        if "profile" in overrides.get(PEDAL, {}):
            raise ConfigurationError(
                [
                    f"{PEDAL}.profile: the pedal trace sets the profile ({TRACE.value}, trace); "
                    f"leave it unset, got {overrides[PEDAL]['profile']!r}"
                ]
            )
        fmus = trace_fmus(fmus, settings.pedal_trace)
        parameters[PEDAL]["profile"] = TRACE.value
    period = overrides.get(CONTROLLER, {}).get(CONTROLLER_PERIOD_PARAMETER)
    controller_fmu = Path(fmus.get("FuzzyStartController", ""))
    if period is None and controller_fmu.is_file():
        period = _controller_period_s(controller_fmu)
    step = settings.step_size_s
    if step == COUPLING:
        if period is None:
            raise ConfigurationError(
                [f'step "{COUPLING}" needs the controller FMU (its sample period); none given']
            )
        step = coupling_step_s(period, settings.stop_time_s)
    return hmcvt_system(
        fmus,
        Experiment(stop_time_s=settings.stop_time_s, step_size_s=step),
        parameters=parameters,
        step_sizes_s={} if period is None else {CONTROLLER: period},
        name=f"hmcvt_start_pedal{round(100 * pedal)}",
    )


COUPLING_FLOOR_S = 0.001
"""The smallest coupling step taken [s]: below it a run needs an explicit step."""


def coupling_step_s(period_s: float, run_s: float) -> float:
    """Return the coupling step: the largest step dividing the controller period and the run.

    The period itself when it divides the run length (0.06 s into 30 s); else their
    common divisor in the master's nanosecond ticks (0.055 s, 30 s: 5 ms).

    Raises
    ------
    ConfigurationError
        If that divisor is below :data:`COUPLING_FLOOR_S` (0.0523 s into 30 s: 0.1 ms).
    """
    ticks = math.gcd(to_ticks(period_s, "controller period"), to_ticks(run_s, "run length"))
    step = ticks / TICKS_PER_SECOND
    if step < COUPLING_FLOOR_S:
        raise ConfigurationError(
            [
                f"no coupling step: the controller period {period_s!r} s and the run length "
                f"{run_s!r} s have no common step of at least {COUPLING_FLOOR_S:g} s (their "
                f"largest is {step:g} s); give a step (--step) that divides both"
            ]
        )
    return step


def run_start(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings | None = None,
    *,
    overrides: Overrides | None = None,
    label: str | None = None,
    pool: InstancePool | None = None,
) -> StudyResult:
    """Simulate one start and compute its metrics.

    Every output of the three FMUs is recorded.

    Parameters
    ----------
    fmus : mapping of str to Path
    pedal : float within [0, 1]
    settings : StudySettings or None
    overrides : mapping or None
        FMU parameter values by ``"component.variable"``, e.g.
        ``{"plant.vehicle_drawbar_force": 29150.0}`` (:func:`check_overrides`).
    label : str or None
        Name of the run in tables and plots; None: made from the pedal and the overrides.
    pool : InstancePool or None
        Run on the instances kept loaded by this pool (:class:`cosim.engine.pool.InstancePool`,
        bit-identical results); None: load the FMUs for this run and free them after.

    Returns
    -------
    StudyResult
    """
    checked = check_overrides(overrides)
    settings = settings or StudySettings()
    return _run_start(fmus, _check_pedal(pedal), settings, checked, label, pool)


def _run_start(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
    label: str | None,
    pool: InstancePool | None = None,
) -> StudyResult:
    system = _scenario_system(fmus, pedal, settings, overrides)
    run = simulate if pool is None else pool.simulate
    recording, stall = run_to_stall(run, system, settings.algorithm, settings.until)
    flat = {f"{i}.{n}": v for i, values in overrides.items() for n, v in values.items()}
    profile, parameters = pedal_profile(system, settings.pedal_trace)
    metrics = start_metrics(
        recording,
        pedal,
        PEDAL_STEP_TIME_S,
        strategy_name(overrides),
        stall,
        pedal_profile=profile,
        pedal_profile_parameters=parameters,
    )
    return StudyResult(
        pedal,
        recording,
        metrics,
        label if label is not None else default_label(pedal, flat),
        flat,
        provenance(system),
    )


_STALL = re.compile(r"engine stalled at t = ([-+0-9.eE]+) s")
"""What the plant FMU logs when its engine stalls: the instant located inside the step, in
full precision (hmcvt_plant.shifting)."""


def run_to_stall(
    run: Callable[..., np.ndarray], system: System, algorithm: str, until: str = "time"
) -> tuple[np.ndarray, float]:
    """Run the study's system; a stall of the plant's engine is an outcome, not an error.

    Parameters
    ----------
    run : callable
        :func:`cosim.engine.master.simulate` or :meth:`cosim.engine.pool.InstancePool.simulate`.
    system : System
    algorithm : str
    until : {"time", "complete"}
        ``complete``: end the run once the start is complete, the plant held in HM1 for
        :data:`cosim.study.settings.SETTLE_HOLD_S` (:data:`cosim.study.settings.UNTIL`).

    Returns
    -------
    recording : numpy.ndarray
        To the stop time (or the start's completion), or after a stall to the last macro
        step before it.
    stall_time_s : float
        The instant the engine stalled, as the plant located it inside its step [s]; nan
        without a stall.

    Raises
    ------
    CosimStepError
        For every other failure of an FMU call.
    """
    stop = None
    if until == "complete":
        stop = StopWhen((f"{PLANT}.{Plant.ports.transmission_range.name}",), _Settled())
    try:
        return run(system, algorithm=algorithm, until=stop), math.nan
    except CosimStepError as err:
        found = [t for line in err.log if math.isfinite(t := stall_instant(line))]
        if err.instance != PLANT or not found or err.recording is None:
            raise
        return err.recording, found[-1]


class _Settled:
    """The start is complete: the plant in HM1 for :data:`cosim.study.settings.SETTLE_HOLD_S`
    without a downshift."""

    def __init__(self) -> None:
        self.since = math.inf  # when HM1 began (inf: not in HM1)

    def __call__(self, t_s: float, hm1: int) -> bool:
        self.since = min(self.since, t_s) if hm1 == 1 else math.inf
        return t_s - self.since >= SETTLE_HOLD_S


def stall_instant(message: str) -> float:
    """Return the stall instant a plant message names [s]; nan if it reports no stall."""
    found = _STALL.search(message)
    return float(found.group(1)) if found else math.nan


def default_label(pedal: float, overrides: Mapping[str, object]) -> str:
    """Return ``"pedal 60 %"`` followed by the overrides (``", plant.vehicle_mass=7200"``)."""
    changes = "".join(
        f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in overrides.items()
    )
    return f"pedal {100 * pedal:g} %{changes}"


def run_study(
    fmus: Mapping[str, Path],
    pedals: Sequence[float] = PAPER_PEDALS,
    settings: StudySettings | None = None,
    *,
    workers: int = 1,
    overrides: Overrides | None = None,
) -> list[StudyResult]:
    """Run :func:`run_start` for each pedal opening.

    By default the runs go one after the other in the calling process, so a plain
    script or a notebook can call this without an ``if __name__ == "__main__":`` guard.
    With ``workers`` > 1 they are spread over that many spawned worker processes; that
    script then needs the guard. It pays off only when the runs outweigh the start-up
    of a worker: BENCHMARKS.md, "Starts in process and on workers", gives the walls of 3
    and 12 runs both ways and the CPU they were measured on (``bench/bench_master.py``).

    Parameters
    ----------
    fmus : mapping of str to Path
    pedals : sequence of float within [0, 1]
        All are checked before any run starts.
    settings : StudySettings or None
    workers : int, >= 1
        Number of processes; 1 runs in this process.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).

    Returns
    -------
    list of StudyResult
        In the order of ``pedals``.
    """
    checked = check_pedals(pedals)
    return _run_study(
        fmus, checked, settings or StudySettings(), workers, check_overrides(overrides)
    )


def _run_study(
    fmus: Mapping[str, Path],
    pedals: tuple[float, ...],
    settings: StudySettings,
    workers: int,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
) -> list[StudyResult]:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError([f"workers must be an integer >= 1, got {workers!r}"])
    if workers == 1 or len(pedals) == 1:
        return [_run_start(fmus, p, settings, overrides, None) for p in pedals]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(workers, len(pedals)), mp_context=context) as pool:
        futures = [
            pool.submit(_run_start, dict(fmus), p, settings, overrides, None) for p in pedals
        ]
        results = []
        for pedal, future in zip(pedals, futures, strict=True):
            try:
                results.append(future.result())
            except BrokenProcessPool as err:
                raise RunError(
                    f"the worker process of pedal {pedal} died (an FMU crashed the process); "
                    "run it alone with cosim.study.runs.run_start to see the FMU's log"
                ) from err
    return results
