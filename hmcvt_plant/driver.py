"""Accelerator pedal profiles of the driver: step, ramp, table, tip-in."""

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from hmcvt_plant.errors import ParameterError
from hmcvt_plant.params import _par
from hmcvt_ports import Port, Ports

__all__ = [
    "PIECEWISE_LINEAR",
    "PORTS",
    "PROFILE_NAMES",
    "PWL_MAX_POINTS",
    "RAMP",
    "STEP",
    "TIP_IN",
    "PedalParams",
    "PedalProfile",
    "default_pedal_params",
    "pedal_params_from_flat",
    "pedal_params_to_flat",
    "profile_parameters",
]

#: Number of breakpoints of the piecewise-linear profile (FMI 2.0 has no arrays).
PWL_MAX_POINTS = 8

STEP, RAMP, PIECEWISE_LINEAR, TIP_IN = 0, 1, 2, 3

PROFILE_NAMES = {STEP: "step", RAMP: "ramp", PIECEWISE_LINEAR: "pwl", TIP_IN: "tipin"}
"""The name of each profile code: the prefix of the parameters it uses."""

#: The output of :class:`PedalProfile`; the only place that names it.
PORTS = Ports(Port("pedal", "output", "Accelerator pedal opening", min=0.0, max=1.0))


@dataclass(frozen=True)
class PedalParams:
    """Parameters of the pedal profile; validated on construction.

    Parameters
    ----------
    profile : int in {0, 1, 2, 3}
        0 = step, 1 = ramp, 2 = piecewise linear, 3 = tip-in.
    initial_opening : float within [0, 1]
        Opening before the step, the ramp or the tip-in.
    step_opening, step_time : float
        Opening [0, 1] after the step and step instant [s], >= 0.
    ramp_opening, ramp_start_time, ramp_rise_time : float
        Final opening [0, 1], start [s] and rise time [s] of the ramp;
        a rise time of 0 is a step at the start time.
    pwl_points : int within [2, PWL_MAX_POINTS]
        Number of breakpoints used by the piecewise-linear profile.
    pwl_time, pwl_opening : tuple of PWL_MAX_POINTS floats
        Breakpoints [s] (strictly increasing over the used points) and
        openings [0, 1]; constant before the first and after the last point.
    tipin_opening, tipin_start_time, tipin_rise_time : float
        Tip-in: the pedal is pressed from the initial opening to
        ``tipin_opening`` [0, 1], starting at ``tipin_start_time`` [s], >= 0,
        over ``tipin_rise_time`` [s], >= 0 (0 = a step).
    tipin_hold_time : float, >= 0
        How long the tip-in opening is held [s].
    tipin_release_opening, tipin_release_time : float
        Then the pedal is partly released to ``tipin_release_opening`` [0, 1],
        below ``tipin_opening``, over ``tipin_release_time`` [s], >= 0, and held.
    """

    profile: int = _par(RAMP, "1", "Profile: 0 step, 1 ramp, 2 table, 3 tip-in", 0, 3)
    initial_opening: float = _par(0.0, "1", "Pedal opening before the profile acts", 0.0, 1.0)
    step_opening: float = _par(0.6, "1", "Pedal opening after the step", 0.0, 1.0)
    step_time: float = _par(1.0, "s", "Instant of the step", 0.0)
    ramp_opening: float = _par(0.6, "1", "Pedal opening at the end of the ramp", 0.0, 1.0)
    ramp_start_time: float = _par(1.0, "s", "Start of the ramp", 0.0)
    ramp_rise_time: float = _par(2.0, "s", "Rise time of the ramp (0 = step)", 0.0)
    pwl_points: int = _par(6, "1", "Breakpoints used by the table", 2, PWL_MAX_POINTS)
    pwl_time: tuple[float, ...] = _par(
        (0.0, 1.0, 3.0, 6.0, 7.0, 9.0, 11.0, 12.0), "s", "Table breakpoint time", 0.0
    )
    pwl_opening: tuple[float, ...] = _par(
        (0.0, 0.0, 0.5, 0.5, 0.9, 0.2, 0.0, 0.0), "1", "Table pedal opening", 0.0, 1.0
    )
    tipin_opening: float = _par(0.8, "1", "Tip-in: opening pressed to", 0.0, 1.0)
    tipin_start_time: float = _par(1.0, "s", "Tip-in: start of the press", 0.0)
    tipin_rise_time: float = _par(0.3, "s", "Tip-in: duration of the press (0 = step)", 0.0)
    tipin_hold_time: float = _par(2.0, "s", "Tip-in: time the pressed opening is held", 0.0)
    tipin_release_opening: float = _par(
        0.5, "1", "Tip-in: opening after the partial release", 0.0, 1.0
    )
    tipin_release_time: float = _par(
        0.5, "s", "Tip-in: duration of the partial release (0 = step)", 0.0
    )

    def __post_init__(self) -> None:
        for f in fields(self):
            values = getattr(self, f.name)
            for i, value in enumerate(values if isinstance(values, tuple) else (values,), 1):
                name = f"{f.name}_{i}" if isinstance(values, tuple) else f.name
                _check(name, value, f.metadata, int if f.type is int else float)
        for name in ("pwl_time", "pwl_opening"):
            if len(getattr(self, name)) != PWL_MAX_POINTS:
                raise ParameterError(
                    f"{name} must have {PWL_MAX_POINTS} entries, got {len(getattr(self, name))}"
                )
        if not self.tipin_release_opening < self.tipin_opening:
            raise ParameterError(
                "tipin_release_opening must be below tipin_opening "
                f"({self.tipin_opening!r}) for a partial release, got "
                f"{self.tipin_release_opening!r}"
            )
        used = self.pwl_time[: self.pwl_points]
        for i in range(1, len(used)):
            if not used[i] > used[i - 1]:
                raise ParameterError(
                    f"pwl_time_{i + 1} must be > pwl_time_{i} = {used[i - 1]!r} s, got {used[i]!r}"
                )


