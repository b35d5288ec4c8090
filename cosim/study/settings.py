"""The study's settings and constants: pedals, paper results, StudySettings, StudyResult."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from cosim.engine.master import ALGORITHMS
from cosim.errors import ConfigurationError
from cosim.study.metrics import StartMetrics
from fmus.models import FMI_VERSIONS
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.trace import PedalTrace, read_pedal_trace

__all__ = [
    "CLOSED_LOOP_PEDAL",
    "CONTROLLER_PERIOD_PARAMETER",
    "COUPLING",
    "EXPORT_PEDAL",
    "PAPER_PEDALS",
    "PAPER_RESULTS",
    "PEDAL_STEP_TIME_S",
    "SETTLE_HOLD_S",
    "SETTLE_LIMIT_S",
    "UNTIL",
    "StudyResult",
    "StudySettings",
]

PAPER_PEDALS = (0.25, 0.5, 0.75)
"""Pedal openings of the paper's study [1]."""

PAPER_RESULTS: dict[float, tuple[float, float]] = {
    0.25: (21.0, 115.0),
    0.5: (11.0, 163.0),
    0.75: (7.0, 240.0),
}
"""Paper section 4.2: pedal -> (start time [s], engine speed drop [r/min])."""

EXPORT_PEDAL = 0.5
"""Pedal opening of the study archive that :func:`export_study_ssp` writes by default [1]."""

PEDAL_STEP_TIME_S = 0.0
"""The pedal is applied at the start of the run; the plant starts at the no-load governed
engine speed of that pedal (``initial_pedal``), so that speed is "just before the start"."""

CONTROLLER_PERIOD_PARAMETER = "control_sample_period"
"""FuzzyStartController parameter holding its sample period [s]; the controller's step."""

UNTIL = ("time", "complete")
"""How a run ends: at the stop time, or (``complete``) as soon as its start is complete: the
plant held in HM1 (c1 locked, c0 without capacity) for :data:`SETTLE_HOLD_S` without a
downshift; the stop time is then the limit. A stall ends every run."""

SETTLE_HOLD_S = 10.0
"""How long HM1 must hold for a start to count as complete [s]: a start whose engine sags in
HM1 until the stall protection downshifts (25 % pedal, +10 % drawbar pull: 5.8 s after the
shift) is not complete; the engine back at its target is no proof, that start passes it."""

SETTLE_LIMIT_S = 60.0
"""The limit of a run that ends when its start completes (:meth:`StudySettings.settled`) [s]."""

COUPLING = "coupling"
"""The step that means "the coupling step": each run communicates at its controller's sample
period. Between two samples nothing the plant receives changes (a step pedal), so the plant
integrates the whole period inside (RK4 sub-steps of ``numerics_max_step``) and every metric
is that of a 5 ms step (docs/cosim.md, "Metrics and the communication step")."""


