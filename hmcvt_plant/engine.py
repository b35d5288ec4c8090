"""Diesel engine: full-load torque curve and the all-speed droop governor."""

from hmcvt_plant.params import EngineParams, GovernorParams

__all__ = ["full_load_torque", "governor_torque", "no_load_speed", "target_speed"]


def full_load_torque(speed_rad_s: float, e: EngineParams) -> float:
    """Return the full-load (maximum) engine torque.

    Piecewise linear through (idle, idle_torque), (peak_speed_low, peak_torque),
    (peak_speed_high, peak_torque), (rated_speed, rated_torque); flat outside.

    Parameters
    ----------
    speed_rad_s : float
        Crankshaft speed [rad/s].
    e : EngineParams

    Returns
    -------
    float
        Maximum torque [N*m].
    """
    w = speed_rad_s
    if w <= e.idle_speed:
        return e.idle_torque
    if w < e.peak_speed_low:
        f = (w - e.idle_speed) / (e.peak_speed_low - e.idle_speed)
        return e.idle_torque + f * (e.peak_torque - e.idle_torque)
    if w <= e.peak_speed_high:
        return e.peak_torque
    if w < e.rated_speed:
        f = (w - e.peak_speed_high) / (e.rated_speed - e.peak_speed_high)
        return e.peak_torque + f * (e.rated_torque - e.peak_torque)
    return e.rated_torque


def target_speed(pedal_frac: float, e: EngineParams) -> float:
    """Return the governor target speed set by the pedal.

    n_t = idle + pedal * (high idle - idle).

    Parameters
    ----------
    pedal_frac : float within [0, 1]
        Accelerator pedal opening.
    e : EngineParams

    Returns
    -------
    float
        Target speed [rad/s].
    """
    return e.idle_speed + pedal_frac * (e.high_idle_speed - e.idle_speed)


def governor_torque(
    speed_rad_s: float, target_rad_s: float, e: EngineParams, g: GovernorParams
) -> float:
    """Return the torque the all-speed governor demands.

    The fuel fraction falls linearly from 1 at ``(1 - droop) * target`` to 0 at the
    target; it scales the full-load torque.

    Parameters
    ----------
    speed_rad_s : float
        Crankshaft speed [rad/s].
    target_rad_s : float, > 0
        Governor target speed [rad/s].
    e : EngineParams
    g : GovernorParams

    Returns
    -------
    float
        Demanded torque [N*m], within [0, full-load torque].
    """
    fuel = (target_rad_s - speed_rad_s) / (g.droop * target_rad_s)
    fuel = 0.0 if fuel < 0.0 else (1.0 if fuel > 1.0 else fuel)
    return fuel * full_load_torque(speed_rad_s, e)


def no_load_speed(pedal_frac: float, e: EngineParams, g: GovernorParams) -> float:
    """Return the governed speed carrying only the accessories.

    Solves ``governor_torque(w) = accessory_torque`` by fixed-point iteration (a
    contraction: the full-load torque varies slowly with speed).

    Parameters
    ----------
    pedal_frac : float within [0, 1]
        Accelerator pedal opening.
    e : EngineParams
    g : GovernorParams

    Returns
    -------
    float
        Equilibrium engine speed [rad/s].
    """
    w_t = target_speed(pedal_frac, e)
    w = w_t
    for _ in range(100):
        w_new = w_t * (1.0 - g.droop * e.accessory_torque / full_load_torque(w, e))
        if w_new == w:
            break
        w = w_new
    return w
