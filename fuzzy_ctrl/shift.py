"""The HM0 -> HM1 range shift: start-complete detection, clutch phases, pressure commands.

Sampled with the controller (every control period); every duration is a whole number of
periods, ``ceil(time / T)`` (at least one for the fill and the torque phase). The phases
(:class:`ShiftPhase`, the output ``shift_phase``), counted in samples ``n`` from 1 at the
first sample of a phase:

====  ==========  ==========================================  =============================
code  phase       c0_pressure_cmd / c1_pressure_cmd           ends
====  ==========  ==========================================  =============================
0     HM0         apply / 0                                   the start-complete condition
1     FILL        apply / fill (n <= pulse), then kiss        after ``fill_time`` (and while
                                                              the protection acts)
2     TORQUE      apply (N - n) / N / kiss + (torque - kiss)  the sample after c0 reaches 0
                  n / N, N = overlap samples
3     INERTIA     0 / torque + (apply - torque) min(n, M) /   ``|c1_slip_speed| <= sync``,
                  M (M = 0: apply)                            once a slip was seen
4     HM1         0 / apply                                   the back-off: a downshift
                                                              (phase 5)
5     ABORTED     apply / 0                                   the start-complete condition
                                                              again: a new fill
====  ==========  ==========================================  =============================

The stall protection (the controller's ``hold`` / ``backoff``) freezes phases 1 to 3: the
fill's samples still run (a pulse is never lengthened), but the torque phase does not begin;
the ramps of phases 2 and 3 stop. With ``shift_protection`` = abort the back-off aborts the
shift (phase 5: c1 open, c0 applied). In HM1 the back-off (whatever ``shift_protection``)
downshifts the same way: HM1's lowest ratio is at sigma = 1, so only HM0 can unload an
engine that the load drags down there; c0 then slips until it synchronises (the plant). The
synchronisation check of phase 3 runs while frozen (a locked c1 is a fact of the plant). It
needs the slip to have been nonzero at a sample since the fill began: an open c1 never
reports exactly 0 (the plant's 0.0 means locked), so a slip of exactly 0 throughout is a
host that starts its connectors at 0.0 without wiring the plant's slip, not a measurement:
the controller then stays in the inertia phase, as with the start value, and says so once
(:data:`UNWIRED_NOTICE`).
``start_complete``, ``c1_engage`` (the fill began) and ``c0_release`` (the torque phase
began) latch until reset. See docs/controller.md.
"""

import math
from enum import IntEnum
from types import MappingProxyType
from typing import Any

from fuzzy_ctrl.params import ControllerParams, ShiftProtection

__all__ = ["SHIFT_STATE", "UNWIRED_NOTICE", "ShiftPhase", "ShiftSequence", "samples"]

_TIME_TOL = 1e-9  # fraction of a period: guards k*T against rounding


class ShiftPhase(IntEnum):
    """The phases of the start and its range shift (the output ``shift_phase``)."""

    HM0 = 0  #: the HM0 start: c0 applied, c1 open
    FILL = 1  #: c1 fills: fast-fill pulse, then kiss pressure; c0 applied
    TORQUE = 2  #: torque phase (overlap): c0 ramps to 0, c1 to the torque pressure
    INERTIA = 3  #: inertia phase: c1 rises to apply pressure until it synchronises
    HM1 = 4  #: c1 locked, c0 open: the controller's law acts in the HM1 sense
    ABORTED = 5  #: aborted by the stall protection: c0 applied, c1 open, HM0 control


# the codes as plain ints: comparing with an IntEnum member costs 70 ns a time, 11 ns an int
_HM0, _FILL, _TORQUE, _INERTIA, _HM1, _ABORTED = (int(p) for p in ShiftPhase)

#: The controller-state entries of the shift and their values after a reset.
SHIFT_STATE = MappingProxyType(
    {
        "shift_phase": int(ShiftPhase.HM0),
        "shift_samples": 0,
        "start_complete": False,
        "c0_release": False,
        "c1_engage": False,
        "slip_seen": False,
        "slip_noticed": False,
        "ratio_window": (),
        "engine_window": (),
    }
)


#: The notice when c1_slip_speed reads 0 in the inertia phase without a slip seen before.
UNWIRED_NOTICE = (
    "c1_slip_speed has been exactly 0 since the c1 fill began (an open clutch slips): taken as "
    "not wired (a host that starts its connectors at 0.0); the controller stays in the inertia "
    "phase and never enters HM1"
)


def samples(time_s: float, period_s: float) -> int:
    """Return a duration in whole control periods, rounded up (``ceil(time / T)``)."""
    return math.ceil(time_s / period_s - _TIME_TOL)


