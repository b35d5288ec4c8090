"""FMI-version-neutral core of the FMU adapters: variables, checks, life cycle, FMU state.

An adapter (``fmus/plant.py``, ...) subclasses :class:`HmcvtModel` and names its library's
ports, parameter dataclass and hooks; it imports no FMI library. A shell (``fmus/_fmi2.py``
for pythonfmu, ``fmus/_fmi3.py`` for pythonfmu3) maps its FMI library's calls onto this
core; the build composes ``class HmcvtPlant(Fmi2Shell, HmcvtPlant)`` (or the FMI 3 shell)
in the FMU's entry module. Both variants therefore have the same variables, value
references, checks, log messages and state.
"""

import copy
import json
import math
from abc import abstractmethod
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

from hmcvt_ports import Port, Ports, parameter_ports

__all__ = [
    "START_VALUES_FILE",
    "STATE_FORMAT",
    "DefaultExperiment",
    "HmcvtModel",
]

#: Tag of the serialized FMU state; a state with another tag is refused.
STATE_FORMAT = "hmcvt-fmu-state/2"

#: A JSON object {variable: value} under ``resources/``; when present, its values replace
#: the declared start values at instantiation (the FMU Container's embedded copies).
START_VALUES_FILE = "start_values.json"

#: Where the life cycle stands, in the words of a refusal ("... is not allowed <text>").
_PHASE_TEXT = {
    "instantiated": "before the initialization mode (enterInitializationMode ... exit first)",
    "init": "in the initialization mode",
    "step": "after the initialization mode",
    "terminated": "after terminate (reset the instance to start again)",
}


class DefaultExperiment(NamedTuple):
    """The default experiment of an FMU (``fmpy simulate`` without options) [s]."""

    start_time: float
    stop_time: float
    step_size: float


