"""Port records: one typed record per input, output or parameter, and their collection."""

import math
import numbers
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "CAUSALITIES",
    "KINDS",
    "NOT_YET",
    "UNITS",
    "VARIABILITIES",
    "Port",
    "Ports",
    "number_problem",
    "range_text",
]

#: What an output that holds an event's instant reads before the event [s].
NOT_YET = -1.0

#: FMI unit string -> (SI base-unit exponents, display units as (name, factor)); the first
#: display unit is a port's default ``display_unit``. value [display] = factor * value [SI].
UNITS: dict[str, tuple[dict[str, int], tuple[tuple[str, float], ...]]] = {
    "1": ({}, ()),
    "s": ({"s": 1}, ()),
    "s2": ({"s": 2}, ()),
    "s3": ({"s": 3}, ()),
    "rad": ({"rad": 1}, ()),
    "rad/s": ({"rad": 1, "s": -1}, (("rpm", 30.0 / math.pi),)),
    "rad/s2": ({"rad": 1, "s": -2}, ()),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, (("MPa", 1e-6), ("bar", 1e-5))),
    "Pa.s": ({"kg": 1, "m": -1, "s": -1}, ()),
    "m3": ({"m": 3}, ()),
    "m3/rad": ({"m": 3, "rad": -1}, (("cm3/rev", 2e6 * math.pi),)),
    "m3/s": ({"m": 3, "s": -1}, ()),
    "m3/(s.Pa)": ({"kg": -1, "m": 4, "s": 1}, ()),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, ()),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, ()),
    "kg.m2": ({"kg": 1, "m": 2}, ()),
    "kg": ({"kg": 1}, ()),
    "m": ({"m": 1}, ()),
    "m2": ({"m": 2}, ()),
    "m/s": ({"m": 1, "s": -1}, (("km/h", 3.6),)),
    "m/s2": ({"m": 1, "s": -2}, ()),
    "m/s3": ({"m": 1, "s": -3}, ()),
    "N": ({"kg": 1, "m": 1, "s": -2}, ()),
    "W": ({"kg": 1, "m": 2, "s": -3}, ()),
    "J": ({"kg": 1, "m": 2, "s": -2}, ()),
    "1/s": ({"s": -1}, ()),
}

#: Causalities of a port (FMI names).
CAUSALITIES = ("input", "output", "parameter")
#: Variabilities of a port (FMI names); parameters are ``fixed``.
VARIABILITIES = ("continuous", "discrete", "fixed")
#: Python type of a port -> FMI 2.0 type name (FMI 3.0: Float64, Int32, Boolean).
KINDS: dict[type, str] = {float: "Real", int: "Integer", bool: "Boolean"}


def range_text(low: float | None, high: float | None, exclusive_min: bool = False) -> str:
    """Return an allowed range as ``[lo, hi]``, ``(0, inf)`` and the like.

    Parameters
    ----------
    low, high : float or None
        The bounds (inclusive); None: unbounded.
    exclusive_min : bool
        The range is open at ``low``.
    """
    low = -math.inf if low is None else low
    high = math.inf if high is None else high
    left = "(" if exclusive_min or low == -math.inf else "["
    right = ")" if high == math.inf else "]"
    return f"{left}{low:g}, {high:g}{right}"


