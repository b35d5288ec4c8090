"""Stick, slip and motion events of the shift-capable model, located inside the sub-steps."""

import math
from collections.abc import Callable

from hmcvt_plant import clutch, events
from hmcvt_plant.dynamics import breakaway_surplus
from hmcvt_plant.errors import PlantError
from hmcvt_plant.run_metrics import RunMetrics
from hmcvt_plant.transmission import (
    LOCKED,
    Mode,
    Solution,
    TransmissionConstants,
    evaluate,
    is_hm0,
    jerk,
    project,
    rk4,
    slips,
    vehicle_motion,
)

__all__ = ["advance", "begin"]

#: A command change this close to a sub-step boundary [s] takes effect at the boundary.
_TOLERANCE = 1.0e-9
#: Mode changes allowed inside one sub-step before the plant refuses (chattering).
_MAX_EVENTS = 40
_P0, _P1 = 6, 7

State = tuple[float, ...]


def advance(
    t_s: float,
    h_s: float,
    x: State,
    mode: Mode,
    u: tuple[float, float],
    lines: tuple[clutch.DeadTime, clutch.DeadTime],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> tuple[State, Mode]:
    """Return the state and mode after a communication step (lines, metrics updated).

    ceil(h_s / max_step) equal sub-steps; a sub-step is split where a delayed pressure
    command takes effect, and again at every located event.

    Parameters
    ----------
    t_s, h_s : float
        Start and length of the step [s].
    x : tuple of float
        State (:data:`hmcvt_plant.transmission.STATE_NAMES`).
    mode : Mode
    u : tuple of 2 float
        (pedal, sigma_cmd), held.
    lines : tuple of 2 DeadTime
        The commands of c0 and c1 on their way through the dead time.
    metrics : RunMetrics
    k : TransmissionConstants

    Raises
    ------
    PlantError
        When the engine stalls or the modes chatter.
    """
    p = k.base.p
    n = max(1, math.ceil(h_s / p.numerics.max_step - 1e-9))
    dt = h_s / n
    for j in range(n):
        start = t_s + j * dt
        t0, remaining = start, dt
        while remaining > 0.0:
            for line in lines:
                line.advance(t0 + _TOLERANCE)
            change = min(line.next_change() for line in lines)
            part = remaining
            if change < start + dt - _TOLERANCE:
                part = change - t0
            uu = (u[0], u[1], lines[0].effective, lines[1].effective)
            x, mode = _segment(t0, part, x, mode, uu, metrics, k)
            t0, remaining = t0 + part, remaining - part
            if part == dt:
                break
    return x, mode


def _runner(
    hm0: bool, mode: Mode, uu: tuple[float, ...], k: TransmissionConstants
) -> Callable[[State, float], tuple[State, Mode, float | None]]:
    """Return run(x, h) -> (x, mode, breakaway): one integration step of the mode's dynamics.

    ``breakaway`` is the time after the start at which the vehicle broke away inside
    the step (HM0 locates it there), None if it did not.
    """
    if not hm0:
        return lambda x, h: (rk4(x, uu, k, mode, h), mode, None)

    def step(x: State, u: tuple[float, ...], c: object, vehicle: int, h: float) -> State:
        return rk4(x, u, k, Mode(LOCKED, mode.c1, vehicle), h)

    def surplus(x: State, c: object) -> float:
        return breakaway_surplus(x, k.base, k.motor_load(x))

    def run(x: State, h: float) -> tuple[State, Mode, float | None]:
        x1, vehicle, broke = events.substep(x, uu, k, mode.vehicle, h, step, surplus)
        m1 = Mode(LOCKED, mode.c1, vehicle)
        return project(x1, k, m1), m1, broke

    return run


#: The last (constants, state, mode, inputs) evaluated and its Solution: the state at the
#: end of one integration step is evaluated for its events, its metrics and the next start.
_LAST: list = [None, None, None, None, None]


def _solution(x: State, mode: Mode, uu: tuple[float, ...], k: TransmissionConstants) -> Solution:
    """Return :func:`evaluate` at ``t_rel`` 0 (a pure function, the last result kept)."""
    last = _LAST
    if not (last[0] is k and last[1] == x and last[2] == mode and last[3] == uu):
        last[:] = [k, x, mode, uu, evaluate(0.0, x, uu, k, mode)]
    return last[4]


def _event_value(
    kind: str, x: State, mode: Mode, uu: tuple[float, ...], k: TransmissionConstants
) -> float:
    """Return the event function of ``kind`` (positive once the event has happened)."""
    if kind in ("lock0", "lock1"):
        j = int(kind[-1])
        return -mode[j] * slips(x, k)[j]
    if kind == "stop":
        return -mode.vehicle * x[5]
    sol = _solution(x, mode, uu, k)
    if kind == "break0":
        return abs(sol.c0_torque) - sol.c0_capacity
    if kind == "break1":
        return abs(sol.c1_torque) - sol.c1_capacity
    return abs(sol.holding) - k.output_load(x)  # "breakaway"


def _kinds(
    hm0: bool, mode: Mode, x: State, x1: State, uu: tuple[float, ...], k: TransmissionConstants
) -> list[str]:
    """Return the located events a mode watches."""
    if hm0:
        return ["break0"]
    kinds = []
    for j, kiss in ((0, k.kiss0), (1, k.kiss1)):
        if mode[j] == LOCKED:
            kinds.append(f"break{j}")
        elif max(x[_P0 + j], x1[_P0 + j], uu[2 + j]) > kiss:
            kinds.append(f"lock{j}")
    kinds.append("breakaway" if mode.vehicle == 0 else "stop")
    return kinds


def _crossings(
    hm0: bool,
    x: State,
    mode: Mode,
    uu: tuple[float, ...],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> list[tuple[float, str]]:
    """Return (time after the start, kind) of the pressure crossings that are events."""
    p = k.base.p
    out = []
    if (hm0 or not metrics.started) and x[_P1] <= k.kiss1 < uu[3]:
        out.append((clutch.pressure_crossing(x[_P1], uu[3], k.kiss1, p.c1), "kiss1"))
    if metrics.in_shift and mode.c1 == LOCKED and x[_P0] > k.kiss0 >= uu[2]:
        out.append((clutch.pressure_crossing(x[_P0], uu[2], k.kiss0, p.c0), "unkiss0"))
    return out


def _sample(
    time_s: float,
    x: State,
    mode: Mode,
    uu: tuple[float, ...],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> float:
    """Sample the metrics at a state at ``time_s``; return its acceleration [m/s^2]."""
    sol = _solution(x, mode, uu, k)
    v, d = k.base.p.vehicle, k.base.p.driveline
    a = v.wheel_radius / d.final_drive_ratio * sol.rates[5]
    j = 0.0
    if metrics.in_shift:
        j = jerk(0.0, x, uu, k, mode, sol.rates)
    elif metrics.in_start:
        j = vehicle_motion(x, uu, k, mode, sol)[2]  # the vehicle_jerk output's formula
    metrics.sample(time_s, a, sol.c0_torque + sol.c1_torque, x[0], j, x[3])
    return a


def begin(
    t_s: float,
    x: State,
    mode: Mode,
    u: tuple[float, ...],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> None:
    """Take the metrics' first sample: the state ``x`` at the run's start ``t_s``."""
    metrics.begin(t_s, x[0], x[3])
    _sample(t_s, x, mode, u, metrics, k)


def _sign(value: float) -> int:
    return 1 if value > 0.0 else -1


def _transition(
    kind: str,
    time_s: float,
    x: State,
    mode: Mode,
    uu: tuple[float, ...],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> tuple[State, Mode]:
    """Return the state and mode after the event ``kind`` at ``time_s``."""
    if kind in ("break0", "break1"):
        j = int(kind[-1])
        sol = evaluate(0.0, x, uu, k, mode)
        mode = mode._replace(**{f"c{j}": _sign((sol.c0_torque, sol.c1_torque)[j])})
        if j == 0:
            metrics.c0_unlock_time = time_s
    elif kind in ("lock0", "lock1"):
        j = int(kind[-1])
        trial = mode._replace(**{f"c{j}": LOCKED})
        if trial.c0 == trial.c1 == LOCKED and trial.vehicle == 0:
            raise PlantError(f"engine stalled at t = {time_s!r} s: both clutches locked at rest")
        xp = project(x, k, trial)
        sol = evaluate(0.0, xp, uu, k, trial)
        torque, cap = (
            (sol.c0_torque, sol.c0_capacity) if j == 0 else (sol.c1_torque, sol.c1_capacity)
        )
        if abs(torque) <= cap:
            x, mode = xp, trial
            if j == 1:
                metrics.c1_lock_time = time_s
            if j == 1 and metrics.in_shift and x[_P0] <= k.kiss0:
                metrics.end(time_s)
        else:
            mode = mode._replace(**{f"c{j}": _sign(torque)})
    elif kind == "breakaway":
        mode = mode._replace(vehicle=_sign(evaluate(0.0, x, uu, k, mode).holding))
        x = project(x, k, mode)
        metrics.breakaway(time_s)
    elif kind == "stop":
        mode = mode._replace(vehicle=0)
        x = project(x, k, mode)
    elif kind == "kiss1":
        x = (*x[:_P1], k.kiss1, *x[_P1 + 1 :])
        if not metrics.started:
            sol = evaluate(0.0, x, uu, k, mode)
            metrics.start(time_s, sol.c0_torque + sol.c1_torque, x[0])
    else:  # "unkiss0"
        x = (*x[:_P0], k.kiss0, *x[_P0 + 1 :])
        metrics.end(time_s)
    return x, mode


def _segment(
    t0: float,
    length: float,
    x: State,
    mode: Mode,
    uu: tuple[float, ...],
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> tuple[State, Mode]:
    """Integrate a piece of a sub-step with its inputs held, events located inside."""
    for _ in range(_MAX_EVENTS):
        for _settle in range(4):  # an event due at the start happens at once
            hm0 = is_hm0(mode, x, uu, k)
            due = [kind for kind in ("break0", "break1", "breakaway") if _due(kind, hm0, mode)]
            kind = next((kd for kd in due if _event_value(kd, x, mode, uu, k) > 0.0), None)
            if kind is None:
                break
            before = _sample(t0, x, mode, uu, metrics, k)
            x, mode = _transition(kind, t0, x, mode, uu, metrics, k)
            metrics.jump(before, _sample(t0, x, mode, uu, metrics, k))
        hm0 = is_hm0(mode, x, uu, k)
        run = _runner(hm0, mode, uu, k)
        x1, mode1, broke = run(x, length)
        found = [
            (th / length, kd) for th, kd in _crossings(hm0, x, mode, uu, metrics, k) if th < length
        ]
        for kind in _kinds(hm0, mode, x, x1, uu, k):
            g0 = _event_value(kind, x, mode, uu, k)
            g1 = _event_value(kind, x1, mode1, uu, k)
            if g0 <= 0.0 < g1:
                fun = _along(kind, run, x, length, uu, k)
                found.append((events.locate(fun, g0, g1), kind))
        if not found:
            _check_stall(t0, length, x, x1, run, k)
            _moved(t0, broke, metrics)
            _sample(t0 + length, x1, mode1, uu, metrics, k)
            return x1, mode1
        theta, kind = min(found)
        xt, mt, broke = run(x, theta * length)
        time_s = t0 + theta * length
        _check_stall(t0, theta * length, x, xt, run, k)
        _moved(t0, broke, metrics)
        before = _sample(time_s, xt, mt, uu, metrics, k)
        x, mode = _transition(kind, time_s, xt, mt, uu, metrics, k)
        metrics.jump(before, _sample(time_s, x, mode, uu, metrics, k))
        t0, length = time_s, length * (1.0 - theta)
        if length <= 0.0:
            return x, mode
    raise PlantError(
        f"more than {_MAX_EVENTS} clutch or motion events in one sub-step at t = {t0:.6g} s "
        "(the modes chatter; lower numerics_max_step)"
    )


def _along(
    kind: str,
    run: Callable[[State, float], tuple[State, Mode]],
    x: State,
    length: float,
    uu: tuple[float, ...],
    k: TransmissionConstants,
) -> Callable[[float], float]:
    """Return theta -> the event function of ``kind`` after theta * length from ``x``."""
    return lambda th: _event_value(kind, *run(x, th * length)[:2], uu, k)


def _moved(t0: float, broke: float | None, metrics: RunMetrics) -> None:
    """Record a breakaway located inside an integration step that started at ``t0``."""
    if broke is not None:
        metrics.breakaway(t0 + broke)


def _check_stall(
    t0: float,
    length: float,
    x: State,
    x1: State,
    run: Callable[[State, float], tuple[State, Mode, float | None]],
    k: TransmissionConstants,
) -> None:
    """Raise PlantError if the engine fell below its stall speed in the step ``x -> x1``.

    The instant is located inside the step (:func:`hmcvt_plant.events.locate`) and given
    in full precision: a host reads the stall time from the message.
    """
    stall = k.base.p.engine.stall_speed
    if x1[0] >= stall:
        return
    theta = 0.0
    if x[0] >= stall and math.isfinite(x1[0]):

        def below(th: float) -> float:
            return stall - run(x, th * length)[0][0]

        theta = events.locate(below, stall - x[0], stall - x1[0])
    raise PlantError(
        f"engine stalled at t = {t0 + theta * length!r} s: engine_speed fell below "
        f"engine_stall_speed {stall!r} rad/s"
    )


def _due(kind: str, hm0: bool, mode: Mode) -> bool:
    """Return True if an event of ``kind`` can be due at the start in this mode."""
    if kind == "break0":
        return mode.c0 == LOCKED
    if kind == "break1":
        return mode.c1 == LOCKED
    return not hm0 and mode.vehicle == 0