class HmcvtModel:
    """Register ports and parameters; guard every FMI entry point; FMU state.

    A subclass names the library's port declaration (`ports`, an
    :class:`hmcvt_ports.Ports`), its `description` and `experiment`, and provides three
    hooks over one library simulation object (reset/step/outputs/get_state/set_state,
    see docs/conventions.md); the variables are registered from `ports`, the parameter
    dataclass and `extra_parameters`, in that order, so their value references are
    0, 1, 2, ... in both FMI versions. Exceptions never reach a pythonfmu C++ wrapper
    (it would report a fatal error and free the Python object): an invalid value is
    rejected and logged as an error, and `do_step` returns False (a discarded step)
    until every rejected variable has been set to an allowed value.

    A shell calls :meth:`_init_core` after its FMI base class's ``__init__``, names its
    FMI library's variable classes, causalities and variabilities (the three mappings
    below; its base provides ``register_variable``) and provides :meth:`_log_message`.
    """

    #: The shell's FMI variable class of each Python kind (float: Real or Float64, ...).
    _variable_types: ClassVar[Mapping[type, Any]]
    #: The shell's causality and variability enum members by FMI name.
    _causalities: ClassVar[Mapping[str, Any]]
    _variabilities: ClassVar[Mapping[str, Any]]

    #: The inputs and outputs, declared by the library object's class.
    ports: ClassVar[Ports] = Ports()
    #: Parameters of the adapter that are not fields of the parameter dataclass.
    extra_parameters: ClassVar[tuple[Port, ...]] = ()
    #: modelDescription description.
    description: ClassVar[str] = ""
    #: The default experiment.
    experiment: ClassVar[DefaultExperiment]

    def _init_core(self) -> None:
        """Register every variable (`_declare`) and set the start values."""
        self.start_time = 0.0
        self.time = 0.0  # the last communication point [s]
        self._start_known = False  # set by setup_experiment; else the first step fixes it
        self._phase = "instantiated"
        self._values: dict[str, Any] = {}
        self._ports: dict[str, Port] = {}
        self._by_vr: dict[int, Port] = {}
        self._faults: dict[str, str] = {}
        self._sim: Any = None
        self._dirty = True
        defaults = self.default_params()
        flat_ports = parameter_ports(defaults)
        for port in (*self.ports, *flat_ports.values(), *self.extra_parameters):
            self._ports[port.name] = port
            self._values[port.name] = port.kind() if port.start is None else port.kind(port.start)
            self._by_vr[self._declare(port)] = port
        self._flat_names = list(flat_ports)
        self._input_names = tuple(p.name for p in self.ports.inputs)
        self._output_kinds = tuple((p.name, p.kind) for p in self.ports.outputs)
        self._real_outputs = tuple(p.name for p in self.ports.outputs if p.kind is float)
        self._reads: dict[tuple, tuple[tuple[str, ...], bool]] = {}  # (label, *vrs) -> names
        self._writes: dict[tuple, tuple[str, ...]] = {}
        self.parameter_names = [*self._flat_names, *(p.name for p in self.extra_parameters)]
        self._apply_start_values_file()

    def _apply_start_values_file(self) -> None:
        """Set the values of ``resources/start_values.json``, if the FMU has one.

        They are set as a host sets start values, so a refused one is logged and leaves
        a fault (the steps are discarded); so is an unreadable file.
        """
        resources = getattr(self, "resources", None)  # the FMI library's resources folder
        path = Path(resources) / START_VALUES_FILE if resources else None
        if path is None or not path.is_file():
            return
        try:
            values = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(values, dict):
                raise ValueError("not a JSON object")
        except (OSError, ValueError) as err:
            self._faults[START_VALUES_FILE] = f"{START_VALUES_FILE} unreadable: {err}"
            self._report(self._faults[START_VALUES_FILE])
            return
        for name, value in values.items():
            try:
                if name not in self._ports:
                    raise ValueError("no such variable")
                self._set(name, value)
            except Exception as err:  # an escaping exception is fatal for the wrapper
                self._faults[name] = f"{START_VALUES_FILE}: {name}: {err}"
                self._report(self._faults[name])

    # -- shell hooks -------------------------------------------------------------------------
    def _declare(self, port: Port) -> int:
        """Register `port` as a variable of the shell's FMI library; return its value reference."""
        variable = self._variable_types[port.kind](
            port.name,
            causality=self._causalities[port.causality],
            variability=self._variabilities[port.variability],
            description=f"{port.description} [{port.unit}]",
            getter=lambda n=port.name: self._value(n),
            setter=lambda v, n=port.name: self._set(n, v),
        )
        self.register_variable(variable)
        return variable.value_reference

    @abstractmethod
    def _log_message(self, message: str, error: bool = True) -> None:
        """Queue `message` for the host's logger, with error status or as a warning."""

    # -- model hooks -------------------------------------------------------------------------
    @abstractmethod
    def default_params(self) -> Any:
        """Return the library's default parameter dataclass."""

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

        The checks are those of setting them before initialization and of leaving
        initialization mode: each value against its declared range, then the library's
        validation of the whole parameter set. Nothing is changed.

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

    # -- values ------------------------------------------------------------------------------
    def _report(self, message: str, error: bool = True) -> None:
        self._log_message(f"{self.instance_name}: {message}", error)

    def _value(self, name: str) -> Any:
        if self._dirty and self._ports[name].causality == "output":
            self._rebuild()
        return self._values[name]

    def _set(self, name: str, value: Any) -> None:
        port = self._ports[name]
        if port.causality == "output":
            self._report(f"{name} is an output and cannot be set (value ignored)")
            return
        if self._phase == "terminated":
            self._report(f"{name} not set: the instance is terminated (reset it to start again)")
            return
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
            outputs = self._finite_outputs(sim)
        except (ValueError, ArithmeticError) as err:
            self._faults["parameters"] = f"invalid parameters: {_reason(err)}"
            self._report(self._faults["parameters"])
            return
        self._faults.pop("parameters", None)
        self._sim, self._dirty = sim, False
        self._copy_outputs(outputs)

    def _finite_outputs(self, sim: Any) -> Mapping[str, Any]:
        """Return the library object's outputs; FloatingPointError if a real one is not finite."""
        outputs = sim.outputs()
        if math.isfinite(sum(outputs[name] for name in self._real_outputs)):
            return outputs  # all finite (one sum per step; an overflowing sum is looked into)
        bad = [
            f"{name} = {outputs[name]!r}"
            for name in self._real_outputs
            if not math.isfinite(outputs[name])
        ]
        if bad:
            raise FloatingPointError(f"non-finite output {', '.join(bad)}")
        return outputs

    def _copy_outputs(self, outputs: Mapping[str, Any]) -> None:
        values = self._values
        for name, kind in self._output_kinds:
            values[name] = kind(outputs[name])

    def _names(self, kind: type, vrs: list[int]) -> tuple[str, ...] | None:
        """Return the names of `vrs` if every one is a `kind` variable, else None."""
        ports = [self._by_vr.get(vr) for vr in vrs]
        if any(port is None or port.kind is not kind for port in ports):
            return None
        return tuple(port.name for port in ports)

    def _refused(self, label: str, vr: int) -> None:
        self._report(f"valueReference {vr} is not a {label} variable")

    def _get_value(self, kind: type, label: str, vr: int, default: Any) -> Any:
        if self._names(kind, [vr]) is None:
            self._refused(label, vr)
            return default
        return self._get_values(kind, label, [vr], default)[0]

    def _get_values(self, kind: type, label: str, vrs: list[int], default: Any) -> list:
        """Return the values of `vrs` (all of Python type `kind`); `default` where refused.

        The names of a list of value references are looked up once: a host reads the
        same list at every step.
        """
        key = (label, *vrs)
        known = self._reads.get(key)
        if known is None:
            names = self._names(kind, vrs)
            if names is None:  # one by one: each refusal logged, the others read
                return [self._get_value(kind, label, vr, default) for vr in vrs]
            outputs = any(self._ports[n].causality == "output" for n in names)
            known = self._reads[key] = (names, outputs)
        names, outputs = known
        if outputs and self._dirty:
            try:
                self._rebuild()
            except Exception as err:  # an escaping exception is fatal for the wrapper
                self._report(f"cannot apply the parameters: {err!r}")
        values = self._values
        return [values[n] for n in names]

    def _set_values(self, kind: type, label: str, vrs: list[int], values: list) -> None:
        """Set `vrs` to `values`; a refused value is logged and not applied."""
        key = (label, *vrs)
        names = self._writes.get(key)
        if names is None:
            names = self._names(kind, vrs)
            if names is None:  # one by one: each refusal logged, the others set
                for vr, value in zip(vrs, values, strict=False):
                    if self._names(kind, [vr]) is None:
                        self._refused(label, vr)
                    else:
                        self._set_values(kind, label, [vr], [value])
                return
            self._writes[key] = names
        for name, value in zip(names, values, strict=False):
            try:
                self._set(name, value)
            except Exception as err:  # an escaping exception is fatal for the wrapper
                self._report(f"{name}: {err!r}")

    # -- life cycle --------------------------------------------------------------------------
    def _in_phase(self, call: str, phase: str) -> bool:
        """True if the life cycle allows `call` now; else log it as refused."""
        if self._phase == phase:
            return True
        self._report(f"{call} is not allowed {_PHASE_TEXT[self._phase]}; call ignored")
        return False

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        """Remember the start time (the library objects start there)."""
        if not self._in_phase("setupExperiment", "instantiated"):
            return
        self._start_known = True
        if math.isfinite(start_time):
            self.start_time = self.time = float(start_time)
            self._faults.pop("start_time", None)
            self._dirty = True
        else:
            self._faults["start_time"] = f"start time must be finite, got {start_time!r}"
            self._report(self._faults["start_time"])

    def enter_initialization_mode(self) -> None:
        """Enter initialization mode (fixed parameters may still be set)."""
        if self._in_phase("enterInitializationMode", "instantiated"):
            self._phase = "init"

    def exit_initialization_mode(self) -> None:
        """Apply the parameters and enter step mode."""
        if not self._in_phase("exitInitializationMode", "init"):
            return
        try:
            if self._dirty:
                self._rebuild()
        except Exception as err:  # an escaping exception is fatal for the wrapper
            self._faults["parameters"] = f"cannot apply the parameters: {err!r}"
            self._report(self._faults["parameters"])
        self._phase = "step"

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the library object; False (a discarded step) on any problem."""
        try:
            return self._step(current_time, step_size)
        except Exception as err:  # an escaping exception is fatal for the wrapper
            self._report(f"step from t = {current_time!r} s failed: {err!r}")
            return False

    def terminate(self) -> None:
        """End the run: steps and setters are refused until a reset (getters still work)."""
        self._phase = "terminated"

    def _step(self, current_time: float, step_size: float) -> bool:
        if self._phase != "step":
            self._report(f"doStep is not allowed {_PHASE_TEXT[self._phase]}; step discarded")
            return False
        if not math.isfinite(current_time):
            self._report(f"communication point must be finite [s], got {current_time!r}")
            return False
        if not (math.isfinite(step_size) and step_size > 0):
            self._report(f"step size must be finite and > 0 [s], got {step_size!r}")
            return False
        if not self._start_known:
            # the host gave no start time (pythonfmu3 does not forward fmi3's startTime):
            # the first communication point is the start time
            self._start_known = True
            if current_time != self.start_time and not self._faults:
                self.start_time = float(current_time)
                self._rebuild()
        if self._faults:
            for fault in self._faults.values():
                self._report(f"step from t = {current_time!r} s discarded: {fault}")
            return False
        before = self._sim.get_state()
        values = self._values
        inputs = {name: values[name] for name in self._input_names}
        try:
            self._sim.step(current_time, step_size, inputs)
            outputs = self._finite_outputs(self._sim)
        except (ValueError, ArithmeticError) as err:
            self._sim.set_state(before)
            self._report(f"step from t = {current_time!r} s discarded: {_reason(err)}")
            return False
        for notice in getattr(self._sim, "drain_notices", list)():
            self._report(notice, error=False)
        self._copy_outputs(outputs)
        self.time = current_time + step_size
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
            "start_known": self._start_known,
            "time": self.time,
            "values": dict(self._values),
            "faults": dict(self._faults),
            "dirty": self._dirty,  # the library object is still to be built from "values"
            "sim": None if self._sim is None else copy.deepcopy(self._sim.get_state()),
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state from `_get_fmu_state`; refuse a foreign one."""
        try:
            if state.get("format") != STATE_FORMAT or state.get("model") != type(self).__name__:
                raise ValueError(state.get("invalid", "not a state of this model"))
            values, faults = state["values"], dict(state["faults"])
            sim = None  # saved before the library object was (re)built: built when needed
            if not state["dirty"]:
                sim = self._make(values)
                sim.set_state(copy.deepcopy(state["sim"]))
            known, time = bool(state["start_known"]), float(state["time"])
        except Exception as err:  # an escaping exception is fatal for the wrapper
            self._report(f"FMU state refused, instance unchanged: {err}")
            return
        self._sim, self._dirty = sim, sim is None
        self._values = {n: port.kind(values[n]) for n, port in self._ports.items()}
        self._faults = faults
        self._phase, self.start_time = state["phase"], state["start_time"]
        self._start_known, self.time = known, time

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
            state = json.loads(bytes(data).decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as err:
            return {"invalid": f"serialized state is corrupt: {err}"}
        return state if isinstance(state, dict) else {"invalid": "serialized state is corrupt"}


def _reason(err: Exception) -> str:
    """Return a library refusal's own message, or name an arithmetic failure as such."""
    if isinstance(err, ValueError):
        return str(err)
    return f"the model's arithmetic failed on these values ({type(err).__name__}: {err})"


def _plain(value: Any) -> Any:
    """Convert numpy scalars and arrays to plain Python for JSON."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"cannot serialize {type(value).__name__} in an FMU state")