def number_problem(
    name: str,
    value: float,
    unit: str,
    low: float | None = None,
    high: float | None = None,
    exclusive_min: bool = False,
    kind: type = float,
) -> str | None:
    """Return why the number ``value`` is not allowed, or None if it is.

    The one range check of the project: ports (:meth:`Port.problem`) and parameter
    fields (:mod:`hmcvt_ports.params`) both use it.

    Parameters
    ----------
    name : str
        What the value is, the start of the message.
    value : float or int
    unit : str
        Its unit, named in the message.
    low, high, exclusive_min
        The allowed range, as in :func:`range_text`.
    kind : {float, int}
        int: the value must also be a whole number.

    Returns
    -------
    str or None
        E.g. ``"pedal must be within [0, 1] [1], got 1.3"``; a NaN or inf also names the
        range where there is one (``"pedal must be a finite number within [0, 1] [1], got
        nan"``).
    """
    if not math.isfinite(value):
        bounded = low is not None or high is not None
        within = f" within {range_text(low, high, exclusive_min)}" if bounded else ""
        return f"{name} must be a finite number{within} [{unit}], got {value!r}"
    lo = -math.inf if low is None else low
    hi = math.inf if high is None else high
    above = value > lo if exclusive_min else value >= lo
    if not (above and value <= hi):
        return (
            f"{name} must be within {range_text(low, high, exclusive_min)} [{unit}], got {value!r}"
        )
    if kind is int and value != int(value):
        return f"{name} must be an integer [{unit}], got {value!r}"
    return None


@dataclass(frozen=True)
class Port:
    """One input, output or parameter of a simulation object (SI units).

    Parameters
    ----------
    name : str
        Variable name, a Python identifier; FMU variables keep it (other tools address it).
    causality : {"input", "output", "parameter"}
    description : str
        Meaning; the modelDescription appends the unit in brackets.
    unit : str
        FMI unit string, a key of :data:`UNITS`.
    kind : {float, int, bool}
        Python type of the value; fixes the FMI type (:data:`KINDS`).
    variability : {"continuous", "discrete", "fixed"} or None
        None: ``fixed`` for a parameter, ``continuous`` for a float port, else ``discrete``.
    start : float, int, bool or None
        Value before the first step; required for inputs and parameters.
    min, max : float or None
        Allowed range (inclusive); inputs and parameters outside it are refused.
    exclusive_min : bool
        The range is open at ``min`` (a strictly positive quantity).
    display_unit : str or None
        Unit shown to people, one of the unit's display units in :data:`UNITS`; None: the
        unit's first display unit ("" if it has none).
    reference : tuple of (float, float)
        Inputs only: breakpoints (time [s], value [unit]) of the input in the FMU's reference
        run, linear in between and held after the last one.
    """

    name: str
    causality: str
    description: str
    unit: str = "1"
    kind: type = float
    variability: str | None = None
    start: float | int | bool | None = None
    min: float | None = None
    max: float | None = None
    exclusive_min: bool = False
    display_unit: str | None = None
    reference: tuple[tuple[float, float], ...] = field(default=())

    def __post_init__(self) -> None:
        problems = []
        if not self.name.isidentifier():
            problems.append("its name must be a Python identifier")
        if self.causality not in CAUSALITIES:
            problems.append(f"causality must be one of {CAUSALITIES}, got {self.causality!r}")
        if self.kind not in KINDS:
            problems.append(f"kind must be one of float, int, bool, got {self.kind!r}")
        if self.unit not in UNITS:
            problems.append(f"unit {self.unit!r} is not one of {sorted(UNITS)}")
        if self.variability is None:
            default = "continuous" if self.kind is float else "discrete"
            object.__setattr__(
                self, "variability", "fixed" if self.causality == "parameter" else default
            )
        if self.variability not in VARIABILITIES:
            problems.append(f"variability must be one of {VARIABILITIES}")
        displays = [d for d, _ in UNITS.get(self.unit, ({}, ()))[1]]
        if self.display_unit is None:
            object.__setattr__(self, "display_unit", displays[0] if displays else "")
        elif self.display_unit and self.display_unit not in displays:
            problems.append(f"display unit {self.display_unit!r} is not one of {displays}")
        if self.causality == "output" and (self.start is not None or self.reference):
            problems.append("an output takes neither a start value nor a reference signal")
        if self.causality != "output":
            if self.start is None:
                problems.append("an input or parameter needs a start value")
            elif self.problem(self.start):
                problems.append(f"start value refused: {self.problem(self.start)}")
        if self.reference and self.causality != "input":
            problems.append("only an input takes a reference signal")
        if problems:
            raise ValueError(f"port {self.name!r}: " + "; ".join(problems))

    @property
    def display_factor(self) -> float:
        """Return value [display unit] / value [unit] (1 without a display unit)."""
        return dict(UNITS[self.unit][1]).get(self.display_unit, 1.0)

    def range_text(self) -> str:
        """Return the allowed range as ``[lo, hi]``, ``(0, inf)`` and the like."""
        return range_text(self.min, self.max, self.exclusive_min)

    def parse(self, text: str) -> float | int | bool:
        """Return the value that ``text`` writes for this port's type (a command-line value).

        Raises
        ------
        ValueError
            Naming the port, the text and the type expected.
        """
        if self.kind is bool:
            words = {"true": True, "1": True, "false": False, "0": False}
            if text.strip().lower() in words:
                return words[text.strip().lower()]
        else:
            try:
                return self.kind(text)
            except ValueError:
                pass
        expected = {float: "a number", int: "an integer", bool: "true or false"}[self.kind]
        raise ValueError(f"{self.name} takes {expected} [{self.unit}], got {text!r}")

    def problem(self, value: Any) -> str | None:
        """Return why ``value`` is not allowed for this port, or None if it is.

        Parameters
        ----------
        value : object
            A candidate value (numbers of any kind are checked against the range).

        Returns
        -------
        str or None
            E.g. ``"pedal must be within [0, 1] [1], got 1.3"``.
        """
        number = type(value) is float or type(value) is int or isinstance(value, numbers.Real)
        if self.kind is not bool and number:
            return number_problem(
                self.name, value, self.unit, self.min, self.max, self.exclusive_min, self.kind
            )
        if isinstance(value, self.kind):
            return None
        return f"{self.name} must be of type {self.kind.__name__}, got {value!r}"


