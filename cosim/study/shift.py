"""The HM0 -> HM1 shift in a study recording: the plant's shift outputs, how a run ended."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim.engine.system import CONTROLLER, PLANT
from fuzzy_ctrl import ShiftPhase, StartController
from hmcvt_plant import Plant
from hmcvt_ports import Port

__all__ = ["END_MODES", "ShiftOutcome", "end_mode", "instant", "output", "shift_outcome"]

#: How a run ends (``end_mode``): in HM1 (a complete start), still in HM0, in the middle of
#: the shift, after an aborted shift (back in HM0), or with a stalled engine.
END_MODES = ("HM1", "HM0", "shifting", "aborted", "stalled")

_P, _C = Plant.ports, StartController.ports


def output(row: np.void, instance: str, port: Port) -> float:
    """Return the output ``port`` of ``instance`` in a recording's row (e.g. its last)."""
    return float(row[f"{instance}.{port.name}"])


def _plant(last: np.void, port: Port) -> float:
    return output(last, PLANT, port)


@dataclass(frozen=True)
class ShiftOutcome:
    """The shift of one run, read from the plant's outputs at the end of the recording (SI).

    The plant computes them inside its sub-steps (docs/plant.md, shift metrics), so they
    do not depend on the communication step. Instants are absolute [s]; nan where the
    shift did not start (or end) within the run.
    """

    start_s: float
    end_s: float
    slip_energy_c0_j: float
    slip_energy_c1_j: float
    peak_acceleration_mps2: float
    peak_jerk_mps3: float
    torque_interruption_ratio: float
    engine_speed_drop_rad_s: float


def instant(value: float) -> float:
    """Return an instant output of the plant or the controller, nan for "not yet" (-1)."""
    return float(value) if value >= 0.0 else math.nan


def shift_outcome(recording: np.ndarray) -> ShiftOutcome:
    """Return the :class:`ShiftOutcome` of a study recording.

    Parameters
    ----------
    recording : numpy.ndarray
        Structured array with the plant's outputs ``plant.shift_start_time``,
        ``plant.shift_end_time``, ``plant.slip_energy_c0``, ``plant.slip_energy_c1``,
        ``plant.peak_acceleration``, ``plant.shift_peak_jerk``,
        ``plant.shift_start_output_torque``, ``plant.shift_min_output_torque``,
        ``plant.shift_start_engine_speed`` and ``plant.shift_min_engine_speed``.

    Returns
    -------
    ShiftOutcome
        The torque interruption ratio is the output torque's minimum in the shift over
        its value at the shift start; the engine speed drop the engine speed at the
        shift start minus its minimum in the shift.
    """
    last = recording[-1]
    start = instant(_plant(last, _P.shift_start_time))
    started = math.isfinite(start)
    before = _plant(last, _P.shift_start_output_torque)
    ratio = _plant(last, _P.shift_min_output_torque) / before if started else math.nan
    drop = _plant(last, _P.shift_start_engine_speed) - _plant(last, _P.shift_min_engine_speed)
    return ShiftOutcome(
        start_s=start,
        end_s=instant(_plant(last, _P.shift_end_time)),
        slip_energy_c0_j=_plant(last, _P.slip_energy_c0),
        slip_energy_c1_j=_plant(last, _P.slip_energy_c1),
        peak_acceleration_mps2=_plant(last, _P.peak_acceleration),
        peak_jerk_mps3=_plant(last, _P.shift_peak_jerk) if started else math.nan,
        torque_interruption_ratio=ratio if before > 0.0 else math.nan,
        engine_speed_drop_rad_s=drop if started else math.nan,
    )


def end_mode(recording: np.ndarray, stalled: bool) -> str:
    """Return how a run ended, one of :data:`END_MODES`.

    ``stalled`` when the engine stalled; ``HM1`` when the plant ends in HM1 (its
    ``transmission_range``: c1 locked, c0 without capacity); otherwise from the
    controller's last ``shift_phase`` (:class:`fuzzy_ctrl.ShiftPhase`): ``HM0`` before
    a shift, ``aborted`` after an aborted one, ``shifting`` in between.
    """
    if stalled:
        return "stalled"
    if int(_plant(recording[-1], _P.transmission_range)) == 1:
        return "HM1"
    phase = ShiftPhase(int(recording[f"{CONTROLLER}.{_C.shift_phase.name}"][-1]))
    return {ShiftPhase.HM0: "HM0", ShiftPhase.ABORTED: "aborted"}.get(phase, "shifting")
