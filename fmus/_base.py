"""Abstract pythonfmu slave shared by the three HMCVT FMUs."""

import copy
import dataclasses
import json
import math
from abc import abstractmethod
from collections.abc import Callable, Mapping
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.fmi2slave import Fmi2Slave
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable, String

from hmcvt_ports import UNITS, Port, Ports

__all__ = ["STATE_FORMAT", "HmcvtSlave"]

#: Tag of the serialized FMU state; a state with another tag is refused.
STATE_FORMAT = "hmcvt-fmu-state/1"

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_KINDS: dict[type, type[ScalarVariable]] = {float: Real, int: Integer, bool: Boolean}
_CAUSALITY = {c.name: c for c in Fmi2Causality}
_VARIABILITY = {v.name: v for v in Fmi2Variability}


def _flat_ports(params: Any, flat: Mapping[str, Any], prefix: str = "") -> dict[str, Port]:
    """Return a parameter Port per flat name of a frozen-dataclass tree.

    Unit, description and range come from the field metadata, the start
    value from `flat` (the library's ``params_to_flat``); a tuple field
    ``name`` gives the flat names ``name_1``, ``name_2``, ...
    """
    ports: dict[str, Port] = {}
    for field in dataclasses.fields(params):
        value, name, meta = getattr(params, field.name), prefix + field.name, field.metadata
        if dataclasses.is_dataclass(value):
            ports.update(_flat_ports(value, flat, name + "_"))
            continue
        suffixes = [f"_{i}" for i in range(1, len(value) + 1)] if isinstance(value, tuple) else [""]
        for suffix in suffixes:
            item = flat[name + suffix]
            kind = next(k for k in (bool, int, float) if isinstance(item, k))
            ports[name + suffix] = Port(
                name=name + suffix,
                causality="parameter",
                description=meta.get("description", name) + suffix.replace("_", " "),
                unit=meta.get("unit", "1"),
                kind=kind,
                start=kind(item),
                min=meta.get("min"),
                max=meta.get("max"),
                exclusive_min=bool(meta.get("exclusive_min", False)),
            )
    return ports