class Ports:
    """The ports of one simulation object, in FMU order; also by attribute name.

    ``ports.engine_speed`` is the :class:`Port` called ``engine_speed``, so code that
    needs a port's name reads ``ports.engine_speed.name`` instead of spelling it again.

    Parameters
    ----------
    *ports : Port
        Unique names; inputs and outputs (parameters come from the parameter dataclasses).
    """

    def __init__(self, *ports: Port) -> None:
        names = [p.name for p in ports]
        doubles = sorted({n for n in names if names.count(n) > 1})
        if doubles:
            raise ValueError(f"port names must be unique, got {doubles} more than once")
        self._ports = tuple(ports)
        self._by_name = {p.name: p for p in ports}
        self.inputs = tuple(p for p in ports if p.causality == "input")
        self.outputs = tuple(p for p in ports if p.causality == "output")
        self.input_names = tuple(p.name for p in self.inputs)
        self.output_names = tuple(p.name for p in self.outputs)

    def __iter__(self) -> Iterator[Port]:
        return iter(self._ports)

    def __len__(self) -> int:
        return len(self._ports)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Port:
        return self._by_name[name]

    def __getattr__(self, name: str) -> Port:
        try:
            return self.__dict__["_by_name"][name]
        except KeyError:
            raise AttributeError(f"no port {name!r}; the ports are {list(self._by_name)}") from None

    def __repr__(self) -> str:
        return f"Ports({', '.join(self._by_name)})"

    def read_inputs(
        self, inputs: Mapping[str, Any], owner: str, error: type[Exception]
    ) -> tuple[float, ...]:
        """Return the input values in declaration order, each checked against its port.

        Parameters
        ----------
        inputs : mapping of str to number
            Values by input name; other keys are ignored.
        owner : str
            Who reads them (``"plant"``), the start of every message.
        error : type of Exception
            Raised for a missing input or a value outside its port's range.

        Returns
        -------
        tuple of float
        """
        values = []
        for port in self.inputs:
            if port.name not in inputs:
                raise error(
                    f"{owner} input {port.name!r} missing; the inputs are {list(self.input_names)}"
                )
            value = inputs[port.name]
            problem = port.problem(value)
            if problem is None:
                values.append(float(value))
                continue
            raise error(f"{owner} input {problem}")
        return tuple(values)
