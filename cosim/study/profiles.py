"""The pedal profile of a run: the study's step, a profile's name and its tag in file names."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from cosim.engine.system import PEDAL, System
from cosim.study.settings import PEDAL_STEP_TIME_S
from hmcvt_plant.driver import (
    PROFILE_NAMES,
    STEP,
    PedalParams,
    default_pedal_params,
    pedal_params_from_flat,
    pedal_params_to_flat,
    profile_parameters,
)

__all__ = ["pedal_profile", "profile_of", "profile_tag", "study_step"]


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
    base: PedalParams, changes: Mapping[str, object]
) -> tuple[str, dict[str, float | int | list[float]]]:
    """Return the name and the parameters of the profile `base` changed by flat `changes`."""
    flat = pedal_params_to_flat(base)
    params = pedal_params_from_flat(flat | {k: v for k, v in changes.items() if k in flat})
    return PROFILE_NAMES[params.profile], profile_parameters(params)


def pedal_profile(system: System) -> tuple[str, dict[str, float | int | list[float]]]:
    """Return the name and the parameters of the pedal profile a study system plays.

    The name is one of ``hmcvt_plant.driver.PROFILE_NAMES`` (``step``, ``ramp``, ``pwl``,
    ``tipin``), the parameters those it uses (``hmcvt_plant.driver.profile_parameters``):
    the PedalSource defaults changed by the ``pedal`` component's start values.
    """
    return profile_of(default_pedal_params(), system.component(PEDAL).parameters)


def profile_tag(pedal: float, profile: str, parameters: Mapping[str, object]) -> str:
    """Return how a run's pedal profile is named in tables and file names.

    "" for the study's step from 0 to `pedal` at t = 0 (or an unknown profile, "");
    otherwise the profile's name (``hmcvt_plant.driver.PROFILE_NAMES``) and the openings
    it passes through [%] joined by "to": ``ramp0to60`` for a ramp from 0 to 0.6,
    ``tipin0to80to50``, ``step0to60`` for a step of another opening or time than the
    study's.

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
    openings = [v for k, v in parameters.items() if k.endswith("opening")]
    flat = [x for v in openings for x in (v if isinstance(v, list) else [v])]
    return profile + "to".join(f"{100 * x:.10g}" for x in flat)
