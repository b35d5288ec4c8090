"""The physical model's equations: derived constants, dx/dt, breakaway (HM0)."""

from dataclasses import dataclass

from hmcvt_plant import driveline, engine, hydraulics
from hmcvt_plant.params import PlantParams

__all__ = [
    "STATE_NAMES",
    "ModelConstants",
    "breakaway_surplus",
    "derivatives",
    "engine_net_torque",
    "first_order_rates",
]

#: States of the physical model, in order.
STATE_NAMES = ("engine_speed", "engine_torque", "sigma", "pressure_difference", "motor_speed")


@dataclass(frozen=True)
class ModelConstants:
    """Derived constants of the physical model (SI), computed once from PlantParams."""

    p: PlantParams
    capacitance: float
    leakage: float
    inertia: float
    resistance: float
    speed_gain: float
    draft: float  #: the full draft rise at the motor shaft [N*m] (0: the load is constant)

    @classmethod
    def from_params(cls, p: PlantParams) -> "ModelConstants":
        """Return the constants for a parameter set.

        Parameters
        ----------
        p : PlantParams

        Returns
        -------
        ModelConstants
        """
        return cls(
            p=p,
            capacitance=hydraulics.capacitance(p.hydraulic),
            leakage=hydraulics.leakage_conductance(p.hydraulic),
            inertia=driveline.motor_shaft_inertia(
                p.hydraulic.motor_inertia, p.driveline, p.vehicle
            ),
            resistance=driveline.resistance_torque(p.driveline, p.vehicle),
            speed_gain=driveline.vehicle_speed_per_motor_speed(p.driveline, p.vehicle),
            draft=driveline.draft_torque(p.driveline, p.vehicle),
        )


def derivatives(
    t: float,
    x: tuple[float, ...],
    u: tuple[float, float],
    c: ModelConstants,
    mode: int,
    load_nm: float | None = None,
) -> tuple[float, float, float, float, float]:
    """Return dx/dt of the physical model.

    Parameters
    ----------
    t : float
        Time [s] (the model is autonomous; kept for the (t, x, u, p) convention).
    x : tuple of 5 float
        (w_e [rad/s], T_e [N*m], sigma [1], dp [Pa], w_m [rad/s]), see STATE_NAMES.
    u : tuple of 2 float
        (pedal [1], sigma_cmd [1]).
    c : ModelConstants
    mode : int
        0 = vehicle stuck (w_m held at 0), +1 / -1 = moving forward / backward.
    load_nm : float or None
        The load torque T_R at the motor shaft [N*m]; None: ``c.resistance`` (the load
        without a draft rise).

    Returns
    -------
    tuple of 5 float
        (dw_e/dt, dT_e/dt, dsigma/dt, d(dp)/dt, dw_m/dt) in SI.
    """
    _w_e, _t_e, _sig, dp, w_m = x
    p = c.p
    e, h = p.engine, p.hydraulic
    if e.bench_mode == 1:  # held by the bench, which supplies bench_engine_torque
        dw_e = 0.0
    else:
        dw_e = engine_net_torque(x, c) / e.inertia
    dt_e, dsig, ddp = first_order_rates(x, u, c)
    if mode == 0:
        dw_m = 0.0
    else:
        loss = hydraulics.motor_loss_torque(dp, w_m, mode, h)
        load = c.resistance if load_nm is None else load_nm
        dw_m = (h.motor_displacement * dp - loss - load * mode) / c.inertia
    return dw_e, dt_e, dsig, ddp, dw_m


def engine_net_torque(x: tuple[float, ...], c: ModelConstants) -> float:
    """Return T_e - T_acc - T_p / i4, the crankshaft torque left for the drive [N*m].

    Parameters
    ----------
    x : tuple of at least 5 float
        State, see STATE_NAMES (SI).
    c : ModelConstants
    """
    e, h = c.p.engine, c.p.hydraulic
    t_pump = hydraulics.pump_torque(x[2], x[3], h)
    return x[1] - e.accessory_torque - t_pump / h.pump_gear_ratio


def first_order_rates(
    x: tuple[float, ...], u: tuple[float, ...], c: ModelConstants
) -> tuple[float, float, float]:
    """Return (dT_e/dt, dsigma/dt, d(dp)/dt): torque lag, actuator lag, loop flow.

    Parameters
    ----------
    x : tuple of at least 5 float
        State, see STATE_NAMES (SI).
    u : tuple of at least 2 float
        (pedal [1], sigma_cmd [1], ...).
    c : ModelConstants
    """
    w_e, t_e, sig, dp, w_m = x[:5]
    p = c.p
    e, h = p.engine, p.hydraulic
    w_t = engine.target_speed(u[0], e)
    t_dem = engine.governor_torque(w_e, w_t, e, p.governor)
    dt_e = (t_dem - t_e) / e.torque_lag
    dsig = (u[1] - sig) / h.actuator_time_constant
    q_net = hydraulics.pump_flow(sig, w_e, h) - h.motor_displacement * w_m - c.leakage * dp
    ddp = hydraulics.relief_limited_rate(dp, q_net, h) / c.capacitance
    return dt_e, dsig, ddp


def breakaway_surplus(
    x: tuple[float, ...], c: ModelConstants, load_nm: float | None = None
) -> float:
    """Return the breakaway surplus torque at the motor shaft.

    (1 - C_f) q_m |dp| - T_R; a stuck vehicle breaks away when it becomes positive.

    Parameters
    ----------
    x : tuple of 5 float
        State, see STATE_NAMES (only dp [Pa] is used).
    c : ModelConstants
    load_nm : float or None
        The load torque T_R at the motor shaft [N*m]; None: ``c.resistance``.

    Returns
    -------
    float
        Surplus [N*m].
    """
    h = c.p.hydraulic
    load = c.resistance if load_nm is None else load_nm
    return (1.0 - h.motor_torque_loss) * h.motor_displacement * abs(x[3]) - load
