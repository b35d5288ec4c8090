"""Accelerator pedal profiles of the driver: step, ramp, table, tip-in, recorded trace."""

from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from hmcvt_plant.errors import ParameterError
from hmcvt_plant.trace import PedalTrace
from hmcvt_ports import Coded, Port, Ports, Validated, check, flatten, param, unflatten

__all__ = [
    "PIECEWISE_LINEAR",
    "PORTS",
    "PROFILE_NAMES",
    "PWL_MAX_POINTS",
    "RAMP",
    "STEP",
    "TIP_IN",
    "TRACE",
    "PedalParams",
    "PedalProfile",
    "Profile",
    "default_pedal_params",
    "pedal_params_from_flat",
    "pedal_params_to_flat",
    "profile_parameters",
]

#: Number of breakpoints of the piecewise-linear profile (FMI 2.0 has no arrays).
PWL_MAX_POINTS = 8


class Profile(Coded):
    """The shape of the pedal profile (``PedalParams.profile``)."""

    STEP = 0  #: a step at ``step_time``
    RAMP = 1  #: a ramp from ``ramp_start_time`` over ``ramp_rise_time``
    PIECEWISE_LINEAR = 2  #: the table ``pwl_time``, ``pwl_opening``
    TIP_IN = 3  #: press, hold, partial release
    TRACE = 4  #: a recorded trace (:class:`hmcvt_plant.trace.PedalTrace`), any number of rows


#: The profiles as module constants, in code order, as :mod:`signal` has them.
STEP, RAMP, PIECEWISE_LINEAR, TIP_IN, TRACE = Profile

PROFILE_NAMES = {
    STEP: "step",
    RAMP: "ramp",
    PIECEWISE_LINEAR: "pwl",
    TIP_IN: "tipin",
    TRACE: "trace",
}
"""The name of each profile code: the prefix of the parameters it uses."""

#: The output of :class:`PedalProfile`; the only place that names it.
PORTS = Ports(Port("pedal", "output", "Accelerator pedal opening", min=0.0, max=1.0))


@dataclass(frozen=True)
class PedalParams(Validated):
    """Parameters of the pedal profile; validated on construction.

    Parameters
    ----------
    profile : Profile, its code in {0, 1, 2, 3, 4} or its name
        0 = step, 1 = ramp, 2 = piecewise linear, 3 = tip-in, 4 = a recorded trace
        (its table is not a parameter: :class:`PedalProfile` takes it).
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

    _error = ParameterError

    profile: Profile = param(
        Profile.RAMP, "1", "Profile: 0 step, 1 ramp, 2 table, 3 tip-in, 4 trace"
    )
    initial_opening: float = param(0.0, "1", "Pedal opening before the profile acts", 0.0, 1.0)
    step_opening: float = param(0.6, "1", "Pedal opening after the step", 0.0, 1.0)
    step_time: float = param(1.0, "s", "Instant of the step", 0.0)
    ramp_opening: float = param(0.6, "1", "Pedal opening at the end of the ramp", 0.0, 1.0)
    ramp_start_time: float = param(1.0, "s", "Start of the ramp", 0.0)
    ramp_rise_time: float = param(2.0, "s", "Rise time of the ramp (0 = step)", 0.0)
    pwl_points: int = param(6, "1", "Breakpoints used by the table", 2, PWL_MAX_POINTS, kind=int)
    pwl_time: tuple[float, ...] = param(
        (0.0, 1.0, 3.0, 6.0, 7.0, 9.0, 11.0, 12.0), "s", "Table breakpoint time", 0.0
    )
    pwl_opening: tuple[float, ...] = param(
        (0.0, 0.0, 0.5, 0.5, 0.9, 0.2, 0.0, 0.0), "1", "Table pedal opening", 0.0, 1.0
    )
    tipin_opening: float = param(0.8, "1", "Tip-in: opening pressed to", 0.0, 1.0)
    tipin_start_time: float = param(1.0, "s", "Tip-in: start of the press", 0.0)
    tipin_rise_time: float = param(0.3, "s", "Tip-in: duration of the press (0 = step)", 0.0)
    tipin_hold_time: float = param(2.0, "s", "Tip-in: time the pressed opening is held", 0.0)
    tipin_release_opening: float = param(
        0.5, "1", "Tip-in: opening after the partial release", 0.0, 1.0
    )
    tipin_release_time: float = param(
        0.5, "s", "Tip-in: duration of the partial release (0 = step)", 0.0
    )

    def _check(self) -> None:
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


def profile_parameters(
    p: PedalParams, trace: PedalTrace | None = None
) -> dict[str, float | int | str | list[float]]:
    """Return the parameters the selected profile uses, by field name.

    ``initial_opening`` (except for the tables, which start at their first point) and the
    fields named after the profile (:data:`PROFILE_NAMES`); the table's breakpoints as
    lists of its ``pwl_points`` used points. The trace profile uses no field; with its
    `trace`, it lists ``trace_name``, ``trace_points`` (the rows) and ``trace_sha256``
    (:attr:`hmcvt_plant.trace.PedalTrace.digest`).
    """
    name = PROFILE_NAMES[p.profile]
    found: dict[str, float | int | str | list[float]] = {}
    if p.profile == TRACE:
        if trace is not None:
            found |= {"trace_name": trace.name, "trace_points": len(trace.time_s)}
            found["trace_sha256"] = trace.digest
        return found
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
    return flatten(p)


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
    return unflatten(PedalParams, flat, "pedal", complete=True)


class PedalProfile:
    """Pedal opening as a function of time; library object of PedalSource.

    Follows the simulation-object shape of docs/conventions.md: `step`
    advances the time, `outputs()` gives the opening (:data:`PORTS`) at it.

    Parameters
    ----------
    params : PedalParams
    start_time_s : float
        Time of the initial output [s].
    trace : PedalTrace or None
        The recorded trace the profile :data:`TRACE` plays (required for it; ignored by
        the others).
    """

    #: The output (:data:`PORTS`).
    ports = PORTS

    def __init__(
        self, params: PedalParams, start_time_s: float = 0.0, trace: PedalTrace | None = None
    ) -> None:
        if not isinstance(params, PedalParams):
            raise ParameterError(f"params must be PedalParams, got {type(params).__name__}")
        if trace is not None and not isinstance(trace, PedalTrace):
            raise ParameterError(f"trace must be a PedalTrace or None, got {type(trace).__name__}")
        if params.profile == TRACE and trace is None:
            raise ParameterError(
                "profile 4 (trace) plays a recorded pedal trace, and none was given "
                "(hmcvt_plant.trace.read_pedal_trace reads one from CSV)"
            )
        self.params, self.trace = params, trace
        self.start_time_s = check("start_time_s", start_time_s, "s", error=ParameterError)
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
        if p.profile == TRACE:
            return self.trace.value(t_s)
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
        check("t_s", t_s, "s", error=ParameterError)
        check("h_s", h_s, "s", 0.0, error=ParameterError)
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
        self._time_s = check("time_s", state["time_s"], "s", error=ParameterError)
