"""FMI 3.0 shell (pythonfmu3 0.3.4) over the version-neutral adapter core."""

import math
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu3 import Fmi3Slave
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Causality, Fmi3Status, Fmi3Variability
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.variables import Boolean, Float64, Int32

from fmus._core import HmcvtModel
from fmus._description import float_units, typed_attributes, unit_definitions

__all__ = ["Fmi3Shell"]

_OK = Fmi3StepResult(status=Fmi3Status.ok)
_DISCARD = Fmi3StepResult(status=Fmi3Status.discard)


class Fmi3Shell(HmcvtModel, Fmi3Slave):
    """Map pythonfmu3 0.3.4's calls onto :class:`fmus._core.HmcvtModel`.

    The FMU's entry module composes ``class HmcvtPlant(Fmi3Shell, HmcvtPlant, Fmi3Slave)``
    (pythonfmu3 finds the class by that line). FMI 3.0 needs one independent variable:
    ``time`` [s] gets the value reference after the ports and parameters, so these have
    the same value references as in the FMI 2.0 variant. pythonfmu3 0.3.4 does not pass
    ``fmi3EnterInitializationMode``'s start time to Python: the first ``fmi3DoStep``
    fixes it (outputs read before it assume a start at 0 s; docs/fmus.md).
    """

    _variable_types: ClassVar[dict[type, type]] = {float: Float64, int: Int32, bool: Boolean}
    _causalities: ClassVar[dict[str, Any]] = {c.name: c for c in Fmi3Causality}
    _variabilities: ClassVar[dict[str, Any]] = {v.name: v for v in Fmi3Variability}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.description = type(self).description  # Fmi3SlaveBase.__init__ sets None
        self.default_experiment = DefaultExperiment(*self.experiment)
        self._init_core()
        time = Float64(
            "time",
            causality=Fmi3Causality.independent,
            variability=Fmi3Variability.continuous,
            description="Simulation time [s]",
            getter=lambda: self.time,
        )
        self.register_variable(time)
        self._time_vr = time.value_reference

    def _log_message(self, message: str, error: bool = True) -> None:
        # FMI 3 log messages are plain text
        self.log(message, Fmi3Status.error if error else Fmi3Status.warning)

    # -- values ------------------------------------------------------------------------------
    def get_float64(self, vrs: list[int]) -> list[float]:
        """Return Float64 values (``time`` too); an unknown reference logs an error."""
        vrs = list(vrs)
        if self._time_vr not in vrs:
            return self._get_values(float, "Float64", vrs, math.nan)
        others = [vr for vr in vrs if vr != self._time_vr]
        values = iter(self._get_values(float, "Float64", others, math.nan))
        return [self.time if vr == self._time_vr else next(values) for vr in vrs]

    def get_int32(self, vrs: list[int]) -> list[int]:
        """Return Int32 values; an unknown reference logs an error."""
        return self._get_values(int, "Int32", vrs, 0)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """Return Boolean values; an unknown reference logs an error."""
        return self._get_values(bool, "Boolean", vrs, False)

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        """Set Float64 values; a rejected value (or ``time``) logs an error."""
        pairs = [(vr, v) for vr, v in zip(vrs, values, strict=False) if vr != self._time_vr]
        if len(pairs) < len(vrs):
            self._report("time is the independent variable and cannot be set")
        self._set_values(float, "Float64", [vr for vr, _ in pairs], [v for _, v in pairs])

    def set_int32(self, vrs: list[int], values: list[int]) -> None:
        """Set Int32 values; a rejected value logs an error."""
        self._set_values(int, "Int32", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """Set Boolean values; a rejected value logs an error."""
        self._set_values(bool, "Boolean", vrs, values)

    # -- life cycle --------------------------------------------------------------------------
    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        """Advance the library object; fmi3Discard on any problem."""
        return _OK if super().do_step(current_time, step_size) else _DISCARD

    # -- model description -------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """Return pythonfmu3's modelDescription completed for `fmpy validate`."""
        root = super().to_xml(model_options or {})
        cs = root.find("CoSimulation")
        cs.attrib.update(
            needsExecutionTool="false",
            canHandleVariableCommunicationStepSize="true",
            canBeInstantiatedOnlyOncePerProcess="false",
            canGetAndSetFMUState="true",
            canSerializeFMUState="true",
        )
        for old in root.findall("UnitDefinitions"):
            root.remove(old)
        root.insert(list(root).index(cs) + 1, unit_definitions(float_units(self.variables) | {"s"}))
        for sv in root.find("ModelVariables"):
            if sv.get("name") == "time":
                sv.set("unit", "s")
                continue
            port = self._ports[sv.get("name")]
            sv.attrib.update(typed_attributes(port))
            if port.kind is float and "start" in sv.attrib:
                sv.set("start", repr(float(self._values[port.name])))
        structure = root.find("ModelStructure")
        structure.clear()
        vr = {port.name: str(v) for v, port in self._by_vr.items()}
        outputs = [vr[p.name] for p in self.ports.outputs]
        known = " ".join(vr[n] for n in self.parameter_names)
        for i in outputs:
            SubElement(structure, "Output", valueReference=i, dependencies="")
        for i in outputs:
            SubElement(structure, "InitialUnknown", valueReference=i, dependencies=known)
        return root
