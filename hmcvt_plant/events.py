"""Motion events of the physical model: breakaway and stop, located inside a sub-step."""

from collections.abc import Callable
from typing import Any

__all__ = ["locate", "substep"]

_LOCATE_ITERATIONS = 60


def substep(
    x: tuple[float, ...],
    u: tuple[float, ...],
    c: Any,
    mode: int,
    dt: float,
    step: Callable[..., tuple[float, ...]],
    surplus: Callable[[tuple[float, ...], Any], float],
) -> tuple[tuple[float, ...], int, float | None]:
    """Return the state, motion mode and breakaway after one RK4 sub-step with events.

    A stuck vehicle (mode 0) breaks away where ``surplus`` turns positive;
    a moving one stops where the motor speed reaches 0, and the rest of the sub-step
    starts stuck. Both instants are located (:func:`locate`), so the mode does not
    chatter.

    Parameters
    ----------
    x : tuple of 5 float
        State at the start, see :data:`hmcvt_plant.dynamics.STATE_NAMES` (SI).
    u : tuple of 2 float
        (pedal [1], sigma_cmd [1]), held over the sub-step.
    c : object
        The constants ``step`` and ``surplus`` take.
    mode : {0, 1, -1}
        Motion mode at the start (stuck, forward, backward).
    dt : float, > 0
        Sub-step [s].
    step, surplus : callable
        The RK4 step ``step(x, u, c, mode, h)`` and the breakaway surplus
        ``surplus(x, c)`` (:mod:`hmcvt_plant.shifting` passes the shift-capable model's,
        whose state starts with the same five, and
        :func:`hmcvt_plant.dynamics.breakaway_surplus`).

    Returns
    -------
    tuple of (tuple of 5 float, int, float or None)
        State (SI) and motion mode at the end; the time after the start at which the
        vehicle broke away [s], None if it did not.
    """
    if mode == 0:
        s0 = surplus(x, c)
        if s0 > 0.0:
            direction = _direction(x)
            return step(x, u, c, direction, dt), direction, 0.0
        x1 = step(x, u, c, 0, dt)
        s1 = surplus(x1, c)
        if s1 <= 0.0:
            return x1, 0, None
        theta = locate(lambda th: surplus(step(x, u, c, 0, th * dt), c), s0, s1)
        xb = step(x, u, c, 0, theta * dt)
        direction = _direction(xb)
        return step(xb, u, c, direction, (1.0 - theta) * dt), direction, theta * dt
    x1 = step(x, u, c, mode, dt)
    if x1[4] * mode > 0.0:
        return x1, mode, None
    # stopped inside the sub-step: locate w_m = 0, then stay stuck for the rest
    w0 = x[4] * mode

    def speed(th: float) -> float:
        return -step(x, u, c, mode, th * dt)[4] * mode

    theta = locate(speed, -w0, -x1[4] * mode) if w0 > 0.0 else 0.0
    xs = list(step(x, u, c, mode, theta * dt)) if theta > 0.0 else list(x)
    xs[4] = 0.0
    rest = (1.0 - theta) * dt
    if rest <= 0.0:
        return tuple(xs), 0, None
    xr, mode_r, broke = substep(tuple(xs), u, c, 0, rest, step, surplus)
    return xr, mode_r, None if broke is None else theta * dt + broke


def _direction(x: tuple[float, ...]) -> int:
    """Return the direction a breakaway takes: that of the pressure difference."""
    return 1 if x[3] >= 0.0 else -1


def locate(fun: Callable[[float], float], f0: float, f1: float) -> float:
    """Return theta in [0, 1] with fun(theta) = 0, given f0 = fun(0) <= 0 < f1 = fun(1).

    Illinois regula falsi: superlinear and always bracketed.
    """
    a, b, fa, fb = 0.0, 1.0, f0, f1
    side = 0
    theta = 1.0
    for _ in range(_LOCATE_ITERATIONS):
        theta = (a * fb - b * fa) / (fb - fa)
        if not a < theta < b:
            theta = 0.5 * (a + b)
        ft = fun(theta)
        if ft == 0.0:
            return theta
        if ft > 0.0:
            b, fb = theta, ft
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = theta, ft
            if side == -1:
                fb *= 0.5
            side = -1
        if b - a < 1e-15:
            break
    return b