def _check(name: str, value: Any, meta: Mapping[str, Any], kind: type) -> None:
    """Raise ParameterError unless `value` is a finite `kind` within its range."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if kind is int and value != int(value):
        raise ParameterError(f"{name} must be an integer, got {value!r}")
    low, high = meta.get("min", -math.inf), meta.get("max", math.inf)
    if not (math.isfinite(value) and low <= value <= high):
        raise ParameterError(
            f"{name} must be within [{low:g}, {high:g}] [{meta['unit']}], got {value!r}"
        )


def _fraction(t_s: float, start_s: float, duration_s: float) -> float:
    """Return 0 before ``start_s``, 1 after ``start_s + duration_s``, linear between."""
    if duration_s == 0.0:
        return 1.0 if t_s >= start_s else 0.0
    return min(1.0, max(0.0, (t_s - start_s) / duration_s))


def _blend(y0: float, y1: float, frac: float) -> float:
    """Return y0 + (y1 - y0) frac, exactly y0 at 0 and y1 at 1."""
    if frac >= 1.0:
        return float(y1)
    return float(y0) if frac <= 0.0 else y0 + (y1 - y0) * frac


def profile_parameters(p: PedalParams) -> dict[str, float | int | list[float]]:
    """Return the parameters the selected profile uses, by field name.

    ``initial_opening`` (except for the table, which starts at its first point) and the
    fields named after the profile (:data:`PROFILE_NAMES`); the table's breakpoints as
    lists of its ``pwl_points`` used points.
    """
    name = PROFILE_NAMES[p.profile]
    found: dict[str, float | int | list[float]] = {}
    if p.profile != PIECEWISE_LINEAR:
        found["initial_opening"] = p.initial_opening
    for f in fields(p):
        if f.name.startswith(f"{name}_"):
            value = getattr(p, f.name)
            found[f.name] = list(value[: p.pwl_points]) if isinstance(value, tuple) else value
    return found


def default_pedal_params() -> PedalParams:
    """Return the default profile: ramp 0 -> 0.6 from 1 s over 2 s."""
    return PedalParams()


def pedal_params_to_flat(p: PedalParams) -> dict[str, float | int]:
    """Return the flat FMU parameters of a pedal profile.

    Parameters
    ----------
    p : PedalParams

    Returns
    -------
    dict of str to float or int
        Field names; the tables as ``pwl_time_1`` ... ``pwl_opening_8`` ([s], [1]).
    """
    flat: dict[str, float | int] = {}
    for f in fields(p):
        value = getattr(p, f.name)
        if isinstance(value, tuple):
            flat.update({f"{f.name}_{i}": v for i, v in enumerate(value, 1)})
        else:
            flat[f.name] = value
    return flat


def pedal_params_from_flat(flat: Mapping[str, float | int]) -> PedalParams:
    """Return validated PedalParams from flat FMU parameters.

    Parameters
    ----------
    flat : mapping of str to float or int
        Every name of :func:`pedal_params_to_flat`, times [s], openings [1].

    Returns
    -------
    PedalParams

    Raises
    ------
    ParameterError
        If a name is missing or unknown, or a value is out of range.
    """
    expected = pedal_params_to_flat(default_pedal_params())
    missing, unknown = set(expected) - set(flat), set(flat) - set(expected)
    if missing or unknown:
        raise ParameterError(
            f"pedal parameters: missing {sorted(missing)}, unknown {sorted(unknown)}"
        )
    kwargs: dict[str, Any] = {}
    for f in fields(PedalParams):
        if f.type is int:
            _check(f.name, flat[f.name], f.metadata, int)
            kwargs[f.name] = int(flat[f.name])
        elif f.type is float:
            kwargs[f.name] = flat[f.name]
        else:
            kwargs[f.name] = tuple(flat[f"{f.name}_{i}"] for i in range(1, PWL_MAX_POINTS + 1))
    return PedalParams(**kwargs)


class PedalProfile:
    """Pedal opening as a function of time; library object of PedalSource.

    Follows the simulation-object shape of docs/conventions.md: `step`
    advances the time, `outputs()` gives the opening (:data:`PORTS`) at it.

    Parameters
    ----------
    params : PedalParams
    start_time_s : float
        Time of the initial output [s].
    """

    #: The output (:data:`PORTS`).
    ports = PORTS

    def __init__(self, params: PedalParams, start_time_s: float = 0.0) -> None:
        if not isinstance(params, PedalParams):
            raise ParameterError(f"params must be PedalParams, got {type(params).__name__}")
        _check("start_time_s", start_time_s, {"unit": "s"}, float)
        self.params = params
        self.start_time_s = float(start_time_s)
        self._time_s = self.start_time_s

    def value(self, t_s: float) -> float:
        """Return the pedal opening at time ``t_s`` [s] (within [0, 1])."""
        p, y0 = self.params, self.params.initial_opening
        if p.profile == STEP:
            return _blend(y0, p.step_opening, _fraction(t_s, p.step_time, 0.0))
        if p.profile == RAMP:
            return _blend(y0, p.ramp_opening, _fraction(t_s, p.ramp_start_time, p.ramp_rise_time))
        if p.profile == PIECEWISE_LINEAR:
            n = p.pwl_points
            return float(np.interp(t_s, p.pwl_time[:n], p.pwl_opening[:n]))
        release_start = p.tipin_start_time + p.tipin_rise_time + p.tipin_hold_time
        release = _fraction(t_s, release_start, p.tipin_release_time)
        if release > 0.0:
            return _blend(p.tipin_opening, p.tipin_release_opening, release)
        return _blend(y0, p.tipin_opening, _fraction(t_s, p.tipin_start_time, p.tipin_rise_time))

    def reset(self) -> None:
        """Return to the start time."""
        self._time_s = self.start_time_s

    def step(self, t_s: float, h_s: float, inputs: Mapping[str, float] | None = None) -> None:
        """Advance from ``t_s`` to ``t_s + h_s``.

        Parameters
        ----------
        t_s : float
            Step start [s].
        h_s : float, >= 0
            Step size [s].
        inputs : mapping or None
            Must be empty: the profile has no inputs.
        """
        if inputs:
            raise ParameterError(f"PedalProfile has no inputs, got {sorted(inputs)}")
        _check("t_s", t_s, {"unit": "s"}, float)
        _check("h_s", h_s, {"unit": "s", "min": 0.0}, float)
        self._time_s = t_s + h_s

    def outputs(self) -> dict[str, float]:
        """Return ``{"pedal": opening [1]}`` at the end of the last step."""
        return {"pedal": self.value(self._time_s)}

    def get_state(self) -> dict[str, float]:
        """Return the complete state (the current time)."""
        return {"time_s": self._time_s}

    def set_state(self, state: Mapping[str, float]) -> None:
        """Restore a state from :meth:`get_state`.

        Parameters
        ----------
        state : mapping
            ``{"time_s": time [s]}``.
        """
        _check("time_s", state["time_s"], {"unit": "s"}, float)
        self._time_s = float(state["time_s"])
