"""Run metrics kept inside the sub-steps: running extrema and located instants."""

import math
from dataclasses import dataclass, fields
from typing import Any

from hmcvt_ports import NOT_YET

__all__ = ["NOT_YET", "RunMetrics"]


@dataclass
class RunMetrics:
    """The running metrics of one run (SI), updated at every sub-step end and event.

    The start lasts from the run's start to the first instant the c1 command leaves its
    start value (the controller begins the shift); its extrema hold from then on. The
    shift lasts from c1 first transmitting torque (its piston pressure rising through
    the kiss point) to c1 locked with c0 carrying nothing (c0's pressure at or below its
    kiss point); both instants are located inside the sub-step. Before the shift starts
    the instants read :data:`NOT_YET` and the shift values 0.0; after it ends they hold.
    Extrema are taken over the samples: every sub-step end and both sides of every
    located event (the same points whatever the communication step).
    """

    peak_acceleration: float = 0.0  #: max of the vehicle acceleration over the run [m/s^2]
    peak_pressure_difference: float = 0.0  #: max |p_H - p_L| over the run [Pa]
    breakaway_time: float = NOT_YET  #: first instant the vehicle broke away [s]
    c1_command_time: float = NOT_YET  #: first instant of a c1 command [s]
    c1_command_engine_speed: float = 0.0  #: engine speed then [rad/s]
    start_min_engine_speed: float = 0.0  #: min of the engine speed in the start [rad/s]
    start_min_engine_speed_time: float = 0.0  #: its (first) instant [s]
    start_peak_jerk: float = 0.0  #: max |vehicle jerk| in the start [m/s^3]
    shift_start_time: float = NOT_YET  #: [s]
    shift_end_time: float = NOT_YET  #: [s]
    shift_start_output_torque: float = 0.0  #: at the shift start [N*m]
    shift_min_output_torque: float = 0.0  #: over the shift [N*m]
    shift_start_engine_speed: float = 0.0  #: at the shift start [rad/s]
    shift_min_engine_speed: float = 0.0  #: over the shift [rad/s]
    shift_peak_jerk: float = 0.0  #: max |jerk| of the continuous dynamics in the shift [m/s^3]
    shift_peak_acceleration_step: float = 0.0  #: max |a jump| at an event in the shift [m/s^2]
    c0_unlock_time: float = NOT_YET  #: last instant c0 broke loose [s] (a diagnostic)
    c1_lock_time: float = NOT_YET  #: last instant c1 locked [s] (a diagnostic)

    def begin(
        self, time_s: float, engine_speed_rad_s: float, pressure_difference_pa: float
    ) -> None:
        """Take the first sample: the state at the run's start (at rest, no jerk)."""
        self.start_min_engine_speed = engine_speed_rad_s
        self.start_min_engine_speed_time = time_s
        self.peak_pressure_difference = abs(pressure_difference_pa)

    @property
    def in_start(self) -> bool:
        """Return True until the first c1 command."""
        return self.c1_command_time == NOT_YET

    def c1_command(self, time_s: float, engine_speed_rad_s: float) -> None:
        """Record the first c1 command (the start's extrema hold from now on)."""
        self.c1_command_time = time_s
        self.c1_command_engine_speed = engine_speed_rad_s

    def breakaway(self, time_s: float) -> None:
        """Record a breakaway of the vehicle (the first one is kept)."""
        if self.breakaway_time == NOT_YET:
            self.breakaway_time = time_s

    @property
    def started(self) -> bool:
        """Return True once the shift has started."""
        return self.shift_start_time != NOT_YET

    @property
    def in_shift(self) -> bool:
        """Return True between the start and the end of the shift."""
        return self.started and self.shift_end_time == NOT_YET

    def start(self, time_s: float, output_torque_nm: float, engine_speed_rad_s: float) -> None:
        """Record the shift start and its reference values."""
        self.shift_start_time = time_s
        self.shift_start_output_torque = self.shift_min_output_torque = output_torque_nm
        self.shift_start_engine_speed = self.shift_min_engine_speed = engine_speed_rad_s

    def end(self, time_s: float) -> None:
        """Record the shift end (metrics of the shift hold from now on)."""
        self.shift_end_time = time_s

    def sample(
        self,
        time_s: float,
        acceleration_mps2: float,
        output_torque_nm: float,
        engine_speed_rad_s: float,
        jerk_mps3: float,
        pressure_difference_pa: float,
    ) -> None:
        """Update the extrema with one sample (the jerk counts in the start and the shift)."""
        self.peak_acceleration = max(self.peak_acceleration, acceleration_mps2)
        self.peak_pressure_difference = max(
            self.peak_pressure_difference, abs(pressure_difference_pa)
        )
        if self.in_start:
            if engine_speed_rad_s < self.start_min_engine_speed:
                self.start_min_engine_speed = engine_speed_rad_s
                self.start_min_engine_speed_time = time_s
            self.start_peak_jerk = max(self.start_peak_jerk, abs(jerk_mps3))
        if self.in_shift:
            self.shift_min_output_torque = min(self.shift_min_output_torque, output_torque_nm)
            self.shift_min_engine_speed = min(self.shift_min_engine_speed, engine_speed_rad_s)
            self.shift_peak_jerk = max(self.shift_peak_jerk, abs(jerk_mps3))

    def jump(self, before_mps2: float, after_mps2: float) -> None:
        """Record the acceleration step at a located event."""
        if self.in_shift:
            step = abs(after_mps2 - before_mps2)
            self.shift_peak_acceleration_step = max(self.shift_peak_acceleration_step, step)

    def get_state(self) -> dict[str, float]:
        """Return the metrics as plain floats."""
        return {f.name: getattr(self, f.name) for f in _FIELDS}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`get_state` exactly."""
        for f in _FIELDS:
            value = float(state[f.name])
            if not math.isfinite(value):
                raise ValueError(f"shift metric {f.name} must be finite, got {value!r}")
            setattr(self, f.name, value)


_FIELDS = fields(RunMetrics)
