"""Start-quality metrics from a recording (pure functions; definitions in docs/cosim.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from cosim.engine.system import CONTROLLER, PLANT
from cosim.study.shift import end_mode, instant, output, shift_outcome
from fuzzy_ctrl import StartController, rules_fired
from hmcvt_plant import Plant
from hmcvt_plant.units import pa_to_mpa, rad_s_to_rpm
from hmcvt_ports import Port

__all__ = [
    "SETTLING_BAND_FRAC",
    "StartMetrics",
    "first_time_at_or_above",
    "first_true_time",
    "intention_series",
    "settling_time",
    "start_metrics",
]

SETTLING_BAND_FRAC = 0.02
"""A signal counts as settled within 2 % of its final value (the identified step tests)."""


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


def intention_series(recording: np.ndarray) -> dict[str, list[float]]:
    """Return the controller's driving intention I over a run, where it changes.

    ``{"time_s": [...], "value": [...]}``: the recorded ``controller.intention`` at the
    first row, at every row where it differs from the row before and at the last row; each
    value holds until the next time (a step plot, ``drawstyle="steps-post"``). The
    controller sets I at each sample from the pedal and the filtered pedal rate
    (docs/controller.md), so a steady pedal gives a few points and a moving one a point
    per sample.
    """
    t = np.asarray(recording["time"], dtype=float)
    value = np.asarray(recording[f"{CONTROLLER}.{_C.intention.name}"], dtype=float)
    keep = np.ones(t.size, dtype=bool)
    keep[1:-1] = value[1:-1] != value[:-2]
    return {"time_s": t[keep].tolist(), "value": value[keep].tolist()}


@dataclass(frozen=True)
class StartMetrics:
    """Start-quality metrics of one run (SI units; definitions in docs/cosim.md).

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    start_time_s : float
        Start time from the pedal step [s]: sigma_cmd's last arrival at 1 before the
        shift began (the controller's ``sigma_last_full_time``, a sample instant); nan
        unless the run ends in HM1 (an incomplete start).
    engine_speed_before_rad_s, min_engine_speed_rad_s, engine_speed_drop_rad_s : float
        Engine speed before the start (the last row at or before the pedal step), its
        minimum during the start (the plant's ``start_min_engine_speed``: up to the
        first c1 command), and the drop (the difference) [rad/s].
    max_jerk_mps3 : float
        Peak absolute vehicle jerk during the start (the plant's ``start_peak_jerk``)
        [m/s^3].
    max_pressure_difference_pa : float
        Peak absolute pressure difference p_H - p_L over the run [Pa].
    sigma_full_time_s : float
        From the pedal step until sigma_cmd first reaches 1 (a sample instant) [s].
    hm0_end_time_s : float
        From the pedal step until the controller releases c0 (HM0 -> HM1) [s].
    min_engine_speed_time_s : float
        From the pedal step until the engine speed is lowest in the start (paper Fig. 5)
        [s].
    engine_speed_recovery_rad_s : float
        How much the engine speed rises from its minimum until the first c1 command (nan
        without one) [rad/s].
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

    The start lasts from the pedal step to the controller's shift begin; it counts as
    complete only if the run ends in HM1 (:func:`cosim.study.shift.end_mode`), otherwise
    its start time is nan. Extrema and instants are the plant's and the controller's
    outputs at the end of the recording (docs/cosim.md, "Metrics and the communication
    step"): located and sampled inside the FMUs, they do not depend on the communication
    step. Only E's range and the fired rules come from the rows: every controller
    sample is recorded at least once at any step that divides the controller period.

    Parameters
    ----------
    recording : numpy.ndarray
        Structured array with ``time`` and every output of the study's plant and
        controller (``plant.*``, ``controller.*``).
    pedal : float
        Pedal opening of the run [1].
    pedal_step_time_s : float
        Instant of the pedal step [s]; the recording must start at or before it.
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
    if t.size == 0 or t[0] > pedal_step_time_s:
        first = t[0] if t.size else math.nan
        raise ValueError(
            f"the recording starts at {first} s, after the pedal step at {pedal_step_time_s} s"
        )
    last = recording[-1]

    def plant(port: Port) -> float:
        return output(last, PLANT, port)

    def controller(port: Port) -> float:
        return output(last, CONTROLLER, port)

    before = float(recording[f"{PLANT}.{_P.engine_speed.name}"][t <= pedal_step_time_s][-1])
    minimum = plant(_P.start_min_engine_speed)
    shift_begin = instant(controller(_C.shift_begin_time))
    recovery = math.nan
    if math.isfinite(instant(plant(_P.c1_command_time))):
        recovery = plant(_P.c1_command_engine_speed) - minimum
    mode = end_mode(recording, math.isfinite(stall_time_s))
    start = instant(controller(_C.sigma_last_full_time)) if math.isfinite(shift_begin) else math.nan
    engaged = recording[f"{CONTROLLER}.{_C.c1_engage.name}"]
    rows = t > pedal_step_time_s  # the controller's outputs after its first sample
    if engaged.any():
        rows &= np.arange(t.size) <= int(np.argmax(engaged))
    deviation = recording[f"{CONTROLLER}.{_C.speed_deviation.name}"][rows]
    fired = rules_fired(recording[f"{CONTROLLER}.{_C.intention.name}"][rows], deviation)
    shift = shift_outcome(recording)
    return StartMetrics(
        pedal=float(pedal),
        start_time_s=start - pedal_step_time_s if mode == "HM1" else math.nan,
        engine_speed_before_rad_s=before,
        min_engine_speed_rad_s=minimum,
        engine_speed_drop_rad_s=before - minimum,
        max_jerk_mps3=plant(_P.start_peak_jerk),
        max_pressure_difference_pa=plant(_P.peak_pressure_difference),
        sigma_full_time_s=instant(controller(_C.sigma_full_time)) - pedal_step_time_s,
        hm0_end_time_s=instant(controller(_C.c0_release_time)) - pedal_step_time_s,
        min_engine_speed_time_s=plant(_P.start_min_engine_speed_time) - pedal_step_time_s,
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


_P, _C = Plant.ports, StartController.ports
