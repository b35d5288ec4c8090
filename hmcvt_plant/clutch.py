"""Wet clutches: friction law, torque capacity, fill lag and the dead time of the command."""

import math

from hmcvt_plant.params import ClutchParams

__all__ = [
    "DeadTime",
    "capacity",
    "friction_coefficient",
    "kiss_pressure",
    "lagged_pressure",
    "pressure_crossing",
]


def friction_coefficient(slip_rad_s: float, c: ClutchParams) -> float:
    """Return the friction coefficient at a slip speed.

    mu = mu_k + (mu_s - mu_k) exp(-|slip| / w_mu): static at zero slip, decaying
    smoothly to kinetic (no jump when the clutch breaks loose or locks).

    Parameters
    ----------
    slip_rad_s : float
        Slip speed at the clutch plates [rad/s].
    c : ClutchParams

    Returns
    -------
    float
        mu [1].
    """
    decay = math.exp(-abs(slip_rad_s) / c.friction_decay_speed)
    return c.kinetic_friction + (c.static_friction - c.kinetic_friction) * decay


def kiss_pressure(c: ClutchParams) -> float:
    """Return the pressure at which the piston overcomes the return spring, F / A [Pa]."""
    return c.spring_force / c.piston_area


def capacity(pressure_pa: float, slip_rad_s: float, c: ClutchParams) -> float:
    """Return the torque capacity at the clutch plates.

    T_cap = mu(slip) max(0, p A - F_spring) n_faces r_mean.

    Parameters
    ----------
    pressure_pa : float, >= 0
        Piston pressure [Pa].
    slip_rad_s : float
        Slip speed at the plates [rad/s] (0 for the static capacity).
    c : ClutchParams

    Returns
    -------
    float
        Capacity [N*m], >= 0.
    """
    force = pressure_pa * c.piston_area - c.spring_force
    if force <= 0.0:
        return 0.0
    return friction_coefficient(slip_rad_s, c) * force * c.friction_faces * c.mean_radius


def lagged_pressure(start_pa: float, target_pa: float, elapsed_s: float, c: ClutchParams) -> float:
    """Return the piston pressure after ``elapsed_s`` of the fill lag, target held.

    Exact solution of tau dp/dt = p_target - p: p_target + (p_0 - p_target) e^(-t/tau).

    Parameters
    ----------
    start_pa, target_pa : float
        Pressure at the start and the (delayed) command [Pa].
    elapsed_s : float, >= 0
        Time since the start [s].
    c : ClutchParams

    Returns
    -------
    float
        Pressure [Pa].
    """
    if elapsed_s == 0.0:
        return start_pa
    return target_pa + (start_pa - target_pa) * math.exp(-elapsed_s / c.fill_time_constant)


def pressure_crossing(start_pa: float, target_pa: float, level_pa: float, c: ClutchParams) -> float:
    """Return when the lagged pressure reaches ``level_pa`` (inf if it never does).

    Parameters
    ----------
    start_pa, target_pa : float
        Pressure at the start and the (delayed) command held [Pa].
    level_pa : float
        The level [Pa].
    c : ClutchParams

    Returns
    -------
    float
        Time after the start [s], >= 0, or ``math.inf``.
    """
    if start_pa == level_pa:
        return 0.0
    ratio = (level_pa - target_pa) / (start_pa - target_pa) if start_pa != target_pa else -1.0
    if not 0.0 < ratio < 1.0:
        return math.inf
    return -c.fill_time_constant * math.log(ratio)


class DeadTime:
    """The dead time of a piecewise-constant command: the changes still under way.

    A command received at time t takes effect at t + dead time. Between the changes the
    effective command is constant, so the fill lag can be solved exactly.

    Parameters
    ----------
    dead_time_s : float, >= 0
        [s].
    value : float
        Effective (and last received) command at the start [Pa].
    """

    def __init__(self, dead_time_s: float, value: float) -> None:
        self.dead_time = dead_time_s
        self.effective = value
        self.received = value
        self.pending: list[tuple[float, float]] = []

    def receive(self, time_s: float, value: float) -> None:
        """Record the command at ``time_s`` (a change takes effect a dead time later)."""
        if value != self.received:
            self.received = value
            self.pending.append((time_s + self.dead_time, value))

    def next_change(self) -> float:
        """Return the instant of the next pending change [s] (inf if none)."""
        return self.pending[0][0] if self.pending else math.inf

    def advance(self, time_s: float) -> None:
        """Make every change due at or before ``time_s`` effective."""
        while self.pending and self.pending[0][0] <= time_s:
            self.effective = self.pending.pop(0)[1]

    def get_state(self) -> list[list[float]]:
        """Return [[effective, received], [t, value], ...] (plain floats)."""
        return [[self.effective, self.received]] + [list(p) for p in self.pending]

    def set_state(self, state: list[list[float]]) -> None:
        """Restore :meth:`get_state` exactly."""
        head, *rest = state
        self.effective, self.received = float(head[0]), float(head[1])
        self.pending = [(float(t), float(v)) for t, v in rest]
