"""The pedal profile of a run: the study's step, a trace's FMU, a profile's name and tag."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from cosim.engine.system import PEDAL, STUDY_INSTANCES, System
from cosim.study.settings import PEDAL_STEP_TIME_S
from fmus.trace_copy import pedal_trace_copy
from hmcvt_plant.driver import (
    PROFILE_NAMES,
    STEP,
    TRACE,
    PedalParams,
    default_pedal_params,
    pedal_params_from_flat,
    pedal_params_to_flat,
    profile_parameters,
)
from hmcvt_plant.trace import PedalTrace

__all__ = ["pedal_profile", "profile_of", "profile_tag", "study_step", "trace_fmus"]

_COPIES: dict[tuple, Path] = {}  # (FMU path, its mtime and size, trace digest) -> the copy
_FOLDER: list[tempfile.TemporaryDirectory] = []  # the copies' folder, removed at exit


def trace_fmus(fmus: Mapping[str, Path], trace: PedalTrace) -> dict[str, Path]:
    """Return `fmus` with the pedal source replaced by its copy playing `trace`.

    The copy (:func:`fmus.trace_copy.pedal_trace_copy`) is written once per process, FMU
    and trace into a temporary folder that is removed when the process ends.
    """
    model = STUDY_INSTANCES[PEDAL]
    source = Path(fmus[model])
    stat = source.stat()
    key = (str(source.resolve()), stat.st_mtime_ns, stat.st_size, trace.digest)
    if key not in _COPIES:
        if not _FOLDER:
            _FOLDER.append(tempfile.TemporaryDirectory(prefix="hmcvt_pedal_traces_"))
        _COPIES[key] = pedal_trace_copy(source, trace, _FOLDER[0].name)
    return {**fmus, model: _COPIES[key]}


def study_step(pedal: float) -> PedalParams:
    """Return the study's pedal: a step from 0 to `pedal` at :data:`PEDAL_STEP_TIME_S`."""
    return replace(
        default_pedal_params(),
        profile=STEP,
        initial_opening=0.0,
        step_opening=pedal,
        step_time=PEDAL_STEP_TIME_S,
    )


def profile_of(
    base: PedalParams, changes: Mapping[str, object], trace: PedalTrace | None = None
) -> tuple[str, dict[str, float | int | str | list[float]]]:
    """Return the name and the parameters of the profile `base` changed by flat `changes`.

    With a `trace` the profile is the trace (``profile = 4``), whatever `changes` say.
    """
    flat = pedal_params_to_flat(base)
    given = {k: v for k, v in changes.items() if k in flat}
    if trace is not None:
        given["profile"] = TRACE.value
    params = pedal_params_from_flat(flat | given)
    return PROFILE_NAMES[params.profile], profile_parameters(params, trace)


def pedal_profile(
    system: System, trace: PedalTrace | None = None
) -> tuple[str, dict[str, float | int | str | list[float]]]:
    """Return the name and the parameters of the pedal profile a study system plays.

    The name is one of ``hmcvt_plant.driver.PROFILE_NAMES`` (``step``, ``ramp``, ``pwl``,
    ``tipin``, ``trace``), the parameters those it uses
    (``hmcvt_plant.driver.profile_parameters``): the PedalSource defaults changed by the
    ``pedal`` component's start values; `trace` is the one its pedal source plays.
    """
    return profile_of(default_pedal_params(), system.component(PEDAL).parameters, trace)


def profile_tag(pedal: float, profile: str, parameters: Mapping[str, object]) -> str:
    """Return how a run's pedal profile is named in tables and file names.

    "" for the study's step from 0 to `pedal` at t = 0 (or an unknown profile, "");
    otherwise the profile's name (``hmcvt_plant.driver.PROFILE_NAMES``) and the openings
    it passes through [%] joined by "to": ``ramp0to60`` for a ramp from 0 to 0.6,
    ``tipin0to80to50``, ``step0to60`` for a step of another opening or time than the
    study's; a recorded trace is ``trace-`` and its name (``trace-drive1`` for
    ``drive1.csv``).

    Parameters
    ----------
    pedal : float
        The run's pedal opening (``--pedal``) [1].
    profile : str
        The profile's name (:class:`cosim.study.metrics.StartMetrics` ``pedal_profile``).
    parameters : mapping
        Its parameters (``hmcvt_plant.driver.profile_parameters``).
    """
    if not profile or (
        profile == PROFILE_NAMES[STEP] and dict(parameters) == profile_parameters(study_step(pedal))
    ):
        return ""
    if profile == PROFILE_NAMES[TRACE]:
        return f"{profile}-{parameters.get('trace_name', '')}".rstrip("-")
    openings = [v for k, v in parameters.items() if k.endswith("opening")]
    flat = [x for v in openings for x in (v if isinstance(v, list) else [v])]
    return profile + "to".join(f"{100 * x:.10g}" for x in flat)
