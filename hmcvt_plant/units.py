"""The only non-SI unit conversions of the project (r/min, MPa, bar, cm^3/rev, km/h)."""

import math

__all__ = [
    "bar_to_pa",
    "cc_rev_to_m3_rad",
    "kmh_to_m_s",
    "m3_rad_to_cc_rev",
    "m_s_to_kmh",
    "mpa_to_pa",
    "pa_to_bar",
    "pa_to_mpa",
    "rad_s_to_rpm",
    "rpm_to_rad_s",
]

_RPM = 2.0 * math.pi / 60.0
_CC_REV = 1.0e-6 / (2.0 * math.pi)


def rpm_to_rad_s(speed_rpm: float) -> float:
    """Convert a rotational speed from r/min to rad/s.

    Parameters
    ----------
    speed_rpm : float
        Rotational speed [r/min].

    Returns
    -------
    float
        Speed [rad/s].
    """
    return speed_rpm * _RPM


def rad_s_to_rpm(speed_rad_s: float) -> float:
    """Convert a rotational speed from rad/s to r/min.

    Parameters
    ----------
    speed_rad_s : float
        Rotational speed [rad/s].

    Returns
    -------
    float
        Speed [r/min].
    """
    return speed_rad_s / _RPM


def mpa_to_pa(pressure_mpa: float) -> float:
    """Convert a pressure from MPa to Pa.

    Parameters
    ----------
    pressure_mpa : float
        Pressure [MPa].

    Returns
    -------
    float
        Pressure [Pa].
    """
    return pressure_mpa * 1.0e6


def pa_to_mpa(pressure_pa: float) -> float:
    """Convert a pressure from Pa to MPa.

    Parameters
    ----------
    pressure_pa : float
        Pressure [Pa].

    Returns
    -------
    float
        Pressure [MPa].
    """
    return pressure_pa * 1.0e-6


def bar_to_pa(pressure_bar: float) -> float:
    """Convert a pressure from bar to Pa.

    Parameters
    ----------
    pressure_bar : float
        Pressure [bar].

    Returns
    -------
    float
        Pressure [Pa].
    """
    return pressure_bar * 1.0e5


def pa_to_bar(pressure_pa: float) -> float:
    """Convert a pressure from Pa to bar.

    Parameters
    ----------
    pressure_pa : float
        Pressure [Pa].

    Returns
    -------
    float
        Pressure [bar].
    """
    return pressure_pa * 1.0e-5


def cc_rev_to_m3_rad(displacement_cc_rev: float) -> float:
    """Convert a displacement from cm^3/rev to m^3/rad.

    Parameters
    ----------
    displacement_cc_rev : float
        Displacement [cm^3/rev].

    Returns
    -------
    float
        Displacement [m^3/rad].
    """
    return displacement_cc_rev * _CC_REV


def m3_rad_to_cc_rev(displacement_m3_rad: float) -> float:
    """Convert a displacement from m^3/rad to cm^3/rev.

    Parameters
    ----------
    displacement_m3_rad : float
        Displacement [m^3/rad].

    Returns
    -------
    float
        Displacement [cm^3/rev].
    """
    return displacement_m3_rad / _CC_REV


def kmh_to_m_s(speed_kmh: float) -> float:
    """Convert a speed from km/h to m/s.

    Parameters
    ----------
    speed_kmh : float
        Speed [km/h].

    Returns
    -------
    float
        Speed [m/s].
    """
    return speed_kmh / 3.6


def m_s_to_kmh(speed_m_s: float) -> float:
    """Convert a speed from m/s to km/h.

    Parameters
    ----------
    speed_m_s : float
        Speed [m/s].

    Returns
    -------
    float
        Speed [km/h].
    """
    return speed_m_s * 3.6
