"""One FMU instance of the master: typed access by variable name and the captured FMI log."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription

from cosim.archive import safe_extract
from cosim.errors import ConfigurationError, CosimStepError
from cosim.system import TICKS_PER_SECOND

__all__ = ["FmuInstance", "Variable", "base_type"]

_LOG_LINES = 50
_FMI2_ERROR = 3
_FMI2_FATAL = 4
_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
_CAST = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def base_type(fmi_type: str) -> str:
    """Return the FMI 2.0 base type of a variable type (an Enumeration is an Integer).

    The same names are the SSP connector and parameter types (``ssc:Real``, ...).
    """
    return "Integer" if fmi_type == "Enumeration" else fmi_type


@dataclass(frozen=True)
class Variable:
    """A model variable as the master needs it.

    Parameters
    ----------
    name : str
    vr : int
        Value reference, read from the modelDescription (never hard-coded).
    type : {"Real", "Integer", "Boolean", "String"}
    causality : str
        FMI causality (``input``, ``output``, ``parameter``, ...).
    """

    name: str
    vr: int
    type: str
    causality: str

    def value_problem(self, value: object) -> str | None:
        """Return why ``value`` cannot be set to this variable, or None."""
        ok = {
            "Real": isinstance(value, int | float) and not isinstance(value, bool),
            "Integer": isinstance(value, int) and not isinstance(value, bool),
            "Boolean": isinstance(value, bool),
            "String": isinstance(value, str),
        }[self.type]
        if not ok:
            return f"is {self.type}, got {type(value).__name__} {value!r}"
        if self.type == "Real" and not math.isfinite(value):
            return f"must be finite, got {value}"
        return None


class FmuInstance:
    """One FMU of the system: its variables by name, typed get/set, calls, its log.

    Parameters
    ----------
    name : str
        Instance name.
    md : fmpy.model_description.ModelDescription
    fmu_path : Path
        The FMU file.
    """

    def __init__(self, name: str, md: ModelDescription, fmu_path: Path) -> None:
        self.name = name
        self.md = md
        self.fmu_path = fmu_path
        self.vars = {
            v.name: Variable(v.name, v.valueReference, base_type(v.type), v.causality)
            for v in md.modelVariables
        }
        self.log: deque[str] = deque(maxlen=_LOG_LINES)
        self.slave: FMU2Slave | None = None
        self.fatal = False  # after fmi2Fatal no further FMI call is allowed

    @classmethod
    def open(cls, name: str, path: Path) -> FmuInstance:
        """Read the modelDescription of an FMI 2.0 co-simulation FMU.

        Raises
        ------
        ConfigurationError
            If the file is not such an FMU.
        """
        try:
            md = read_model_description(str(path))
        except Exception as err:  # fmpy raises ValidationError, zipfile.BadZipFile, KeyError...
            raise ConfigurationError(
                [f"component {name!r}: {path} is not a valid FMI 2.0 FMU: {err}"]
            ) from err
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise ConfigurationError(
                [
                    f"component {name!r}: {path} must be an FMI 2.0 co-simulation FMU, "
                    f"got FMI {md.fmiVersion} without CoSimulation"
                ]
            )
        return cls(name, md, path)

    def load(self, folder: Path, time_s: float) -> None:
        """Extract the FMU into ``folder`` (safely) and instantiate it, logging on.

        Raises
        ------
        CosimStepError
            If ``fmi2Instantiate`` fails, with the FMU's log.
        """
        unzip = safe_extract(self.fmu_path, folder)

        def logger(_env, _inst, status, _category, message) -> None:
            label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
            text = message.decode("utf-8", "replace") if message else ""
            self.log.append(f"[{label}] {text}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = callbacks  # keep the ctypes callbacks alive
        slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=str(unzip),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        try:
            slave.instantiate(callbacks=callbacks, loggingOn=True)
        except FMICallException as err:
            raise CosimStepError(self.name, time_s, err.status, list(self.log)) from err
        except Exception as err:  # fmpy raises a bare Exception on fmi2Instantiate
            raise CosimStepError(
                self.name, time_s, _FMI2_ERROR, [*self.log, str(err)], "fmi2Instantiate"
            ) from err
        self.slave = slave

    def call(self, time_ticks: int, fn: Callable, *args: object) -> object:
        """Call an FMI function of this instance; a failing status raises CosimStepError.

        Parameters
        ----------
        time_ticks : int
            Simulation time of the call [ns], for the error message.
        fn : callable
            A bound method of :attr:`slave` (or a reader / setter made here).
        """
        try:
            return fn(*args)
        except FMICallException as err:
            self.fatal = err.status == _FMI2_FATAL
            raise CosimStepError(
                self.name, time_ticks / TICKS_PER_SECOND, err.status, list(self.log), err.function
            ) from err

    def getter(self, names: Sequence[str]) -> tuple[list[str], Callable[[], list]]:
        """Return a function reading ``names`` in bulk, one FMI call per type.

        Returns
        -------
        layout : list of str
            ``names`` grouped by type (first-seen type first): the order of the values.
        read : callable
            Returns the current values in the order of ``layout``.
        """
        by_type: dict[str, list[str]] = {}
        for name in names:
            by_type.setdefault(self.vars[name].type, []).append(name)
        calls = [
            (getattr(self.slave, f"get{typ}"), [self.vars[n].vr for n in group])
            for typ, group in by_type.items()
        ]
        layout = [n for group in by_type.values() for n in group]
        if len(calls) == 1:
            fn, vrs = calls[0]
            return layout, lambda: fn(vrs)
        return layout, lambda: [v for fn, vrs in calls for v in fn(vrs)]

    def setter(self, name: str) -> Callable[[float | int | bool | str], None]:
        """Return a function setting ``name`` (converted to its FMI type)."""
        var = self.vars[name]
        fn, cast, vrs = getattr(self.slave, f"set{var.type}"), _CAST[var.type], [var.vr]
        return lambda value: fn(vrs, [cast(value)])

    def reset(self, time_s: float) -> None:
        """Return the instance to its state right after instantiation (``fmi2Reset``).

        Its log is cleared; parameters and inputs are back at their start values, so a run
        set up again from here is a run of a fresh instance (:class:`cosim.pool.InstancePool`).

        Raises
        ------
        CosimStepError
            If ``fmi2Reset`` fails.
        """
        self.log.clear()
        self.call(round(time_s * TICKS_PER_SECOND), self.slave.reset)

    def release(self) -> None:
        """Free the instance, unless it reported fmi2Fatal (then no call is allowed).

        pythonfmu 0.7.0 has already released the instance's Python objects when it
        reported the fatal error; fmi2FreeInstance would release them again and a later
        collection crashes (docs/cosim.md).
        """
        if self.slave is not None and not self.fatal:
            self.slave.freeInstance()
        self.slave = None
