"""Shift metrics kept inside the sub-steps: running extrema and the shift's instants."""

import math
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["NOT_YET", "ShiftMetrics"]

#: What an instant reads before it happens [s].
NOT_YET = -1.0


@dataclass
class ShiftMetrics:
    """The running shift metrics of one run (SI), updated at every sub-step end and event.

    The shift lasts from c1 first transmitting torque (its piston pressure rising through
    the kiss point) to c1 locked with c0 carrying nothing (c0's pressure at or below its
    kiss point); both instants are located inside the sub-step. Before the shift starts
    the instants read :data:`NOT_YET` and the shift values 0.0; after it ends they hold.
    Extrema are taken over the samples: every sub-step end and both sides of every
    located event (the same points whatever the communication step).
    """

    peak_acceleration: float = 0.0  #: max of the vehicle acceleration over the run [m/s^2]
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
        acceleration_mps2: float,
        output_torque_nm: float,
        engine_speed_rad_s: float,
        jerk_mps3: float,
    ) -> None:
        """Update the extrema with one sample (the jerk only counts in the shift)."""
        self.peak_acceleration = max(self.peak_acceleration, acceleration_mps2)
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


_FIELDS = fields(ShiftMetrics)
