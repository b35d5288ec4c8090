"""Errors raised by the co-simulation master, the archive and SSP readers and the study."""

from pathlib import Path

__all__ = [
    "AlgebraicLoopError",
    "ArchiveError",
    "ConfigurationError",
    "CosimError",
    "CosimStepError",
    "IdentificationError",
    "MissingExtraError",
    "RunError",
    "SspError",
    "StepDataError",
    "SweepInterrupted",
    "UnsafeArchiveError",
]


class CosimError(ValueError):
    """Base class of every error raised by :mod:`cosim`."""


class MissingExtraError(CosimError):
    """A feature needs an optional extra of hmcvt-cosim that is not installed."""


class ConfigurationError(CosimError):
    """The system description is inconsistent (components, connections, steps).

    Parameters
    ----------
    problems : list of str
        Every problem found, one sentence each.
    """

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))

    def __reduce__(self):  # picklable across worker processes
        return (ConfigurationError, (self.problems,))


class AlgebraicLoopError(ConfigurationError):
    """The connections close a loop of direct feedthrough.

    Parameters
    ----------
    cycle : list of str
        The variables of the loop as ``instance.variable``, in signal order.
    """

    def __init__(self, cycle: list[str]) -> None:
        self.cycle = list(cycle)
        path = " -> ".join([*self.cycle, self.cycle[0]]) if self.cycle else "?"
        super().__init__(
            [
                f"algebraic loop: {path}; a fixed-step master needs at least one output "
                "in the loop without direct feedthrough (empty 'dependencies' in the "
                "modelDescription)"
            ]
        )

    def __reduce__(self):
        return (AlgebraicLoopError, (self.cycle,))


class SspError(CosimError):
    """An SSP archive or SystemStructure.ssd cannot be read."""


class ArchiveError(CosimError):
    """A zip archive (an .ssp or .fmu) cannot be opened."""


class UnsafeArchiveError(ArchiveError):
    """An archive member would escape the extraction folder, or the archive is too large."""


class RunError(CosimError, RuntimeError):
    """A co-simulation failed while running (not its input): ``hmcvt`` exits with status 1."""


class CosimStepError(RunError):
    """An FMU call failed during the run.

    Parameters
    ----------
    instance : str
        Instance name of the failing component.
    time_s : float
        Simulation time of the failing call [s].
    status : int
        FMI status returned (2 discard, 3 error, 4 fatal).
    log : list of str
        The FMU's log messages for this instance, oldest first.
    function : str
        The FMI function that failed, e.g. ``fmi2DoStep``.

    Attributes
    ----------
    recording : numpy.ndarray or None
        Set by the master when a step failed: the rows recorded up to the last complete
        macro step (``time`` first); None otherwise. Not sent across processes.
    """

    def __init__(
        self, instance: str, time_s: float, status: int, log: list[str], function: str = ""
    ) -> None:
        self.recording = None
        self.instance = instance
        self.time_s = time_s
        self.status = status
        self.log = list(log)
        self.function = function
        labels = {1: "warning", 2: "discard", 3: "error", 4: "fatal"}
        label = labels.get(status, "illegal status")
        call = f"{function} " if function else ""
        text = f"component '{instance}': {call}failed at t = {time_s:.9g} s with status {label}"
        if self.log:
            text += "; FMU log:\n  " + "\n  ".join(self.log)
        else:
            text += " (the FMU logged nothing)"
        super().__init__(text)

    def __reduce__(self):
        return (
            CosimStepError,
            (self.instance, self.time_s, self.status, self.log, self.function),
        )


class IdentificationError(CosimError):
    """System identification cannot run with these settings or models."""


class StepDataError(IdentificationError):
    """Step-test data (a file or arrays) cannot be used for identification.

    Parameters
    ----------
    message : str
        The complete sentence: source, column, row or value, and what is allowed.
    source : str
        The file path or the name of the data set.
    column : str or None
        The column concerned, if one is.
    row : int or None
        The line number in the file (1 = header) or the sample index of arrays.
    value : str or None
        The offending value as text.
    """

    def __init__(
        self,
        message: str,
        source: str,
        column: str | None = None,
        row: int | None = None,
        value: str | None = None,
    ) -> None:
        self.source = source
        self.column = column
        self.row = row
        self.value = value
        super().__init__(message)

    def __reduce__(self):
        return (StepDataError, (self.args[0], self.source, self.column, self.row, self.value))


class SweepInterrupted(KeyboardInterrupt):
    """A batch study was stopped (Ctrl-C) after its cluster shut down.

    Parameters
    ----------
    done : int
        Scenarios with a result (finished now or found in the output).
    total : int
        Scenarios of the study.
    out : Path or None
        The file holding the finished rows (None: none was written).
    """

    def __init__(self, done: int, total: int, out: Path | None) -> None:
        self.done, self.total, self.out = done, total, out
        kept = f"{done} of {total} scenarios are in {out}" if out else f"{done} of {total} ran"
        hint = "; run the same command with --resume to finish" if out else ""
        super().__init__(f"interrupted: {kept}{hint}")

    def __reduce__(self):
        return (SweepInterrupted, (self.done, self.total, self.out))
