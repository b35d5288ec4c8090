"""The planetary train of HM1: Willis relation, c1 speeds and the torque split."""

from hmcvt_plant.params import DrivelineParams, PlanetaryParams

__all__ = [
    "c1_input_speed",
    "c1_slip_gradient",
    "carrier_speed",
    "ring_sun_torques",
    "synchronous_motor_speed",
]


def carrier_speed(engine_speed_rad_s: float, motor_speed_rad_s: float, g: PlanetaryParams) -> float:
    """Return the carrier speed from the Willis relation.

    w_c = (w_s + k w_r) / (1 + k), with the ring driven by the engine (w_r = w_e / i_r)
    and the sun by the motor through the reversing gear (w_s = -w_m / i_s).

    Parameters
    ----------
    engine_speed_rad_s : float
        Engine speed w_e [rad/s].
    motor_speed_rad_s : float
        Motor speed w_m [rad/s].
    g : PlanetaryParams

    Returns
    -------
    float
        Carrier speed w_c [rad/s].
    """
    k = g.ring_sun_ratio
    w_ring = engine_speed_rad_s / g.ring_gear_ratio
    w_sun = -motor_speed_rad_s / g.sun_gear_ratio
    return (w_sun + k * w_ring) / (1.0 + k)


def c1_input_speed(
    engine_speed_rad_s: float, motor_speed_rad_s: float, g: PlanetaryParams
) -> float:
    """Return the speed of c1's carrier half referred to the output shaft, w_c / i_1.

    Parameters
    ----------
    engine_speed_rad_s, motor_speed_rad_s : float
        w_e and w_m [rad/s].
    g : PlanetaryParams

    Returns
    -------
    float
        [rad/s]; c1 is synchronous when it equals the output shaft speed.
    """
    return carrier_speed(engine_speed_rad_s, motor_speed_rad_s, g) / g.carrier_gear_ratio


def c1_slip_gradient(g: PlanetaryParams) -> tuple[float, float, float]:
    """Return d(slip of c1 at the output shaft) / d(w_e, w_m, w_o).

    The slip w_c / i_1 - w_o is linear in the three shaft speeds; the gradient is also
    the row of c1's lock constraint and the lever of its torque on each shaft.

    Parameters
    ----------
    g : PlanetaryParams

    Returns
    -------
    tuple of 3 float
        (k / (i_r (1 + k) i_1), -1 / (i_s (1 + k) i_1), -1) [1].
    """
    k, i_1 = g.ring_sun_ratio, g.carrier_gear_ratio
    return (
        k / (g.ring_gear_ratio * (1.0 + k) * i_1),
        -1.0 / (g.sun_gear_ratio * (1.0 + k) * i_1),
        -1.0,
    )


def ring_sun_torques(carrier_torque_nm: float, g: PlanetaryParams) -> tuple[float, float]:
    """Return the ring and sun torques balancing a carrier torque (massless train).

    T_sun = T_c / (1 + k), T_ring = k T_c / (1 + k), so T_sun + T_ring = T_c and the
    power balance T_c w_c = T_sun w_sun + T_ring w_ring holds with the Willis relation.

    Parameters
    ----------
    carrier_torque_nm : float
        Torque the carrier delivers to c1 [N*m].
    g : PlanetaryParams

    Returns
    -------
    tuple of 2 float
        (T_ring, T_sun) [N*m], the torques ring and sun take from their drives.
    """
    k = g.ring_sun_ratio
    return k * carrier_torque_nm / (1.0 + k), carrier_torque_nm / (1.0 + k)


def synchronous_motor_speed(
    engine_speed_rad_s: float, g: PlanetaryParams, d: DrivelineParams
) -> float:
    """Return the motor speed at which both halves of c0 and c1 turn alike.

    With c0 locked the output shaft turns at w_m / i; c1 is synchronous when
    w_c(w_e, w_m) / i_1 = w_m / i as well:
    w_m = (k / i_r) w_e / ((1 + k) i_1 / i + 1 / i_s).

    Parameters
    ----------
    engine_speed_rad_s : float
        w_e [rad/s].
    g : PlanetaryParams
    d : DrivelineParams

    Returns
    -------
    float
        w_m [rad/s]; w_e for the default gears (the shift at sigma = 1 is synchronous).
    """
    k = g.ring_sun_ratio
    lever = (1.0 + k) * g.carrier_gear_ratio / d.gear_ratio + 1.0 / g.sun_gear_ratio
    return k / g.ring_gear_ratio * engine_speed_rad_s / lever
