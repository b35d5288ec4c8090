"""FMI 2.0 shell (pythonfmu 0.7.0) over the version-neutral adapter core."""

import math
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real

from fmus._core import HmcvtModel
from fmus._description import float_units, typed_attributes, unit_definitions

__all__ = ["Fmi2Shell"]


class Fmi2Shell(HmcvtModel, Fmi2Slave):
    """Map pythonfmu 0.7.0's calls onto :class:`fmus._core.HmcvtModel`.

    The FMU's entry module composes ``class HmcvtPlant(Fmi2Shell, HmcvtPlant)``.
    pythonfmu 0.7's setters cannot return ``fmi2Error`` without destroying the
    instance: a refused value is logged with status ``fmi2Error`` and the next
    ``fmi2DoStep`` returns ``fmi2Discard`` (docs/fmus.md, "Bad input").
    """

    _variable_types: ClassVar[dict[type, type]] = {float: Real, int: Integer, bool: Boolean}
    _causalities: ClassVar[dict[str, Any]] = {c.name: c for c in Fmi2Causality}
    _variabilities: ClassVar[dict[str, Any]] = {v.name: v for v in Fmi2Variability}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(*self.experiment)
        self._init_core()

    def _log_message(self, message: str, error: bool = True) -> None:
        # the C++ wrapper passes the message to the FMI logger as a printf format
        self.log(message.replace("%", "%%"), Fmi2Status.error if error else Fmi2Status.warning)

    # -- values ------------------------------------------------------------------------------
    def get_real(self, vrs: list[int]) -> list[float]:
        """Return real values; an unknown reference logs an error."""
        return self._get_values(float, "Real", vrs, math.nan)

    def get_integer(self, vrs: list[int]) -> list[int]:
        """Return integer values; an unknown reference logs an error."""
        return self._get_values(int, "Integer", vrs, 0)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """Return boolean values; an unknown reference logs an error."""
        return self._get_values(bool, "Boolean", vrs, False)

    def get_string(self, vrs: list[int]) -> list[str]:
        """Return string values; there are none, so every reference logs an error."""
        return self._get_values(str, "String", vrs, "")

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """Set real values; a rejected value logs an error."""
        self._set_values(float, "Real", vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """Set integer values; a rejected value logs an error."""
        self._set_values(int, "Integer", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """Set boolean values; a rejected value logs an error."""
        self._set_values(bool, "Boolean", vrs, values)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """Set string values; there are none, so every reference logs an error."""
        self._set_values(str, "String", vrs, values)

    # -- model description -------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """Return pythonfmu's modelDescription completed for `fmpy validate`."""
        root = super().to_xml(model_options or {})
        cs = root.find("CoSimulation")
        cs.attrib.update(
            needsExecutionTool="false",
            canHandleVariableCommunicationStepSize="true",
            canBeInstantiatedOnlyOncePerProcess="false",
            canGetAndSetFMUstate="true",
            canSerializeFMUstate="true",
        )
        root.insert(list(root).index(cs) + 1, unit_definitions(float_units(self.variables)))
        index = {}
        for i, sv in enumerate(root.find("ModelVariables"), 1):
            port = self._ports[sv.get("name")]
            index[port.name] = str(i)
            typed = sv[0]
            typed.attrib.update(typed_attributes(port))
            if port.kind is float and "start" in typed.attrib:
                typed.set("start", repr(float(self._values[port.name])))
        structure = root.find("ModelStructure")
        structure.clear()
        outputs = [index[p.name] for p in self.ports.outputs]
        known = " ".join(index[n] for n in self.parameter_names)
        node = SubElement(structure, "Outputs")
        for i in outputs:
            SubElement(node, "Unknown", index=i, dependencies="")
        node = SubElement(structure, "InitialUnknowns")
        for i in outputs:
            SubElement(node, "Unknown", index=i, dependencies=known)
        return root
