"""Start-quality metrics from a recording (pure functions; definitions in docs/cosim.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from fuzzy_ctrl import rules_fired
from hmcvt_plant.units import pa_to_mpa, rad_s_to_rpm

__all__ = [
    "SETTLING_BAND_FRAC",
    "StartMetrics",
    "engine_speed_drop",
    "first_time_at_or_above",
    "first_true_time",
    "held_at_or_above_time",
    "peak_abs",
    "settling_time",
    "start_metrics",
    "start_time",
]

SETTLING_BAND_FRAC = 0.02
"""The speed ratio counts as settled within 2 % of its final value (docs/paper.md section 8)."""

_SIGMA_FULL = 1.0 - 1e-9  # sigma_cmd "reaches 1" (float tolerance of the clamp)


def _arrays(time_s: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(values, dtype=float)
    if t.ndim != 1 or t.shape != x.shape or t.size == 0:
        raise ValueError(
            f"time and values must be 1-D of equal non-zero length, got {t.shape} and {x.shape}"
        )
    if np.any(np.diff(t) <= 0):
        raise ValueError("time must be strictly increasing")
    return t, x


def first_time_at_or_above(time_s: np.ndarray, values: np.ndarray, level: float) -> float:
    """Return the first sample time at which ``values >= level``.

    A sampled (zero-order-hold) signal reaches the level at a sample instant, so no
    interpolation is done.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing.
    values : array of float
    level : float

    Returns
    -------
    float
        The time [s], or nan if the level is never reached.
    """
    t, x = _arrays(time_s, values)
    hit = np.flatnonzero(x >= level)
    return float(t[hit[0]]) if hit.size else float("nan")


def held_at_or_above_time(time_s: np.ndarray, values: np.ndarray, level: float) -> float:
    """Return the sample time from which ``values >= level`` holds to the end.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing.
    values : array of float
    level : float

    Returns
    -------
    float
        The time [s]: the first sample after the last one below ``level``; nan if the
        last sample is below ``level``.
    """
    t, x = _arrays(time_s, values)
    below = np.flatnonzero(x < level)
    if below.size == 0:
        return float(t[0])
    return float(t[below[-1] + 1]) if below[-1] < t.size - 1 else float("nan")


def first_true_time(time_s: np.ndarray, flags: np.ndarray) -> float:
    """Return the first sample time at which ``flags`` is true (nan if never) [s]."""
    return first_time_at_or_above(time_s, np.asarray(flags, dtype=float), 0.5)


def settling_time(
    time_s: np.ndarray,
    values: np.ndarray,
    band_frac: float = SETTLING_BAND_FRAC,
    final: float | None = None,
) -> float:
    """Return when ``values`` enters and stays within a band around its final value.

    The band is ``|x - final| <= band_frac * |final|``. The entry instant is
    interpolated linearly between the last sample outside the band and the next one.

    Parameters
    ----------
    time_s : array of float
        Sample times [s], strictly increasing.
    values : array of float
    band_frac : float, > 0
        Half-width of the band relative to the final value.
    final : float or None
        The final value; None takes the last sample.

    Returns
    -------
    float
        The entry time [s]; the first sample time if the signal never leaves the band.
    """
    if not band_frac > 0:
        raise ValueError(f"band_frac must be > 0, got {band_frac}")
    t, x = _arrays(time_s, values)
    target = float(x[-1]) if final is None else float(final)
    half = band_frac * abs(target)
    outside = np.flatnonzero(np.abs(x - target) > half)
    if outside.size == 0:
        return float(t[0])
    i = int(outside[-1])
    if i == t.size - 1:
        return float("nan")
    edge = target + half if x[i] > target else target - half
    frac = (edge - x[i]) / (x[i + 1] - x[i])
    return float(t[i] + frac * (t[i + 1] - t[i]))


def start_time(
    time_s: np.ndarray,
    sigma_cmd: np.ndarray,
    speed_ratio: np.ndarray,
    pedal_step_time_s: float,
    *,
    band_frac: float = SETTLING_BAND_FRAC,
    min_hold_s: float = 1.0,
) -> float:
    """Return the start time, measured from the pedal step.

    Start time = the later of (``sigma_cmd`` reaches 1 and stays there) and (the speed
    ratio enters and stays within ``band_frac`` of its final value), minus the pedal
    step instant. A start whose command is backed off below 1 again (stall protection)
    counts only from its last return to 1.

    Parameters
    ----------
    time_s : array of float
        Sample times [s].
    sigma_cmd : array of float within [0, 1]
        Commanded pump displacement ratio.
    speed_ratio : array of float
        Output/engine speed ratio.
    pedal_step_time_s : float
        Instant of the pedal step [s].
    band_frac : float, > 0
        Settling band relative to the final speed ratio.
    min_hold_s : float, >= 0
        The recording must continue at least this long after the start instant,
        otherwise "stays within the band" is not shown and nan is returned [s].

    Returns
    -------
    float
        Start time [s], or nan if sigma_cmd is below 1 at the end or the run is too short.
    """
    t, _ = _arrays(time_s, sigma_cmd)
    after = t >= pedal_step_time_s
    if not after.any():
        return float("nan")
    t_sigma = held_at_or_above_time(t[after], np.asarray(sigma_cmd)[after], _SIGMA_FULL)
    t_ratio = settling_time(t[after], np.asarray(speed_ratio)[after], band_frac)
    instant = max(t_sigma, t_ratio)
    if not np.isfinite(instant) or t[-1] - instant < min_hold_s:
        return float("nan")
    return float(instant - pedal_step_time_s)


def engine_speed_drop(
    time_s: np.ndarray, engine_speed: np.ndarray, pedal_step_time_s: float
) -> tuple[float, float, float]:
    """Return the engine speed drop during the start.

    Drop = engine speed just before the start (the last sample at or before the pedal
    step: the no-load governed speed) minus the minimum engine speed after the step.

    Parameters
    ----------
    time_s : array of float
        Sample times [s].
    engine_speed : array of float
        Engine speed [rad/s].
    pedal_step_time_s : float
        Instant of the pedal step [s].

    Returns
    -------
    drop, before, minimum : float
        All in rad/s.
    """
    t, w = _arrays(time_s, engine_speed)
    before_idx = np.flatnonzero(t <= pedal_step_time_s)
    if before_idx.size == 0:
        raise ValueError(
            f"the recording starts at {t[0]} s, after the pedal step at {pedal_step_time_s} s"
        )
    before = float(w[before_idx[-1]])
    minimum = float(np.min(w[before_idx[-1] :]))
    return before - minimum, before, minimum


def peak_abs(time_s: np.ndarray, values: np.ndarray, from_time_s: float) -> float:
    """Return ``max |values|`` over the samples at or after ``from_time_s`` (nan if none)."""
    t, x = _arrays(time_s, values)
    sel = x[t >= from_time_s]
    return float(np.max(np.abs(sel))) if sel.size else float("nan")


@dataclass(frozen=True)
class StartMetrics:
    """Start-quality metrics of one run (SI units; definitions in docs/cosim.md).

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    start_time_s : float
        Start time from the pedal step [s] (nan: no complete start).
    engine_speed_before_rad_s, min_engine_speed_rad_s, engine_speed_drop_rad_s : float
        Engine speed before the start, its minimum during the start, and the drop
        (the difference) [rad/s].
    max_jerk_mps3 : float
        Peak absolute vehicle jerk after the pedal step [m/s^3].
    max_pressure_difference_pa : float
        Peak absolute pressure difference p_H - p_L [Pa].
    sigma_full_time_s : float
        From the pedal step until sigma_cmd reaches 1 [s].
    hm0_end_time_s : float
        From the pedal step until the controller releases c0 (HM0 -> HM1) [s].
    min_engine_speed_time_s : float
        From the pedal step until the engine speed is lowest (paper Fig. 5) [s].
    engine_speed_recovery_rad_s : float
        How much the engine speed rises from its minimum until the HM0 end (nan without
        one) [rad/s].
    deviation_min, deviation_max : float
        Range of the controller's engine-speed deviation E after the pedal step
        (universe units, -5..5).
    rules_fired : tuple of int
        Table 1 rules (row-major 1..35) that reached a firing strength of at least 0.2
        at (I, E) of some sample (:func:`fuzzy_ctrl.rules_fired`); they set the rate only
        for the fuzzy strategy.
    strategy : str
        The controller's strategy (``fuzzy``, ``ramp``, ``pi``), "" if not known.
    pedal_profile : str
        The pedal source's profile (``step``, ``ramp``, ``pwl``, ``tipin``:
        ``hmcvt_plant.driver.PROFILE_NAMES``), "" if not known.
    pedal_profile_parameters : mapping
        The parameters that profile uses (``hmcvt_plant.driver.profile_parameters``).
    stall_time_s : float
        From the pedal step until the engine stalled and the run ended [s] (nan: no
        stall); the other metrics are then those of the recording up to the stall.
    """

    pedal: float
    start_time_s: float
    engine_speed_before_rad_s: float
    min_engine_speed_rad_s: float
    engine_speed_drop_rad_s: float
    max_jerk_mps3: float
    max_pressure_difference_pa: float
    sigma_full_time_s: float
    hm0_end_time_s: float
    min_engine_speed_time_s: float = math.nan
    engine_speed_recovery_rad_s: float = math.nan
    deviation_min: float = math.nan
    deviation_max: float = math.nan
    rules_fired: tuple[int, ...] = ()
    strategy: str = ""
    pedal_profile: str = ""
    pedal_profile_parameters: Mapping[str, float | int | list[float]] = field(default_factory=dict)
    stall_time_s: float = math.nan

    def as_dict(self) -> dict[str, float]:
        """Return the fields as a plain dict (SI units)."""
        return asdict(self)

    @property
    def start_complete(self) -> bool:
        """Whether the start completed within the recording (a finite start time)."""
        return math.isfinite(self.start_time_s)

    @property
    def stalled(self) -> bool:
        """Whether the engine stalled, ending the run (a finite stall time)."""
        return math.isfinite(self.stall_time_s)

    def display(self) -> dict[str, float | bool | None]:
        """Return the metrics in display units; the one conversion for tables and JSON.

        Keys: ``pedal`` [1], ``pedal_profile``, ``pedal_profile_parameters`` (a dict),
        ``strategy``, ``start_complete``, ``start_time_s``, ``stalled``, ``stall_time_s``,
        ``engine_speed_drop_rpm``, ``max_jerk_mps3``, ``engine_speed_before_rpm``,
        ``min_engine_speed_rpm``, ``min_engine_speed_time_s``, ``engine_speed_recovery_rpm``,
        ``max_pressure_difference_mpa``, ``sigma_full_time_s``, ``hm0_end_time_s``,
        ``deviation_min``, ``deviation_max``, ``rules_fired`` (a list); a value that is not
        defined (nan, e.g. the start time of an incomplete start) is None.
        """
        row = {
            "pedal": self.pedal,
            "pedal_profile": self.pedal_profile,
            "pedal_profile_parameters": dict(self.pedal_profile_parameters),
            "strategy": self.strategy,
            "start_complete": self.start_complete,
            "start_time_s": self.start_time_s,
            "stalled": self.stalled,
            "stall_time_s": self.stall_time_s,
            "engine_speed_drop_rpm": rad_s_to_rpm(self.engine_speed_drop_rad_s),
            "max_jerk_mps3": self.max_jerk_mps3,
            "engine_speed_before_rpm": rad_s_to_rpm(self.engine_speed_before_rad_s),
            "min_engine_speed_rpm": rad_s_to_rpm(self.min_engine_speed_rad_s),
            "min_engine_speed_time_s": self.min_engine_speed_time_s,
            "engine_speed_recovery_rpm": rad_s_to_rpm(self.engine_speed_recovery_rad_s),
            "max_pressure_difference_mpa": pa_to_mpa(self.max_pressure_difference_pa),
            "sigma_full_time_s": self.sigma_full_time_s,
            "hm0_end_time_s": self.hm0_end_time_s,
            "deviation_min": self.deviation_min,
            "deviation_max": self.deviation_max,
            "rules_fired": list(self.rules_fired),
        }
        return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}

    def __str__(self) -> str:
        d = self.display()
        start = (
            f"start {d['start_time_s']:.2f} s"
            if d["start_complete"]
            else "start not complete within the run"
        )
        if self.stalled:
            start = f"engine stalled at {self.stall_time_s:.2f} s (metrics up to the stall)"
        return (
            f"pedal {100 * self.pedal:g} %: {start}; engine speed drop "
            f"{d['engine_speed_drop_rpm']:.1f} r/min ({d['engine_speed_before_rpm']:.0f} -> "
            f"{d['min_engine_speed_rpm']:.0f} r/min); peak jerk {d['max_jerk_mps3']:.2f} m/s^3; "
            f"peak dp {d['max_pressure_difference_mpa']:.2f} MPa"
        )


def start_metrics(
    recording: np.ndarray,
    pedal: float,
    pedal_step_time_s: float,
    strategy: str = "",
    stall_time_s: float = math.nan,
    *,
    pedal_profile: str = "",
    pedal_profile_parameters: Mapping[str, float | int | list[float]] | None = None,
) -> StartMetrics:
    """Compute :class:`StartMetrics` from a study recording.

    A start counts as complete only if the controller also released c0 (the HM0 -> HM1
    shift) within the recording; otherwise its start time is nan.

    Parameters
    ----------
    recording : numpy.ndarray
        Structured array with ``time`` and the study's columns ``plant.engine_speed``,
        ``plant.speed_ratio``, ``plant.vehicle_jerk``, ``plant.pressure_difference``,
        ``controller.sigma_cmd``, ``controller.c0_release``, ``controller.intention``
        and ``controller.speed_deviation``.
    pedal : float
        Pedal opening of the run [1].
    pedal_step_time_s : float
        Instant of the pedal step [s].
    strategy : str
        The controller's strategy, reported as is.
    stall_time_s : float
        The instant the engine stalled, ending ``recording`` there [s]; nan: no stall.
    pedal_profile : str
        The pedal's profile, reported as is.
    pedal_profile_parameters : mapping or None
        The parameters of that profile, reported as is.

    Returns
    -------
    StartMetrics
    """
    t = recording["time"]
    sigma_cmd = recording["controller.sigma_cmd"]
    engine = recording["plant.engine_speed"]
    drop, before, minimum = engine_speed_drop(t, engine, pedal_step_time_s)
    after = t >= pedal_step_time_s
    sampled = t > pedal_step_time_s  # the controller's outputs after its first sample
    sigma_full = first_time_at_or_above(t[after], sigma_cmd[after], _SIGMA_FULL)
    hm0_end = first_true_time(t[after], recording["controller.c0_release"][after])
    start = start_time(t, sigma_cmd, recording["plant.speed_ratio"], pedal_step_time_s)
    lowest = int(np.argmin(np.where(after, engine, np.inf)))
    recovery = math.nan
    if math.isfinite(hm0_end):
        recovery = float(engine[np.searchsorted(t, hm0_end)]) - minimum
    deviation = recording["controller.speed_deviation"][sampled]
    fired = rules_fired(recording["controller.intention"][sampled], deviation)
    return StartMetrics(
        pedal=float(pedal),
        start_time_s=start if math.isfinite(hm0_end) else math.nan,
        engine_speed_before_rad_s=before,
        min_engine_speed_rad_s=minimum,
        engine_speed_drop_rad_s=drop,
        max_jerk_mps3=peak_abs(t, recording["plant.vehicle_jerk"], pedal_step_time_s),
        max_pressure_difference_pa=peak_abs(
            t, recording["plant.pressure_difference"], pedal_step_time_s
        ),
        sigma_full_time_s=sigma_full - pedal_step_time_s,
        hm0_end_time_s=hm0_end - pedal_step_time_s,
        min_engine_speed_time_s=float(t[lowest]) - pedal_step_time_s,
        engine_speed_recovery_rad_s=recovery,
        deviation_min=float(np.min(deviation)) if deviation.size else math.nan,
        deviation_max=float(np.max(deviation)) if deviation.size else math.nan,
        rules_fired=tuple(int(k) for k in fired),
        strategy=strategy,
        pedal_profile=pedal_profile,
        pedal_profile_parameters=dict(pedal_profile_parameters or {}),
        stall_time_s=stall_time_s - pedal_step_time_s,
    )
