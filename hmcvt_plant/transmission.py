"""The shift-capable transmission: modes, their reduced dynamics, torques and energy rates."""

from dataclasses import dataclass
from typing import NamedTuple

from hmcvt_plant import clutch, driveline, hydraulics, planetary
from hmcvt_plant.dynamics import (
    ModelConstants,
    derivatives,
    engine_net_torque,
    first_order_rates,
)
from hmcvt_plant.errors import PlantError
from hmcvt_plant.params import PlantParams

__all__ = [
    "DISTANCE",
    "ENERGY_NAMES",
    "LOCKED",
    "N_STATES",
    "STATE_NAMES",
    "Mode",
    "Solution",
    "TransmissionConstants",
    "acceleration",
    "evaluate",
    "is_hm0",
    "jerk",
    "pressures",
    "project",
    "rates",
    "rk4",
    "slips",
]

#: States of the shift-capable model: the five of :mod:`hmcvt_plant.dynamics`, the output
#: shaft speed, the two piston pressures (at the start of each integration step; inside
#: it they follow the exact fill-lag solution), the energy integrals, then the travelled
#: distance.
ENERGY_NAMES = (
    "engine_work",
    "bench_work",
    "accessory_work",
    "pump_loss_work",
    "leakage_work",
    "relief_work",
    "motor_loss_work",
    "resistance_work",
    "slip_energy_c0",
    "slip_energy_c1",
)
STATE_NAMES = (
    "engine_speed",
    "engine_torque",
    "sigma",
    "pressure_difference",
    "motor_speed",
    "output_speed",
    "c0_pressure",
    "c1_pressure",
    *ENERGY_NAMES,
    "travelled_distance",
)
N_STATES = len(STATE_NAMES)
_P0, _P1 = 6, 7
#: Index of the travelled distance [m]: the draft rise reads it.
DISTANCE = N_STATES - 1

#: Clutch state in :class:`Mode`: locked; +1 / -1 slipping with that sign of slip.
LOCKED = 0


class Mode(NamedTuple):
    """Which constraints hold: clutch c0, clutch c1, the vehicle.

    ``c0``, ``c1``: :data:`LOCKED` (0) or the sign of the slip (+1 / -1) while slipping;
    ``vehicle``: 0 stuck (held by its resistance), +1 / -1 moving forward / backward.
    """

    c0: int
    c1: int
    vehicle: int


@dataclass(frozen=True)
class TransmissionConstants:
    """Derived constants of the shift-capable model (SI), computed once from PlantParams."""

    base: ModelConstants
    inertias: tuple[float, float, float]
    inverse_inertias: tuple[float, float, float]
    output_resistance: float
    g0: tuple[float, float, float]
    g1: tuple[float, float, float]
    kiss0: float
    kiss1: float
    wheel: float  #: vehicle speed per output shaft speed r / i_f [m/rad]

    @classmethod
    def from_params(cls, p: PlantParams) -> "TransmissionConstants":
        """Return the constants for a parameter set.

        Parameters
        ----------
        p : PlantParams
        """
        d, v = p.driveline, p.vehicle
        j_out = driveline.motor_shaft_inertia(0.0, d, v) * d.gear_ratio**2
        base = ModelConstants.from_params(p)
        inertias = (p.engine.inertia, p.hydraulic.motor_inertia, j_out)
        return cls(
            base=base,
            inertias=inertias,
            inverse_inertias=tuple(1.0 / j for j in inertias),
            output_resistance=base.resistance * d.gear_ratio,
            g0=(0.0, 1.0 / d.gear_ratio, -1.0),
            g1=planetary.c1_slip_gradient(p.planetary),
            kiss0=clutch.kiss_pressure(p.c0),
            kiss1=clutch.kiss_pressure(p.c1),
            wheel=v.wheel_radius / d.final_drive_ratio,
        )

    def motor_load(self, x: tuple[float, ...]) -> float:
        """Return the load torque T_R at the motor shaft at state ``x`` [N*m].

        The constant load plus the draft rise's share at the travelled distance
        (:func:`hmcvt_plant.driveline.draft_share`).
        """
        c = self.base
        if c.draft == 0.0:
            return c.resistance
        return c.resistance + c.draft * driveline.draft_share(x[DISTANCE], c.p.vehicle)

    def output_load(self, x: tuple[float, ...]) -> float:
        """Return the load torque at the output shaft at state ``x`` [N*m]."""
        if self.base.draft == 0.0:
            return self.output_resistance
        return self.motor_load(x) * self.base.p.driveline.gear_ratio

    def motor_load_rate(self, x: tuple[float, ...], f: tuple[float, ...]) -> float:
        """Return dT_R/dt at the motor shaft along ``f`` = dX/dt at ``x`` [N*m/s]."""
        c = self.base
        v = c.p.vehicle
        if c.draft == 0.0 or not 0.0 < driveline.draft_share(x[DISTANCE], v) < 1.0:
            return 0.0
        return c.draft * f[DISTANCE] / v.draft_rise_distance