class ShiftSequence:
    """Start-complete detection and the clutch sequence of one controller.

    Parameters
    ----------
    params : ControllerParams
        Its ``shift`` group and the control period ``control_sample_period``.
    """

    def __init__(self, params: ControllerParams) -> None:
        sp, period = params.shift, params.control.sample_period
        self.params = sp
        self.window_len = max(1, round(sp.settle_window / period)) + 1
        self.fill_samples = max(1, samples(sp.fill_time, period))
        self.pulse_samples = samples(sp.fill_pulse_time, period)
        self.torque_samples = max(1, samples(sp.overlap, period))
        self.inertia_samples = samples(sp.inertia_ramp_time, period)
        self.abort = sp.protection == ShiftProtection.ABORT

    def pressures(self, phase: int, n: int) -> tuple[float, float]:
        """Return (c0_pressure_cmd, c1_pressure_cmd) [Pa] at sample `n` of `phase`."""
        sp = self.params
        full = sp.apply_pressure
        if phase == _FILL:
            return full, sp.fill_pressure if n <= self.pulse_samples else sp.kiss_pressure
        if phase == _TORQUE:
            m = self.torque_samples
            return full * (m - n) / m, sp.kiss_pressure + (
                sp.torque_pressure - sp.kiss_pressure
            ) * n / m
        if phase == _INERTIA:
            m = self.inertia_samples
            if m == 0:
                return 0.0, full
            return 0.0, sp.torque_pressure + (full - sp.torque_pressure) * min(n, m) / m
        if phase == _HM1:
            return 0.0, full
        return full, 0.0

    def _hm0_end(self, s: dict[str, Any], ratio: float, n_e: float) -> bool:
        """Return whether the start-complete condition holds at this sample."""
        sp, window, engine = self.params, s["ratio_window"], s["engine_window"]
        return (
            s["sigma_cmd"] >= 1.0
            and not s["released"]
            and len(window) == self.window_len
            and ratio >= sp.min_speed_ratio
            and max(abs(r - ratio) for r in window) <= sp.settle_tolerance * abs(ratio)
            and not (s["hold"] or s["backoff"])
            and max(abs(n - n_e) for n in engine) <= sp.engine_settle_tolerance * n_e
        )

    def update(self, s: dict[str, Any], ratio: float, n_e: float, slip: float) -> str | None:
        """Advance the shift by one sample, after the controller set sigma_cmd.

        Parameters
        ----------
        s : dict
            The controller state: its :data:`SHIFT_STATE` entries are updated; it reads
            ``sigma_cmd``, ``released``, ``hold`` and ``backoff`` of this sample.
        ratio : float
            Speed ratio [1].
        n_e : float, >= 0
            Engine speed [rad/s].
        slip : float
            c1 slip speed [rad/s].

        Returns
        -------
        str or None
            A notice for the host (:data:`UNWIRED_NOTICE`, once per reset), or None.
        """
        for values, new in ((s["ratio_window"], ratio), (s["engine_window"], n_e)):
            values.append(new)
            if len(values) > self.window_len:
                del values[0]
        phase, n = s["shift_phase"], s["shift_samples"]
        frozen = s["hold"] or s["backoff"]
        notice = None
        if slip != 0.0:
            s["slip_seen"] = True
        if phase in (_HM0, _ABORTED):
            if self._hm0_end(s, ratio, n_e):
                s["start_complete"] = s["c1_engage"] = True
                s["slip_seen"] = slip != 0.0
                phase, n = _FILL, 1
        elif phase == _HM1:
            if s["backoff"]:  # HM1 has no lower ratio than at sigma = 1: back to HM0
                phase, n = _ABORTED, 0
        elif s["backoff"] and self.abort:
            phase, n = _ABORTED, 0
        elif phase == _FILL:
            if n < self.fill_samples:
                n += 1
            elif frozen:
                n = self.fill_samples + 1  # the fill is done: wait at kiss pressure
            else:
                phase, n = _TORQUE, 1
                s["c0_release"] = True
        elif phase == _TORQUE:
            if frozen:
                pass
            elif n < self.torque_samples:
                n += 1
            else:
                phase, n = _INERTIA, 1
        elif abs(slip) <= self.params.sync_slip_speed and s["slip_seen"]:  # INERTIA
            phase, n = _HM1, 0
        else:
            if slip == 0.0 and not s["slip_noticed"]:
                s["slip_noticed"], notice = True, UNWIRED_NOTICE
            if not frozen:
                n = min(n + 1, max(1, self.inertia_samples))
        s["shift_phase"], s["shift_samples"] = phase, n
        return notice