class HmcvtSlave(Fmi2Slave):
    """Register ports and parameters; guard every FMI entry point.

    A subclass names the library's port declaration (`ports`, an
    :class:`hmcvt_ports.Ports`) and provides four hooks over one library
    simulation object (reset/step/outputs/get_state/set_state, see
    docs/conventions.md); the variables are registered from `ports`, the
    parameter dataclass and `extra_parameters`, in that order. Exceptions never
    reach the pythonfmu C++ wrapper (it would return fmi2Fatal and free the
    Python object): an invalid value
    is rejected and logged as fmi2Error, and `do_step` returns fmi2Discard
    until every rejected variable has been set to an allowed value.
    """

    #: The inputs and outputs, declared by the library object's class.
    ports: ClassVar[Ports] = Ports()
    #: Parameters of the adapter that are not fields of the parameter dataclass.
    extra_parameters: ClassVar[tuple[Port, ...]] = ()

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.start_time = 0.0
        self._phase = "instantiated"
        self._values: dict[str, Any] = {}
        self._ports: dict[str, Port] = {}
        self._faults: dict[str, str] = {}
        self._sim: Any = None
        self._dirty = True
        defaults = self.default_params()
        flat = self.flatten(defaults)
        flat_ports = _flat_ports(defaults, flat)
        if set(flat_ports) != set(flat):
            raise TypeError(f"flat parameter names differ from the dataclass: {sorted(flat)}")
        for port in (*self.ports, *flat_ports.values(), *self.extra_parameters):
            self._register(port)
        self._flat_names = list(flat_ports)
        self.parameter_names = [*self._flat_names, *(p.name for p in self.extra_parameters)]

    # -- hooks -------------------------------------------------------------------------------
    @abstractmethod
    def default_params(self) -> Any:
        """Return the library's default parameter dataclass."""

    @abstractmethod
    def flatten(self, params: Any) -> dict[str, Any]:
        """Return the flat FMU parameter values of `params`."""

    @abstractmethod
    def unflatten(self, flat: Mapping[str, Any]) -> Any:
        """Return the validated parameter dataclass (raises ValueError)."""

    @abstractmethod
    def create(self, params: Any, extra: Mapping[str, Any]) -> Any:
        """Return a fresh library object for `params` and `extra_parameters` values."""

    def _make(self, values: Mapping[str, Any]) -> Any:
        params = self.unflatten({n: values[n] for n in self._flat_names})
        return self.create(params, {p.name: values[p.name] for p in self.extra_parameters})

    @property
    def variables(self) -> tuple[Port, ...]:
        """Return every registered variable, in modelDescription order."""
        return tuple(self._ports.values())

    def parameter_problems(self, values: Mapping[str, Any]) -> list[str]:
        """Return what the FMU would refuse of these parameter start values, in its words.

        The checks are those of setting them before initialization and of
        ``fmi2ExitInitializationMode``: each value against its declared range, then the
        library's validation of the whole parameter set. Nothing is changed.

        Parameters
        ----------
        values : mapping of str to number
            Parameter name -> value; the others keep their start values.

        Returns
        -------
        list of str
            One message per problem; empty when the FMU accepts them all.
        """
        problems = []
        for name, value in values.items():
            port = self._ports.get(name)
            if port is None or port.causality != "parameter":
                known = ", ".join(self.parameter_names)
                problems.append(
                    f"{name} is not a parameter of {type(self).__name__}; known: {known}"
                )
            elif port.problem(value):
                problems.append(port.problem(value))
        if not problems:
            try:
                self._make({**self._values, **values})
            except ValueError as err:
                problems.append(f"invalid parameters: {err}")
        return problems

    # -- registration ------------------------------------------------------------------------
    def _register(self, port: Port) -> None:
        self._ports[port.name] = port
        self._values[port.name] = port.start if port.start is not None else port.kind()
        self.register_variable(
            _KINDS[port.kind](
                port.name,
                causality=_CAUSALITY[port.causality],
                variability=_VARIABILITY[port.variability],
                description=f"{port.description} [{port.unit}]",
                getter=lambda n=port.name: self._value(n),
                setter=lambda v, n=port.name: self._set(n, v),
            )
        )

    # -- values ------------------------------------------------------------------------------
    def _report(self, message: str, status: Fmi2Status = Fmi2Status.error) -> None:
        # the C++ wrapper passes the message to the FMI logger as a printf format
        self.log(f"{self.instance_name}: {message}".replace("%", "%%"), status)

    def _value(self, name: str) -> Any:
        if self._dirty and self._ports[name].causality == "output":
            self._rebuild()
        return self._values[name]

    def _set(self, name: str, value: Any) -> None:
        port = self._ports[name]
        if port.causality == "parameter" and self._phase == "step":
            self._report(f"parameter {name} is fixed: set it before initialization ends")
            return
        problem = port.problem(value)
        if problem:
            self._faults[name] = problem + " (value rejected)"
            self._report(self._faults[name])
            return
        self._faults.pop(name, None)
        self._values[name] = port.kind(value)
        self._dirty = self._dirty or port.causality == "parameter"

    def _rebuild(self) -> None:
        """Create the simulation object from the current parameter values."""
        try:
            sim = self._make(self._values)
        except ValueError as err:
            self._faults["parameters"] = f"invalid parameters: {err}"
            self._report(self._faults["parameters"])
            return
        self._faults.pop("parameters", None)
        self._sim, self._dirty = sim, False
        self._copy_outputs()

    def _copy_outputs(self) -> None:
        outputs = self._sim.outputs()
        for port in self.ports.outputs:
            self._values[port.name] = port.kind(outputs[port.name])

    def _access(self, kind: type, vrs: list[int], action: Callable[[ScalarVariable], Any]) -> list:
        result = []
        for vr in vrs:
            var = self.vars.get(vr)
            if not isinstance(var, kind):
                self._report(f"valueReference {vr} is not a {kind.__name__} variable")
                result.append(None)
                continue
            try:
                result.append(action(var))
            except Exception as err:  # an escaping exception is fmi2Fatal
                self._report(f"{var.name}: {err!r}")
                result.append(None)
        return result

    def _get(self, kind: type, vrs: list[int], default: Any) -> list:
        values = self._access(kind, vrs, lambda var: var.getter())
        return [default if v is None else v for v in values]

    def get_real(self, vrs: list[int]) -> list[float]:
        """Return real values; an unknown reference logs an error."""
        return [float(v) for v in self._get(Real, vrs, math.nan)]

    def get_integer(self, vrs: list[int]) -> list[int]:
        """Return integer values; an unknown reference logs an error."""
        return [int(v) for v in self._get(Integer, vrs, 0)]

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        """Return boolean values; an unknown reference logs an error."""
        return [bool(v) for v in self._get(Boolean, vrs, False)]

    def get_string(self, vrs: list[int]) -> list[str]:
        """Return string values; an unknown reference logs an error."""
        return [str(v) for v in self._get(String, vrs, "")]

    def _put(self, kind: type, vrs: list[int], values: list) -> None:
        pairs = dict(zip(vrs, values, strict=False))
        self._access(kind, list(pairs), lambda var: var.setter(pairs[var.value_reference]))

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        """Set real values; a rejected value logs an error."""
        self._put(Real, vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        """Set integer values; a rejected value logs an error."""
        self._put(Integer, vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        """Set boolean values; a rejected value logs an error."""
        self._put(Boolean, vrs, values)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        """Set string values; a rejected value logs an error."""
        self._put(String, vrs, values)

    # -- life cycle --------------------------------------------------------------------------
    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Remember the start time (the library objects start there)."""
        if math.isfinite(start_time):
            self.start_time, self._dirty = float(start_time), True
        else:
            self._faults["start_time"] = f"start time must be finite, got {start_time!r}"
            self._report(self._faults["start_time"])

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode (fixed parameters may still be set)."""
        self._phase = "init"

    def exit_initialization_mode(self) -> None:
        """Apply the parameters and enter step mode."""
        try:
            if self._dirty:
                self._rebuild()
        except Exception as err:  # an escaping exception is fmi2Fatal
            self._faults["parameters"] = f"cannot apply the parameters: {err!r}"
            self._report(self._faults["parameters"])
        self._phase = "step"

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the library object; False (fmi2Discard) on any problem."""
        try:
            return self._step(current_time, step_size)
        except Exception as err:  # an escaping exception is fmi2Fatal
            self._report(f"step from t = {current_time!r} s failed: {err!r}")
            return False

    def _step(self, current_time: float, step_size: float) -> bool:
        if self._phase != "step":
            self._report("fmi2DoStep called before fmi2ExitInitializationMode")
            return False
        if not (math.isfinite(current_time) and math.isfinite(step_size) and step_size > 0):
            self._report(f"step size must be finite and > 0 [s], got {step_size!r}")
            return False
        if self._faults:
            for fault in self._faults.values():
                self._report(f"step from t = {current_time!r} s discarded: {fault}")
            return False
        before = self._sim.get_state()
        inputs = {p.name: self._values[p.name] for p in self.ports.inputs}
        try:
            self._sim.step(current_time, step_size, inputs)
        except ValueError as err:
            self._sim.set_state(before)
            self._report(f"step from t = {current_time!r} s discarded: {err}")
            return False
        self._copy_outputs()
        return True

    # -- FMU state ---------------------------------------------------------------------------
    def _get_fmu_state(self) -> dict[str, Any]:
        """Return a complete, independent copy of the instance state."""
        if self._dirty and not self._faults:
            self._rebuild()
        return {
            "format": STATE_FORMAT,
            "model": type(self).__name__,
            "phase": self._phase,
            "start_time": self.start_time,
            "values": dict(self._values),
            "faults": dict(self._faults),
            "sim": None if self._sim is None else copy.deepcopy(self._sim.get_state()),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state from `_get_fmu_state`; refuse a foreign one."""
        try:
            if state.get("format") != STATE_FORMAT or state.get("model") != type(self).__name__:
                raise ValueError(state.get("invalid", "not a state of this model"))
            values = state["values"]
            sim = self._make(values)
            if state["sim"] is not None:
                sim.set_state(copy.deepcopy(state["sim"]))
        except Exception as err:  # an escaping exception is fmi2Fatal
            self._report(f"FMU state refused, instance unchanged: {err}")
            return
        self._sim, self._dirty = sim, False
        self._values = {n: port.kind(values[n]) for n, port in self._ports.items()}
        self._faults = dict(state["faults"])
        self._phase, self.start_time = state["phase"], state["start_time"]

    @classmethod
    def _fmu_state_to_bytes(cls, state: dict[str, Any]) -> bytes:
        """Serialize a state as JSON (floats round-trip exactly)."""
        try:
            return json.dumps(state, default=_plain).encode("utf-8")
        except (TypeError, ValueError) as err:
            return json.dumps({"invalid": f"state not serializable: {err}"}).encode("utf-8")

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict[str, Any]:
        """Deserialize a state; a corrupt one is refused by `_set_fmu_state`."""
        try:
            state = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as err:
            return {"invalid": f"serialized state is corrupt: {err}"}
        return state if isinstance(state, dict) else {"invalid": "serialized state is corrupt"}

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
        root.insert(list(root).index(cs) + 1, self._unit_definitions())
        index = {}
        for i, sv in enumerate(root.find("ModelVariables"), 1):
            port = self._ports[sv.get("name")]
            index[port.name] = str(i)
            typed = sv[0]
            if port.kind is float:
                typed.set("unit", port.unit)
                if port.display_unit:
                    typed.set("displayUnit", port.display_unit)
                if "start" in typed.attrib:
                    typed.set("start", repr(float(self._values[port.name])))
            for bound in ("min", "max"):
                value = getattr(port, bound)
                if value is not None and port.kind in (int, float):
                    typed.set(bound, repr(port.kind(value)))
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

    def _unit_definitions(self) -> Element:
        node = Element("UnitDefinitions")
        used = sorted({p.unit for p in self._ports.values() if p.kind is float})
        for name in used:
            exponents, displays = UNITS[name]
            unit = SubElement(node, "Unit", name=name)
            SubElement(
                unit, "BaseUnit", {k: str(exponents[k]) for k in _BASE_UNITS if k in exponents}
            )
            for display, factor in displays:
                SubElement(unit, "DisplayUnit", name=display, factor=repr(factor))
        return node


def _plain(value: Any) -> Any:
    """Convert numpy scalars and arrays to plain Python for JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"cannot serialize {type(value).__name__} in an FMU state")