class Solution(NamedTuple):
    """The dynamics of a mode at one instant (SI; torques at the output shaft)."""

    rates: tuple[float, ...]  #: dX/dt
    c0_torque: float  #: torque c0 delivers to the output shaft [N*m]
    c1_torque: float  #: torque c1 delivers to the output shaft [N*m]
    holding: float  #: resistance holding a stuck vehicle at the output shaft [N*m]
    bench: float  #: torque a bench applies to the crankshaft [N*m]
    c0_capacity: float  #: static capacity of c0 at the output shaft [N*m]
    c1_capacity: float  #: static capacity of c1 at the output shaft [N*m]


def is_hm0(
    mode: Mode, x: tuple[float, ...], u: tuple[float, ...], k: TransmissionConstants
) -> bool:
    """Return True where today's HM0 equations hold: c0 locked, c1 without torque.

    c1 carries no torque over an integration step that starts with its piston pressure
    below the kiss point (or at it, falling); the rise through the kiss point is an
    event that ends the step (:mod:`hmcvt_plant.shifting`).
    """
    p1 = x[_P1]
    no_c1 = p1 < k.kiss1 or (p1 == k.kiss1 and u[3] <= k.kiss1)
    return mode.c0 == LOCKED and mode.c1 != LOCKED and no_c1


def slips(x: tuple[float, ...], k: TransmissionConstants) -> tuple[float, float]:
    """Return the slip speeds of c0 and c1 at the output shaft [rad/s]."""
    w_e, w_m, w_o = x[0], x[4], x[5]
    s0 = w_m / k.base.p.driveline.gear_ratio - w_o
    return s0, planetary.c1_input_speed(w_e, w_m, k.base.p.planetary) - w_o


def pressures(
    t_rel: float, x: tuple[float, ...], targets: tuple[float, float], k: TransmissionConstants
) -> tuple[float, float]:
    """Return both piston pressures ``t_rel`` after the start of an integration step [Pa]."""
    p = k.base.p
    return (
        clutch.lagged_pressure(x[_P0], targets[0], t_rel, p.c0),
        clutch.lagged_pressure(x[_P1], targets[1], t_rel, p.c1),
    )


