"""A tight solve_ivp reference of the physical plant's own ODE (tests and bench/)."""

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from hmcvt_plant import engine
from hmcvt_plant.dynamics import ModelConstants, breakaway_surplus, derivatives

__all__ = ["SCALE", "SEGMENT_S", "load_torque", "reference_solve_ivp", "staircase"]

SCALE = np.array([100.0, 100.0, 1.0, 1.0e7, 100.0, 10.0])
"""Typical magnitude of each state (STATE_NAMES, SI): atol = 1e-12 * SCALE."""
SEGMENT_S = 0.5
"""The reference integrates segment by segment [s]: the staircase's hold time."""


def staircase(t_s: float) -> float:
    """sigma_cmd rising by 0.05 every 0.5 s from 0.05, reaching 1 at 9.5 s."""
    return min(1.0, 0.05 * (np.floor(t_s / SEGMENT_S + 1e-9) + 1.0))


def load_torque(p, distance_m: float) -> float:
    """The load at the motor shaft after ``distance_m`` travelled, from README's table [N*m].

    ((f_r m g + F_drawbar + F_rise clip((s - s_0) / L, 0, 1)) r / (i_f eta) + T_bench) / i.
    """
    d, v = p.driveline, p.vehicle
    share = np.clip((distance_m - v.draft_rise_start) / v.draft_rise_distance, 0.0, 1.0)
    force = v.rolling_resistance * v.mass * v.gravity + v.drawbar_force
    force += v.draft_rise_force * share
    return (force * v.wheel_radius / (d.final_drive_ratio * d.efficiency) + v.bench_torque) / (
        d.gear_ratio
    )


def reference_solve_ivp(
    p, pedal: float, t_end_s: float, h_s: float, sigma_cmd: Callable[[float], float] | None = None
) -> np.ndarray:
    """Engine and output speed at multiples of h_s from solve_ivp (DOP853, rtol 1e-10).

    Parameters
    ----------
    p : PlantParams
    pedal : float within [0, 1]
        Held pedal; the plant starts at its no-load engine speed, at rest.
    t_end_s, h_s : float
        End of the run and output interval [s] (a whole multiple of 0.5 s and a divisor).
    sigma_cmd : callable of t [s] or None
        Commanded displacement ratio, continuous in t (evaluated inside the right-hand
        side; put its kinks on multiples of 0.5 s); None: :func:`staircase`, held over
        each 0.5 s segment.

    Returns
    -------
    numpy.ndarray, shape (n, 2)
        Engine speed and output speed [rad/s] at h_s, 2 h_s, ..., t_end_s.

    Notes
    -----
    The integration runs over 0.5 s segments; the breakaway is a terminal event after
    which the motion mode switches to 1 (a start: the vehicle does not stop again). A
    sixth state, the travelled distance, drives the draft rise (:func:`load_torque`).
    """
    c = ModelConstants.from_params(p)
    x = np.array([engine.no_load_speed(pedal, p.engine, p.governor), 0.0, 0.0, 0.0, 0.0, 0.0])
    x[1] = p.engine.accessory_torque
    mode = 0
    t_out = np.arange(1, round(t_end_s / h_s) + 1) * h_s
    rows = []

    def event(t, y):
        return breakaway_surplus(tuple(y[:5]), c, load_torque(p, y[5]))

    def rhs(t, y, m, u):
        rates = derivatives(t, tuple(y[:5]), u(t), c, m, load_torque(p, y[5]))
        return (*rates, c.speed_gain * y[4])

    event.terminal = True
    event.direction = 1
    for k in range(round(t_end_s / SEGMENT_S)):
        t0, t1 = k * SEGMENT_S, (k + 1) * SEGMENT_S
        if sigma_cmd is None:
            held = staircase(t0)

            def u(t, held=held):
                return pedal, held
        else:

            def u(t):
                return pedal, sigma_cmd(t)

        while True:
            sel = t_out[(t_out > t0 + 1e-12) & (t_out <= t1 + 1e-12)]
            sol = solve_ivp(
                lambda t, y, m=mode, u=u: rhs(t, y, m, u),
                (t0, t1), x, method="DOP853", rtol=1e-10, atol=1e-12 * SCALE,
                t_eval=sel, events=event if mode == 0 else None, dense_output=True,
            )  # fmt: skip
            if mode == 0 and sol.status == 1:
                t0, x, mode = sol.t_events[0][0], sol.y_events[0][0], 1
                rows.extend(sol.y[:, sol.t < t0].T)
                continue
            rows.extend(sol.y.T)
            x = sol.sol(t1)
            break
    y = np.array(rows)
    return np.c_[y[:, 0], y[:, 4] / p.driveline.gear_ratio]
