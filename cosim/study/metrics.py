"""Start-quality metrics from a recording (pure functions; definitions in docs/cosim.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from cosim.study.shift import end_mode, shift_outcome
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
"""A signal counts as settled within 2 % of its final value (the identified step tests)."""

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
    pedal_step_time_s: float,
    shift_begin_s: float,
) -> float:
    """Return the start time, measured from the pedal step: the end of the HM0 sweep.

    The instant ``sigma_cmd`` last reaches 1 before the controller begins the shift (the
    c1 fill) at ``shift_begin_s``: the controller then commands the full displacement and
    holds it until the shift, which follows from it. Known at that instant (causal),
    unlike a settling band around the run's final value. A command backed off below 1
    again (stall protection) counts from its last return to 1.

    Parameters
    ----------
    time_s : array of float
        Sample times [s].
    sigma_cmd : array of float
        Commanded pump displacement ratio.
    pedal_step_time_s : float
        Instant of the pedal step [s].
    shift_begin_s : float
        Instant the controller began the shift [s]; nan: no shift in the run.

    Returns
    -------
    float
        Start time [s], or nan without a shift (or with sigma_cmd below 1 at its begin).
    """
    t, x = _arrays(time_s, sigma_cmd)
    window = (t >= pedal_step_time_s) & (t <= shift_begin_s)
    if not math.isfinite(shift_begin_s) or not window.any():
        return float("nan")
    return held_at_or_above_time(t[window], x[window], _SIGMA_FULL) - pedal_step_time_s


def engine_speed_drop(
    time_s: np.ndarray,
    engine_speed: np.ndarray,
    pedal_step_time_s: float,
    until_s: float = math.inf,
) -> tuple[float, float, float]:
    """Return the engine speed drop during the start.

    Drop = engine speed just before the start (the last sample at or before the pedal
    step: the no-load governed speed) minus the minimum engine speed after the step, up
    to ``until_s``.

    Parameters
    ----------
    time_s : array of float
        Sample times [s].
    engine_speed : array of float
        Engine speed [rad/s].
    pedal_step_time_s : float
        Instant of the pedal step [s].
    until_s : float
        The last instant of the start [s] (the study: the shift begins); inf: the run.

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
    minimum = float(np.min(w[before_idx[-1] :][t[before_idx[-1] :] <= until_s]))
    return before - minimum, before, minimum


def peak_abs(
    time_s: np.ndarray, values: np.ndarray, from_time_s: float, until_s: float = math.inf
) -> float:
    """Return ``max |values|`` over the samples from ``from_time_s`` to ``until_s`` (or nan)."""
    t, x = _arrays(time_s, values)
    sel = x[(t >= from_time_s) & (t <= until_s)]
    return float(np.max(np.abs(sel))) if sel.size else float("nan")