def _solve(matrix: list[list[float]], rhs: list[float]) -> list[float]:
    """Return the solution of a small linear system (Gauss, partial pivoting)."""
    n = len(rhs)
    a = [[*row[:], b] for row, b in zip(matrix, rhs, strict=True)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        if a[piv][col] == 0.0:
            raise PlantError("transmission mode has dependent constraints (no motion left)")
        a[col], a[piv] = a[piv], a[col]
        for r in range(col + 1, n):
            f = a[r][col] / a[col][col]
            for cc in range(col, n + 1):
                a[r][cc] -= f * a[col][cc]
    out = [0.0] * n
    for r in range(n - 1, -1, -1):
        out[r] = (a[r][n] - sum(a[r][cc] * out[cc] for cc in range(r + 1, n))) / a[r][r]
    return out


def evaluate(
    t_rel: float,
    x: tuple[float, ...],
    u: tuple[float, ...],
    k: TransmissionConstants,
    mode: Mode,
    full: bool = True,
) -> Solution:
    """Return the dynamics of a mode: rates, clutch torques, holding torque.

    HM0 (:func:`is_hm0`) uses :func:`hmcvt_plant.dynamics.derivatives` unchanged. Any
    other mode solves the three shafts (engine, motor, output) with a Lagrange
    multiplier per locked constraint, M dq/dt = F - A^T lambda, A dq/dt = 0; a
    multiplier is the torque its constraint carries (docs/plant.md section 11).

    Parameters
    ----------
    t_rel : float
        Time since the start of the integration step [s] (the pressures' lag).
    x : tuple of N_STATES float
        State, see STATE_NAMES (SI).
    u : tuple of 4 float
        (pedal [1], sigma_cmd [1], delayed c0 and c1 pressure commands [Pa]).
    k : TransmissionConstants
    mode : Mode
    full : bool
        False: only ``rates`` are needed (in HM0 the capacities are then left at 0).
    """
    c, p = k.base, k.base.p
    h, d = p.hydraulic, p.driveline
    w_e, t_e, sig, dp, w_m, w_o = x[:6]
    i, i_1 = d.gear_ratio, p.planetary.carrier_gear_ratio
    t_pump = hydraulics.pump_torque(sig, dp, h)
    hm0 = is_hm0(mode, x, u, k)
    if hm0 and not full:
        s0 = s1 = cap0 = cap1 = 0.0
    else:
        p0, p1 = pressures(t_rel, x, (u[2], u[3]), k)
        s0, s1 = slips(x, k)
        cap0 = i * clutch.capacity(p0, 0.0, p.c0)
        cap1 = i_1 * clutch.capacity(p1, 0.0, p.c1)
    if hm0:
        legacy = derivatives(t_rel, x[:5], (u[0], u[1]), c, mode.vehicle, k.motor_load(x))
        dw_e, dw_m = legacy[0], legacy[4]
        dw_o = dw_m / i
        if mode.vehicle == 0:
            t0 = i * (1.0 - h.motor_torque_loss) * h.motor_displacement * dp
            holding, loss_m = t0, 0.0
        else:
            t0 = k.inertias[2] * dw_o + k.output_load(x) * mode.vehicle
            holding, loss_m = 0.0, hydraulics.motor_loss_torque(dp, w_m, mode.vehicle, h)
        t1 = 0.0
        bench = -engine_net_torque(x, c) if p.engine.bench_mode == 1 else 0.0
        first = legacy[1:4]
    else:
        first = first_order_rates(x, u, c)
        dir_m = 1 if w_m > 0.0 else (-1 if w_m < 0.0 else (1 if dp >= 0.0 else -1))
        loss_m = hydraulics.motor_loss_torque(dp, w_m, dir_m, h)
        force = [
            engine_net_torque(x, c),
            h.motor_displacement * dp - loss_m,
            -k.output_load(x) * mode.vehicle,
        ]
        t0 = t1 = 0.0
        if mode.c0 != LOCKED:
            t0 = mode.c0 * i * clutch.capacity(p0, i * s0, p.c0)
            force = [f - t0 * g for f, g in zip(force, k.g0, strict=True)]
        if mode.c1 != LOCKED:
            t1 = mode.c1 * i_1 * clutch.capacity(p1, i_1 * s1, p.c1)
            force = [f - t1 * g for f, g in zip(force, k.g1, strict=True)]
        rows: list[tuple[str, tuple[float, float, float]]] = []
        if p.engine.bench_mode == 1:
            rows.append(("bench", (1.0, 0.0, 0.0)))
        if mode.c0 == LOCKED:
            rows.append(("c0", k.g0))
        if mode.c1 == LOCKED:
            rows.append(("c1", k.g1))
        if mode.vehicle == 0:
            rows.append(("stuck", (0.0, 0.0, 1.0)))
        inv = k.inverse_inertias
        if len(rows) == 1:  # one constraint (HM1: c1 locked): the same arithmetic, unrolled
            r = rows[0][1]
            den = r[0] * inv[0] * r[0] + r[1] * inv[1] * r[1] + r[2] * inv[2] * r[2]
            if den == 0.0:
                raise PlantError("transmission mode has dependent constraints (no motion left)")
            m = r[0] * inv[0] * force[0] + r[1] * inv[1] * force[1] + r[2] * inv[2] * force[2]
            lam = [m / den]
            acc = [inv[j] * (force[j] - r[j] * lam[0]) for j in range(3)]
        else:
            if rows:
                a = [r for _, r in rows]
                s = [[sum(ra[j] * inv[j] * rb[j] for j in range(3)) for rb in a] for ra in a]
                lam = _solve(s, [sum(ra[j] * inv[j] * force[j] for j in range(3)) for ra in a])
            else:
                a, lam = [], []
            acc = [
                inv[j] * (force[j] - sum(r[j] * m for r, m in zip(a, lam, strict=True)))
                for j in range(3)
            ]
        carried = {name: m for (name, _), m in zip(rows, lam, strict=True)}
        t0 = carried.get("c0", t0)
        t1 = carried.get("c1", t1)
        holding = carried.get("stuck", 0.0)
        bench = -carried.get("bench", 0.0)
        dw_e, dw_m, dw_o = acc
    q_net = hydraulics.pump_flow(sig, w_e, h) - h.motor_displacement * w_m - c.leakage * dp
    relief = q_net - hydraulics.relief_limited_rate(dp, q_net, h)
    energy = (
        t_e * w_e,
        bench * w_e,
        p.engine.accessory_torque * w_e,
        (t_pump - h.pump_displacement * sig * dp) * w_e / h.pump_gear_ratio,
        c.leakage * dp * dp,
        relief * dp,
        loss_m * w_m,
        k.output_load(x) * abs(w_o),
        0.0 if mode.c0 == LOCKED else abs(t0 * s0),
        0.0 if mode.c1 == LOCKED else abs(t1 * s1),
    )
    rates_ = (dw_e, *first, dw_m, dw_o, 0.0, 0.0, *energy, k.wheel * w_o)
    return Solution(rates_, t0, t1, holding, bench, cap0, cap1)


def rates(
    t_rel: float, x: tuple[float, ...], u: tuple[float, ...], k: TransmissionConstants, mode: Mode
) -> tuple[float, ...]:
    """Return dX/dt of a mode (:func:`evaluate`)."""
    return evaluate(t_rel, x, u, k, mode, full=False).rates


def project(x: tuple[float, ...], k: TransmissionConstants, mode: Mode) -> tuple[float, ...]:
    """Return the state with the speeds a mode ties set exactly from the free ones.

    Parameters
    ----------
    x : tuple of N_STATES float
    k : TransmissionConstants
    mode : Mode

    Raises
    ------
    PlantError
        For both clutches locked with the vehicle held (the engine would be stopped).
    """
    p = k.base.p
    g = p.planetary
    i = p.driveline.gear_ratio
    out = list(x)
    w_e, w_m, w_o = x[0], x[4], x[5]
    if mode.c0 == LOCKED and mode.c1 == LOCKED:
        if mode.vehicle == 0:
            raise PlantError("engine stalled: both clutches locked with the vehicle held at rest")
        w_o = planetary.synchronous_motor_speed(w_e, g, p.driveline) / i
        w_m = i * w_o
    elif mode.vehicle == 0:
        w_o = 0.0
        if mode.c0 == LOCKED:
            w_m = 0.0
        elif mode.c1 == LOCKED:  # carrier held: w_sun = -k w_ring
            w_m = g.sun_gear_ratio * g.ring_sun_ratio * w_e / g.ring_gear_ratio
    elif mode.c0 == LOCKED:
        w_o = w_m / i
    elif mode.c1 == LOCKED:
        w_o = planetary.c1_input_speed(w_e, w_m, g)
    out[4], out[5] = w_m, w_o
    return tuple(out)


def _stage(x: tuple[float, ...], f: tuple[float, ...], h_s: float) -> tuple[float, ...]:
    """Return an RK4 stage's state: the six dynamic states moved, the pressures held."""
    return (*(xi + h_s * fi for xi, fi in zip(x[:_P0], f, strict=False)), *x[_P0 : _P1 + 1])


def _stage_with_distance(
    x: tuple[float, ...], f: tuple[float, ...], h_s: float
) -> tuple[float, ...]:
    """Return :func:`_stage` followed by the energies (held) and the distance (moved)."""
    return (*_stage(x, f, h_s), *x[_P1 + 1 : DISTANCE], x[DISTANCE] + h_s * f[DISTANCE])


def rk4(
    x: tuple[float, ...],
    u: tuple[float, ...],
    k: TransmissionConstants,
    mode: Mode,
    h_s: float,
) -> tuple[float, ...]:
    """Return the state after one classical RK4 step of a mode, inputs held.

    The arithmetic of the first five states is that of the HM0 plant's RK4 step before
    the shift was modelled (HM0 is bit for bit that); |dp| is projected onto the relief
    limit, the pressures set to the exact lag solution and the tied speeds projected
    (:func:`project`).

    Parameters
    ----------
    x : tuple of N_STATES float
    u : tuple of 4 float
        (pedal, sigma_cmd, delayed c0 and c1 commands [Pa]).
    k : TransmissionConstants
    mode : Mode
    h_s : float, >= 0
        Step [s].
    """
    # the stages need only the states the rates read: the six dynamic ones and the two
    # pressures (whose rate is 0: the lag is exact), and the travelled distance where a
    # draft rise reads it; the energy integrals feed nothing back (they are held)
    k1 = rates(0.0, x, u, k, mode)
    stage = _stage if k.base.draft == 0.0 else _stage_with_distance
    x2 = stage(x, k1, 0.5 * h_s)
    k2 = rates(0.5 * h_s, x2, u, k, mode)
    x3 = stage(x, k2, 0.5 * h_s)
    k3 = rates(0.5 * h_s, x3, u, k, mode)
    x4 = stage(x, k3, h_s)
    k4 = rates(h_s, x4, u, k, mode)
    out = [
        xi + h_s / 6.0 * (a + 2.0 * b + 2.0 * cc + d)
        for xi, a, b, cc, d in zip(x, k1, k2, k3, k4, strict=True)
    ]
    lim = k.base.p.hydraulic.relief_pressure
    out[3] = min(max(out[3], -lim), lim)
    out[_P0], out[_P1] = pressures(h_s, x, (u[2], u[3]), k)
    return project(tuple(out), k, mode)


def acceleration(
    t_rel: float, x: tuple[float, ...], u: tuple[float, ...], k: TransmissionConstants, mode: Mode
) -> float:
    """Return the vehicle acceleration r / i_f dw_o/dt of a mode [m/s^2]."""
    v, d = k.base.p.vehicle, k.base.p.driveline
    return v.wheel_radius / d.final_drive_ratio * rates(t_rel, x, u, k, mode)[5]


def jerk(
    t_rel: float,
    x: tuple[float, ...],
    u: tuple[float, ...],
    k: TransmissionConstants,
    mode: Mode,
    f: tuple[float, ...],
) -> float:
    """Return the jerk of the continuous dynamics of a mode (no mode change) [m/s^3].

    The time derivative of :func:`acceleration` along the flow, by a central
    difference of +-1e-5 s along ``f`` = dX/dt at ``x`` (:func:`rates`, which the caller
    has already evaluated), the mode and the inputs held.
    """
    eps = 1.0e-5
    xp = tuple(xi + eps * fi for xi, fi in zip(x, f, strict=True))
    xm = tuple(xi - eps * fi for xi, fi in zip(x, f, strict=True))
    ap = acceleration(t_rel + eps, xp, u, k, mode)
    am = acceleration(t_rel - eps, xm, u, k, mode)
    return (ap - am) / (2.0 * eps)


def vehicle_motion(
    x: tuple[float, ...], u: tuple[float, ...], k: TransmissionConstants, mode: Mode, sol: Solution
) -> tuple[float, float, float]:
    """Return the vehicle's (speed [m/s], acceleration [m/s^2], jerk [m/s^3]) at ``x``.

    ``sol`` is :func:`evaluate` at ``x``. In HM0 (:func:`is_hm0`) the formulas of the HM0
    plant at the motor shaft (bit for bit); elsewhere those of the output shaft, the jerk
    by :func:`jerk`.
    """
    c, h = k.base, k.base.p.hydraulic
    f = sol.rates
    if is_hm0(mode, x, u, k):
        vehicle = mode.vehicle
        if vehicle == 0:
            jerk_m = 0.0
        else:
            sgn_dp = 1.0 if x[3] >= 0.0 else -1.0
            ddw = (
                h.motor_displacement * f[3] * (1.0 - h.motor_torque_loss * vehicle * sgn_dp)
                - h.motor_damping * f[4]
            )
            if c.draft != 0.0:
                ddw -= vehicle * k.motor_load_rate(x, f)
            jerk_m = ddw / c.inertia
        return c.speed_gain * x[4], c.speed_gain * f[4], c.speed_gain * jerk_m
    wheel = k.base.p.vehicle.wheel_radius / k.base.p.driveline.final_drive_ratio
    return wheel * x[5], wheel * f[5], jerk(0.0, x, u, k, mode, f)
