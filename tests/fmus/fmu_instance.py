"""One FMU instance (FMI 2.0 or 3.0) opened through fmpy, with a capturing logger."""

import itertools
from collections.abc import Callable, Mapping
from ctypes import byref
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy

__all__ = ["Instance"]


#: fmpy accessor suffix of each FMI 2.0 / 3.0 type.
_ACCESSOR = {"Real": "Real", "Integer": "Integer", "Float64": "Float64", "Int32": "Int32"}

#: componentEnvironment -> the messages list of its FMI 2.0 Instance.
_MESSAGES: dict[int, list[tuple[int, str]]] = {}
_ENVIRONMENTS = itertools.count(1)


def _route(env: int | None, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    _MESSAGES[env].append((status, message.decode("utf-8")))


#: One logger for every FMI 2.0 instance: fmpy's ``addLoggerProxy`` (which formats the
#: printf-style message) keeps a single static logger per process, so each message is routed
#: to its instance by the ``componentEnvironment`` the instance was created with.
_ROUTER = fmi2CallbackLoggerTYPE(_route)


class Instance:
    """One FMU instance (FMI 2.0 or 3.0) with a capturing FMI logger and name-based access.

    The calls that exist in both versions have the same fmpy names (``doStep``,
    ``getFMUState`` ...); :attr:`fmi3` tells which one this is.

    Parameters
    ----------
    unzipped : Path
        Extracted FMU folder.
    name : str
        Instance name.
    """

    def __init__(self, unzipped: Path, name: str) -> None:
        self.md = read_model_description(str(unzipped))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.messages: list[tuple[int, str]] = []
        self.fmi3 = self.md.fmiVersion == "3.0"
        common = {
            "unzipDirectory": str(unzipped),
            "modelIdentifier": self.md.coSimulation.modelIdentifier,
            "instanceName": name,
        }
        if self.fmi3:
            self.fmu = FMU3Slave(guid=self.md.instantiationToken, **common)
            self.fmu.instantiate(loggingOn=True, logMessage=self._log3)
            return
        environment = next(_ENVIRONMENTS)
        _MESSAGES[environment] = self.messages
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _ROUTER
        self.callbacks.componentEnvironment = environment
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(byref(self.callbacks))
        self.fmu = FMU2Slave(guid=self.md.guid, **common)
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)

    def _log3(self, env: Any, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, message.decode("utf-8")))

    def initialize(self, start_time: float | None = 0.0, **values: Any) -> "Instance":
        """Set up, set `values`, enter and exit initialization mode.

        FMI 3.0: the start time goes to ``fmi3EnterInitializationMode`` (None: 0.0).
        """
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=start_time or 0.0)
        else:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()
        return self

    def _accessor(self, name: str, action: str):
        kind = self.vars[name].type
        return getattr(self.fmu, f"{action}{_ACCESSOR.get(kind, 'Boolean')}")

    def set(self, **values: Any) -> None:
        """Set variables by name with the setter of their type."""
        for name, value in values.items():
            self._accessor(name, "set")([self.vars[name].valueReference], [value])

    def get(self, name: str) -> float:
        """Return a variable by name as a float."""
        return float(self._accessor(name, "get")([self.vars[name].valueReference])[0])

    def record(self) -> np.ndarray:
        """Return all outputs, in modelDescription order, as floats."""
        values = {}
        for kind in ("Real", "Float64", "Integer", "Int32", "Boolean"):
            names = [n for n in self.outputs if self.vars[n].type == kind]
            if names:
                vrs = [self.vars[n].valueReference for n in names]
                values.update(zip(names, self._accessor(names[0], "get")(vrs), strict=True))
        return np.array([float(values[n]) for n in self.outputs])

    def run(
        self,
        t0: float,
        steps: int,
        h: float,
        inputs: Callable[[float], Mapping[str, float]] | None = None,
    ) -> np.ndarray:
        """Do `steps` steps of `h` from `t0`; return outputs (step, signal)."""
        rows = []
        for k in range(steps):
            t = t0 + k * h
            if inputs is not None:
                self.set(**inputs(t))
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            rows.append(self.record())
        return np.array(rows)

    def errors(self) -> list[str]:
        """Return the messages logged with status fmi2Error."""
        return [m for s, m in self.messages if s == 3]