@dataclass(frozen=True)
class StartMetrics:
    """Start-quality metrics of one run (SI units; definitions in docs/cosim.md).

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    start_time_s : float
        Start time from the pedal step [s]: sigma_cmd's last arrival at 1 before the shift
        (:func:`start_time`); nan unless the run ends in HM1 (an incomplete start).
    engine_speed_before_rad_s, min_engine_speed_rad_s, engine_speed_drop_rad_s : float
        Engine speed before the start, its minimum during the start (up to the shift),
        and the drop (the difference) [rad/s].
    max_jerk_mps3 : float
        Peak absolute vehicle jerk during the start (pedal step to the shift) [m/s^3].
    max_pressure_difference_pa : float
        Peak absolute pressure difference p_H - p_L [Pa].
    sigma_full_time_s : float
        From the pedal step until sigma_cmd reaches 1 [s].
    hm0_end_time_s : float
        From the pedal step until the controller releases c0 (HM0 -> HM1) [s].
    min_engine_speed_time_s : float
        From the pedal step until the engine speed is lowest (paper Fig. 5) [s].
    engine_speed_recovery_rad_s : float
        How much the engine speed rises from its minimum until the shift begins (nan
        without a shift) [rad/s].
    deviation_min, deviation_max : float
        Range of the controller's engine-speed deviation E during the start (universe
        units, -5..5).
    rules_fired : tuple of int
        Table 1 rules (row-major 1..35) that reached a firing strength of at least 0.2
        at (I, E) of some sample of the start (:func:`fuzzy_ctrl.rules_fired`); they set
        the rate only for the fuzzy strategy.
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
    end_mode : str
        How the run ended (:data:`cosim.study.shift.END_MODES`): ``HM1`` for a complete
        start.
    shift_start_s, shift_end_s : float
        From the pedal step until c1 begins to carry torque, and until c1 is locked with
        c0 free (the plant's located instants) [s]; nan if not within the run.
    slip_energy_c0_j, slip_energy_c1_j : float
        Energy dissipated by slip in c0 and c1 over the run [J].
    peak_acceleration_mps2 : float
        Largest vehicle acceleration over the run [m/s^2].
    shift_peak_jerk_mps3 : float
        Largest absolute jerk of the continuous dynamics in the shift [m/s^3].
    torque_interruption_ratio : float
        The output torque's minimum in the shift over its value at the shift start [1].
    shift_engine_speed_drop_rad_s : float
        Engine speed at the shift start minus its minimum in the shift [rad/s].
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
    end_mode: str = ""
    shift_start_s: float = math.nan
    shift_end_s: float = math.nan
    slip_energy_c0_j: float = math.nan
    slip_energy_c1_j: float = math.nan
    peak_acceleration_mps2: float = math.nan
    shift_peak_jerk_mps3: float = math.nan
    torque_interruption_ratio: float = math.nan
    shift_engine_speed_drop_rad_s: float = math.nan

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
        ``deviation_min``, ``deviation_max``, ``rules_fired`` (a list), ``end_mode``,
        ``shift_start_s``, ``shift_end_s``, ``slip_energy_c0_j``, ``slip_energy_c1_j``,
        ``peak_acceleration_mps2``, ``shift_peak_jerk_mps3``, ``torque_interruption_ratio``,
        ``shift_engine_speed_drop_rpm``; a value that is not defined (nan, e.g. the start
        time of an incomplete start) is None.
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
            "end_mode": self.end_mode,
            "shift_start_s": self.shift_start_s,
            "shift_end_s": self.shift_end_s,
            "slip_energy_c0_j": self.slip_energy_c0_j,
            "slip_energy_c1_j": self.slip_energy_c1_j,
            "peak_acceleration_mps2": self.peak_acceleration_mps2,
            "shift_peak_jerk_mps3": self.shift_peak_jerk_mps3,
            "torque_interruption_ratio": self.torque_interruption_ratio,
            "shift_engine_speed_drop_rpm": rad_s_to_rpm(self.shift_engine_speed_drop_rad_s),
        }
        return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items()}

    def __str__(self) -> str:
        d = self.display()
        start = (
            f"start {d['start_time_s']:.2f} s"
            if d["start_complete"]
            else f"start not complete within the run (it ends {self.end_mode or 'unknown'})"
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

    The start lasts from the pedal step to the controller's shift begin (``c1_engage``);
    it counts as complete only if the run ends in HM1 (:func:`cosim.study.shift.end_mode`),
    otherwise its start time is nan. The shift's metrics are the plant's outputs at the
    end (:func:`cosim.study.shift.shift_outcome`).

    Parameters
    ----------
    recording : numpy.ndarray
        Structured array with ``time`` and the study's columns ``plant.engine_speed``,
        ``plant.speed_ratio``, ``plant.vehicle_jerk``, ``plant.pressure_difference``,
        ``controller.sigma_cmd``, ``controller.c0_release``, ``controller.c1_engage``,
        ``controller.shift_phase``, ``controller.intention``,
        ``controller.speed_deviation``, ``plant.transmission_range`` and the plant's
        shift outputs (:func:`cosim.study.shift.shift_outcome`).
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
    after = t >= pedal_step_time_s
    sampled = t > pedal_step_time_s  # the controller's outputs after its first sample
    shift_begin = first_true_time(t[after], recording["controller.c1_engage"][after])
    until = shift_begin if math.isfinite(shift_begin) else math.inf
    drop, before, minimum = engine_speed_drop(t, engine, pedal_step_time_s, until)
    sigma_full = first_time_at_or_above(t[after], sigma_cmd[after], _SIGMA_FULL)
    hm0_end = first_true_time(t[after], recording["controller.c0_release"][after])
    mode = end_mode(recording, math.isfinite(stall_time_s))
    start = start_time(t, sigma_cmd, pedal_step_time_s, shift_begin)
    lowest = int(np.argmin(np.where(after & (t <= until), engine, np.inf)))
    recovery = math.nan
    if math.isfinite(shift_begin):
        recovery = float(engine[np.searchsorted(t, shift_begin)]) - minimum
    in_start = sampled & (t <= until)
    deviation = recording["controller.speed_deviation"][in_start]
    fired = rules_fired(recording["controller.intention"][in_start], deviation)
    shift = shift_outcome(recording)
    return StartMetrics(
        pedal=float(pedal),
        start_time_s=start if mode == "HM1" else math.nan,
        engine_speed_before_rad_s=before,
        min_engine_speed_rad_s=minimum,
        engine_speed_drop_rad_s=drop,
        max_jerk_mps3=peak_abs(t, recording["plant.vehicle_jerk"], pedal_step_time_s, until),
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
        end_mode=mode,
        shift_start_s=shift.start_s - pedal_step_time_s,
        shift_end_s=shift.end_s - pedal_step_time_s,
        slip_energy_c0_j=shift.slip_energy_c0_j,
        slip_energy_c1_j=shift.slip_energy_c1_j,
        peak_acceleration_mps2=shift.peak_acceleration_mps2,
        shift_peak_jerk_mps3=shift.peak_jerk_mps3,
        torque_interruption_ratio=shift.torque_interruption_ratio,
        shift_engine_speed_drop_rad_s=shift.engine_speed_drop_rad_s,
    )