@dataclass(frozen=True)
class StudySettings:
    """Experiment settings of the study: the only source of its defaults.

    Parameters
    ----------
    stop_time_s : float, > 0
        Length of each run [s].
    step_size_s : float > 0 or "coupling"
        Macro step = the plant's and the pedal's communication step = the recording
        interval [s]; it must divide the controller's sample period (read from the
        controller FMU or a scenario's override). :data:`COUPLING`: that period itself.
        The default, 5 ms, records the study's figures at the plant's sub-step; the
        metrics do not depend on it (batch work defaults to :data:`COUPLING`).
    algorithm : {"gauss-seidel", "jacobi"}
        Master algorithm (see :class:`cosim.engine.master.Master`).
    until : {"time", "complete"}
        How a run ends (:data:`UNTIL`).
    fmi_version : {2, 3} or None
        FMI version of the FMUs that :func:`find_fmus` looks for; None: those of the
        given FMU folder, whichever version, or FMI 2.0 from ``fmus/`` or the user cache.
    pedal_trace : PedalTrace, path of its CSV file or None
        A recorded pedal every run plays instead of the study's step
        (:class:`hmcvt_plant.trace.PedalTrace`; a path is read on construction by
        :func:`hmcvt_plant.trace.read_pedal_trace`, its problems raised as
        ConfigurationError): the pedal source is a copy carrying it
        (:func:`fmus.trace_copy.pedal_trace_copy`) with ``profile = 4``.
    """

    stop_time_s: float = 30.0
    step_size_s: float | str = 0.005
    algorithm: str = "gauss-seidel"
    fmi_version: int | None = None
    until: str = "time"
    pedal_trace: PedalTrace | None = None

    def __post_init__(self) -> None:
        trace = self.pedal_trace
        if isinstance(trace, str | os.PathLike):
            try:
                object.__setattr__(self, "pedal_trace", read_pedal_trace(trace))
            except ParameterError as err:
                raise ConfigurationError([str(err)]) from err
        elif trace is not None and not isinstance(trace, PedalTrace):
            raise ConfigurationError(
                [f"pedal trace must be a PedalTrace or a CSV file's path, got {trace!r}"]
            )
        problems = []
        for name, label in (("stop_time_s", "stop time"), ("step_size_s", "step")):
            value = getattr(self, name)
            if name == "step_size_s" and value == COUPLING:
                continue
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                allowed = f' or "{COUPLING}"' if name == "step_size_s" else ""
                problems.append(f"{label} must be a finite number > 0 s{allowed}, got {value!r}")
        if self.until not in UNTIL:
            problems.append(f"until must be one of {', '.join(UNTIL)}, got {self.until!r}")
        if self.algorithm not in ALGORITHMS:
            problems.append(
                f"algorithm must be one of {', '.join(ALGORITHMS)}, got {self.algorithm!r}"
            )
        if self.fmi_version is not None and (
            isinstance(self.fmi_version, bool) or self.fmi_version not in FMI_VERSIONS
        ):
            versions = ", ".join(str(v) for v in FMI_VERSIONS)
            problems.append(f"FMI version must be one of {versions}, got {self.fmi_version!r}")
        if problems:
            raise ConfigurationError(problems)

    @classmethod
    def from_options(cls, **options: float | str | None) -> StudySettings:
        """Return settings with the given fields; a None value keeps the default.

        The pattern of FMPy's ``simulate_fmu``: the command line passes every option,
        None where the user gave none, and the defaults come from this class alone.
        """
        return cls(**_given(options))

    @classmethod
    def settled(cls, **options: float | str | None) -> StudySettings:
        """Return runs long enough to settle: each ends when its start completes or stalls.

        ``until="complete"`` within :data:`SETTLE_LIMIT_S`, at the coupling step, unless
        given: the defaults of the claims about completion and stalls (``hmcvt compare``)
        and of the tuner.
        """
        given = _given(options)
        return cls.coupled(**{"until": "complete", "stop_time_s": SETTLE_LIMIT_S, **given})

    @classmethod
    def coupled(cls, **options: float | str | None) -> StudySettings:
        """Return :meth:`from_options` with the step :data:`COUPLING` unless one is given.

        The defaults of batch work (sweeps, sensitivity) and of the exports (SSP, the
        closed-loop FMU), which need no 5 ms figures.
        """
        return cls.from_options(**{"step_size_s": COUPLING, **_given(options)})


def _given(options: Mapping[str, object]) -> dict[str, object]:
    return {k: v for k, v in options.items() if v is not None}


@dataclass(frozen=True)
class StudyResult:
    """One run of the study.

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    recording : numpy.ndarray
        Structured array, ``time`` first, then every output of the three FMUs as
        ``instance.variable`` (SI units).
    metrics : StartMetrics
    label : str
        Name of the run in tables and plots.
    overrides : mapping
        The FMU parameter values it changed, by ``"component.variable"``.
    provenance : mapping
        What made it (:func:`cosim.study.provenance.provenance`).
    """

    pedal: float
    recording: np.ndarray
    metrics: StartMetrics
    label: str = ""
    overrides: Mapping[str, float | int | bool] = field(default_factory=dict)
    provenance: Mapping[str, object] = field(default_factory=dict)


CLOSED_LOOP_PEDAL = 0.5
"""Pedal opening of the closed-loop reference result [1]."""
