"""Hydrostatic unit on the motor shaft: flows, torques, relief and charge valves."""

from hmcvt_plant.params import HydraulicParams

__all__ = [
    "capacitance",
    "laminar_leakage_conductance",
    "leakage_conductance",
    "line_pressures",
    "motor_loss_torque",
    "pump_flow",
    "pump_torque",
    "relief_limited_rate",
]


def capacitance(h: HydraulicParams) -> float:
    """Return the loop hydraulic capacitance V0 / beta_e.

    Parameters
    ----------
    h : HydraulicParams

    Returns
    -------
    float
        Capacitance [m^3/Pa].
    """
    return h.volume / h.bulk_modulus


def laminar_leakage_conductance(h: HydraulicParams) -> float:
    """Return the laminar leakage conductance of pump and motor.

    Cs (q_pmax + q_m) / mu, the leakage of paper eq. 1 (no damping bleed).

    Parameters
    ----------
    h : HydraulicParams

    Returns
    -------
    float
        Conductance [m^3/(s*Pa)].
    """
    return h.leakage_coefficient * (h.pump_displacement + h.motor_displacement) / h.viscosity


def leakage_conductance(h: HydraulicParams) -> float:
    """Return the total leakage conductance C_t.

    C_t = Cs (q_pmax + q_m) / mu (laminar leakage of pump and motor, paper eq. 1) plus
    the damping bleed conductance (docs/plant.md section 5).

    Parameters
    ----------
    h : HydraulicParams

    Returns
    -------
    float
        C_t [m^3/(s*Pa)].
    """
    return laminar_leakage_conductance(h) + h.bleed_coefficient


def pump_flow(sigma_frac: float, engine_speed_rad_s: float, h: HydraulicParams) -> float:
    """Return the geometric pump flow q_pmax * sigma * w_e / i4.

    Parameters
    ----------
    sigma_frac : float within [0, 1]
        Pump displacement ratio.
    engine_speed_rad_s : float, >= 0
        Engine speed [rad/s].
    h : HydraulicParams

    Returns
    -------
    float
        Flow [m^3/s].
    """
    return h.pump_displacement * sigma_frac * engine_speed_rad_s / h.pump_gear_ratio


def pump_torque(sigma_frac: float, dp_pa: float, h: HydraulicParams) -> float:
    """Return the torque the pump takes at its shaft.

    ``q_pmax * sigma * dp`` plus the mechanical loss ``(1/eta - 1) q_pmax sigma |dp|``,
    which always opposes the (positive) pump rotation.

    Parameters
    ----------
    sigma_frac : float within [0, 1]
        Pump displacement ratio.
    dp_pa : float
        Pressure difference p_A - p_B [Pa].
    h : HydraulicParams

    Returns
    -------
    float
        Pump shaft torque [N*m]; negative when the motor drives the pump (braking).
    """
    ideal = h.pump_displacement * sigma_frac * dp_pa
    return ideal + (1.0 / h.pump_efficiency - 1.0) * abs(ideal)


def motor_loss_torque(
    dp_pa: float, motor_speed_rad_s: float, direction: int, h: HydraulicParams
) -> float:
    """Return the motor loss torque, opposing motion.

    C_f q_m |dp| s + f_m w_m: paper eq. 2's C_f term, made dissipative for either sign
    of dp, plus viscous damping.

    Parameters
    ----------
    dp_pa : float
        Pressure difference [Pa].
    motor_speed_rad_s : float
        Motor speed w_m [rad/s].
    direction : {+1, -1}
        Direction of motion s (+1 forward, -1 reverse).
    h : HydraulicParams

    Returns
    -------
    float
        Loss torque [N*m], of the sign of the motion.
    """
    return (
        h.motor_torque_loss * h.motor_displacement * abs(dp_pa) * direction
        + h.motor_damping * motor_speed_rad_s
    )


def relief_limited_rate(dp_pa: float, net_flow_m3_s: float, h: HydraulicParams) -> float:
    """Return the loop net flow left after the relief valves.

    The ideal cross-port relief valves pass exactly the excess flow once |dp| reaches
    the relief setting, so |dp| never exceeds it; below the setting they are closed.

    Parameters
    ----------
    dp_pa : float
        Pressure difference [Pa].
    net_flow_m3_s : float
        Pump flow minus motor flow and leakage [m^3/s].
    h : HydraulicParams

    Returns
    -------
    float
        Net flow that compresses the oil [m^3/s].
    """
    if dp_pa >= h.relief_pressure and net_flow_m3_s > 0.0:
        return 0.0
    if dp_pa <= -h.relief_pressure and net_flow_m3_s < 0.0:
        return 0.0
    return net_flow_m3_s


def line_pressures(dp_pa: float, h: HydraulicParams) -> tuple[float, float]:
    """Return (p_A, p_B), the forward and reverse line pressures.

    The charge pump and check valves hold the low line at the charge pressure, so
    both lines stay at or above it: p_A = p_c + max(dp, 0), p_B = p_c + max(-dp, 0).

    Parameters
    ----------
    dp_pa : float
        Pressure difference p_A - p_B [Pa].
    h : HydraulicParams

    Returns
    -------
    tuple of float
        (p_A, p_B) [Pa], each >= charge pressure.
    """
    return (h.charge_pressure + max(dp_pa, 0.0), h.charge_pressure + max(-dp_pa, 0.0))
