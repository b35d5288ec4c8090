"""The controller's target speed n_t on the governor's droop line."""

import math

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.params import ReferenceParams
from fuzzy_ctrl.rate import INTENTION_RANGE

__all__ = ["load_fraction", "reference_speed"]


def load_fraction(intention: float, p: ReferenceParams) -> float:
    """Return the governor torque fraction f(I) the intention grants the start.

    f(I) = f_min + (f_max - f_min) I / 8, linear and non-decreasing in I; I is
    clamped to its universe [0, 8].

    Parameters
    ----------
    intention : float
        Driving intention I [1], universe units.
    p : ReferenceParams

    Returns
    -------
    float
        f within [f_min, f_max] [1].

    Raises
    ------
    ControllerError
        If ``intention`` is not finite.
    """
    if not math.isfinite(intention):
        raise ControllerError(f"intention must be finite, within [0, 8], got {intention}")
    low, high = INTENTION_RANGE
    x = (min(max(intention, low), high) - low) / (high - low)
    return p.load_fraction_min + (p.load_fraction_max - p.load_fraction_min) * x


def reference_speed(set_point_rad_s: float, intention: float, p: ReferenceParams) -> float:
    """Return the target speed n_t = n_set (1 - droop f(I)).

    On the droop line of an all-speed governor with set point n_set the fuel
    (torque) fraction is (n_set - n) / (droop n_set); n_t is the speed at which it
    equals f(I). The engine runs above n_t while it carries less than that share
    of its full-load torque and below n_t while it carries more.

    Parameters
    ----------
    set_point_rad_s : float, > 0
        Governor set point n_set (plant output ``engine_speed_target``) [rad/s].
    intention : float
        Driving intention I [1], clamped to [0, 8].
    p : ReferenceParams

    Returns
    -------
    float
        n_t [rad/s], within [(1 - droop) n_set, n_set].

    Raises
    ------
    ControllerError
        If the set point is not finite and > 0 or the intention is not finite.
    """
    if not (math.isfinite(set_point_rad_s) and set_point_rad_s > 0.0):
        raise ControllerError(
            f"governor set point must be finite and > 0 rad/s, got {set_point_rad_s}"
        )
    return set_point_rad_s * (1.0 - p.droop * load_fraction(intention, p))
