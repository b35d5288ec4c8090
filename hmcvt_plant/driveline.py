"""Driveline and vehicle referred to the motor shaft: inertia, resistance, speed."""

from hmcvt_plant.params import DrivelineParams, VehicleParams

__all__ = [
    "draft_share",
    "draft_torque",
    "motor_shaft_inertia",
    "resistance_torque",
    "vehicle_speed_per_motor_speed",
]


def motor_shaft_inertia(motor_inertia_kgm2: float, d: DrivelineParams, v: VehicleParams) -> float:
    """Return the inertia J_eq referred to the motor shaft.

    J_eq = J_m + (J_o + m r^2 / (i_f^2 eta)) / i^2: the vehicle mass is referred through
    the final drive with its efficiency (the driveline carries ``(F + m a) r / (i_f eta)``),
    then with J_o through i.

    Parameters
    ----------
    motor_inertia_kgm2 : float, >= 0
        Motor rotor inertia J_m [kg*m^2].
    d : DrivelineParams
    v : VehicleParams

    Returns
    -------
    float
        J_eq [kg*m^2].
    """
    j_out = d.output_inertia + v.mass * v.wheel_radius**2 / (d.final_drive_ratio**2 * d.efficiency)
    return motor_inertia_kgm2 + j_out / d.gear_ratio**2


def resistance_torque(d: DrivelineParams, v: VehicleParams) -> float:
    """Return the Coulomb-type load torque at the motor shaft.

    ((f_r m g + F_drawbar) r / (i_f eta) + T_bench) / i. It opposes motion when
    moving and holds the vehicle up to this value at standstill (no rolling back).

    Parameters
    ----------
    d : DrivelineParams
    v : VehicleParams

    Returns
    -------
    float
        Load torque T_R [N*m], >= 0.
    """
    force = v.rolling_resistance * v.mass * v.gravity + v.drawbar_force
    return (_output_torque(force, d, v) + v.bench_torque) / d.gear_ratio


def _output_torque(force_n: float, d: DrivelineParams, v: VehicleParams) -> float:
    """Return a force at the wheels as torque at the output shaft: F r / (i_f eta) [N*m]."""
    return force_n * v.wheel_radius / (d.final_drive_ratio * d.efficiency)


def draft_torque(d: DrivelineParams, v: VehicleParams) -> float:
    """Return the full draft rise ``draft_rise_force`` at the motor shaft [N*m].

    F_rise r / (i_f eta) / i, referred as :func:`resistance_torque` refers the drawbar pull.
    """
    return _output_torque(v.draft_rise_force, d, v) / d.gear_ratio


def draft_share(distance_m: float, v: VehicleParams) -> float:
    """Return the share of the draft rise acting after ``distance_m`` travelled [1].

    0 before ``draft_rise_start``, rising linearly to 1 over ``draft_rise_distance``.
    """
    return min(1.0, max(0.0, (distance_m - v.draft_rise_start) / v.draft_rise_distance))


def vehicle_speed_per_motor_speed(d: DrivelineParams, v: VehicleParams) -> float:
    """Return dv/dw_m = r / (i * i_f).

    Parameters
    ----------
    d : DrivelineParams
    v : VehicleParams

    Returns
    -------
    float
        Vehicle speed per motor speed [m/rad].
    """
    return v.wheel_radius / (d.gear_ratio * d.final_drive_ratio)
