"""Parameter fields of frozen dataclasses: declared, checked and flattened one way.

A library declares its parameters as frozen dataclasses whose fields are :func:`param`
fields (unit, description, range, type) or groups of them; the dataclass derives from
:class:`Validated`, which checks and converts every field on construction. A choice among
named codes is a :class:`Coded` enum. :func:`flatten` and :func:`unflatten` map a
parameter tree to the flat FMU names (``<group>_<field>``, a tuple field ``<field>_1``,
``<field>_2``, ...) and back; :func:`parameter_ports` gives the :class:`Port` of each flat
name, which the FMU adapters register.
"""

import dataclasses
import functools
from collections.abc import Iterator, Mapping
from enum import IntEnum
from typing import Any, ClassVar, Self

from hmcvt_ports.ports import Port, number_problem

__all__ = [
    "Coded",
    "Validated",
    "check",
    "flat_fields",
    "flatten",
    "param",
    "parameter_ports",
    "unflatten",
]


class Coded(IntEnum):
    """A choice among named integer codes: an FMI Integer parameter.

    Subclass it with one member per choice; a :func:`param` field whose default is a
    member accepts the code or the member's name (any case).
    """

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Return the member names in lower case, in code order."""
        return tuple(m.name.lower() for m in cls)

    @classmethod
    def parse(cls, value: Any, name: str, error: type[Exception] = ValueError) -> Self:
        """Return the member for an int code or a case-insensitive name.

        Parameters
        ----------
        value : member, int, whole float or str
            The integer code or the member name (any case, surrounding blanks ignored).
        name : str
            Parameter name for the error message.
        error : type of Exception
            Raised for any other value, naming the allowed ones.
        """
        if isinstance(value, str):
            try:
                return cls[value.strip().upper()]
            except KeyError:
                pass
        elif isinstance(value, int | float) and float(value).is_integer():
            try:
                return cls(int(value))
            except ValueError:
                pass
        allowed = ", ".join(f"{m.value} = {m.name.lower()}" for m in cls)
        raise error(f"{name} must be one of {allowed}; got {value!r}")


def param(
    default: Any,
    unit: str,
    description: str,
    low: float | None = None,
    high: float | None = None,
    *,
    exclusive_min: bool = False,
    kind: type = float,
) -> Any:
    """Return a dataclass field that declares one parameter (or one per tuple item).

    Parameters
    ----------
    default : float, int, Coded member or tuple of float
        The default value. A :class:`Coded` member makes a coded choice (kind int, the
        range its codes); a tuple makes one parameter per item.
    unit : str
        FMI unit string, a key of :data:`hmcvt_ports.UNITS`.
    description : str
        Meaning; the modelDescription appends the unit.
    low, high : float or None
        Allowed range, inclusive; None: unbounded.
    exclusive_min : bool
        The range is open at ``low`` (a strictly positive quantity).
    kind : {float, int}
        Python type of the value; int is an FMI Integer.

    Returns
    -------
    dataclasses.Field
        Its metadata: ``unit``, ``description``, ``kind`` and, where given, ``min``,
        ``max``, ``exclusive_min`` and ``choices`` (the Coded enum).
    """
    meta: dict[str, Any] = {"unit": unit, "description": description, "kind": kind}
    if isinstance(default, Coded):
        codes = [m.value for m in type(default)]
        meta.update(kind=int, choices=type(default))
        low, high = min(codes), max(codes)
    items = default if isinstance(default, tuple) else (default,)
    if not all(isinstance(v, meta["kind"]) and not isinstance(v, bool) for v in items):
        raise TypeError(f"parameter default {default!r} is not of kind {meta['kind'].__name__}")
    if low is not None:
        meta["min"] = low
    if high is not None:
        meta["max"] = high
    if exclusive_min:
        meta["exclusive_min"] = True
    return dataclasses.field(default=default, metadata=meta)


def check(
    name: str,
    value: Any,
    unit: str = "1",
    low: float | None = None,
    high: float | None = None,
    *,
    exclusive_min: bool = False,
    kind: type = float,
    error: type[Exception] = ValueError,
) -> float | int:
    """Return ``value`` as ``kind`` if it is an allowed number; else raise ``error``.

    The message names ``name``, the value, the unit and the allowed range
    (:func:`hmcvt_ports.number_problem`, the check of every port too).
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise error(f"{name} must be a real number [{unit}], got {value!r}")
    problem = number_problem(name, value, unit, low, high, exclusive_min, kind)
    if problem:
        raise error(problem)
    return kind(value)


class Validated:
    """Base of a frozen parameter dataclass: each field checked and converted when built.

    A field is a :func:`param` or a group: another Validated dataclass, declared
    ``field(default_factory=Group)``. Messages name a parameter by its flat name,
    ``<_group>_<field>``; a subclass adds relations between fields in :meth:`_check`.
    """

    #: Prefix of the flat names in messages (``"engine"``: ``engine_inertia``); "": none.
    _group: ClassVar[str] = ""
    #: The error raised for a refused value (the library's ParameterError).
    _error: ClassVar[type[Exception]] = ValueError

    def __post_init__(self) -> None:
        prefix = f"{self._group}_" if self._group else ""
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = self._checked(prefix + f.name, getattr(self, f.name), f)
            object.__setattr__(self, f.name, value)
        self._check()

    def _checked(self, name: str, value: Any, f: dataclasses.Field) -> Any:
        """Return a field's value, converted to its kind, or raise ``_error``."""
        meta, error = f.metadata, self._error
        if "kind" not in meta:
            group = f.default_factory
            if not dataclasses.is_dataclass(group):
                raise TypeError(f"field {name} is neither a param() nor a parameter group")
            if not isinstance(value, group):
                raise error(
                    f"{type(self).__name__}.{f.name} must be an instance of "
                    f"{group.__name__}, got {type(value).__name__}"
                )
            return value
        if "choices" in meta:
            return meta["choices"].parse(value, name, error)
        limits = {
            "unit": meta["unit"],
            "low": meta.get("min"),
            "high": meta.get("max"),
            "exclusive_min": meta.get("exclusive_min", False),
            "kind": meta["kind"],
            "error": error,
        }
        if not isinstance(f.default, tuple):
            return check(name, value, **limits)
        size = len(f.default)
        if not isinstance(value, tuple):
            raise error(f"{name} must be a tuple of {size} numbers, got {value!r}")
        if len(value) != size:
            raise error(f"{name} must have {size} entries, got {len(value)}")
        return tuple(check(f"{name}_{i}", v, **limits) for i, v in enumerate(value, 1))

    def _check(self) -> None:
        """Check relations between fields (none by default); raise ``_error``."""


def flat_fields(params: Any, prefix: str = "") -> Iterator[tuple[str, dataclasses.Field, Any, int]]:
    """Yield (flat name, field, value, item) of every parameter of a dataclass tree.

    In FMU order: fields in declaration order, groups depth first. ``item`` is the
    1-based index in a tuple field, else 0.
    """
    for f in dataclasses.fields(params):
        value, name = getattr(params, f.name), prefix + f.name
        if dataclasses.is_dataclass(value):
            yield from flat_fields(value, name + "_")
        elif isinstance(value, tuple):
            for i, item in enumerate(value, 1):
                yield f"{name}_{i}", f, item, i
        else:
            yield name, f, value, 0


def flatten(params: Any) -> dict[str, float | int]:
    """Return the flat FMU parameters of a parameter tree (Coded members as int codes)."""
    return {
        name: int(value) if isinstance(value, Coded) else value
        for name, _, value, _ in flat_fields(params)
    }


def parameter_ports(params: Any) -> dict[str, Port]:
    """Return the parameter :class:`Port` of each flat name, its start the value in `params`.

    A tuple item's description ends in its index (``"Table breakpoint time 3"``).
    """
    ports = {}
    for name, f, value, item in flat_fields(params):
        meta, kind = f.metadata, f.metadata["kind"]
        ports[name] = Port(
            name=name,
            causality="parameter",
            description=meta["description"] + (f" {item}" if item else ""),
            unit=meta["unit"],
            kind=kind,
            start=kind(value),
            min=meta.get("min"),
            max=meta.get("max"),
            exclusive_min=meta.get("exclusive_min", False),
        )
    return ports


@functools.cache
def _flat_names(cls: type) -> tuple[str, ...]:
    return tuple(name for name, *_ in flat_fields(cls()))


def unflatten(
    cls: type[Validated], flat: Mapping[str, Any], owner: str, *, complete: bool = False
) -> Any:
    """Return the parameter tree ``cls`` built from flat FMU names.

    Parameters
    ----------
    cls : Validated dataclass
        The root of the tree; its ``_error`` is raised.
    flat : mapping of str to value
        ``{flat name: value}``; values are checked by the dataclasses.
    owner : str
        Whose parameters (``"plant"``), the start of the message for bad names.
    complete : bool
        Every flat name is required; False: a missing one keeps its default.
    """
    known = _flat_names(cls)
    unknown = sorted(set(flat) - set(known))
    missing = sorted(set(known) - set(flat)) if complete else []
    if unknown or missing:
        found = [f"missing {missing}"] * bool(missing) + [f"unknown {unknown}"] * bool(unknown)
        names = f"; known are {sorted(known)}" if unknown else ""
        raise cls._error(f"{owner} parameters: {', '.join(found)}{names}")
    return _build(cls, flat, "")


def _build(cls: type, flat: Mapping[str, Any], prefix: str) -> Any:
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        if dataclasses.is_dataclass(f.default_factory):
            kwargs[f.name] = _build(f.default_factory, flat, name + "_")
        elif isinstance(f.default, tuple):
            kwargs[f.name] = tuple(
                flat.get(f"{name}_{i}", item) for i, item in enumerate(f.default, 1)
            )
        elif name in flat:
            kwargs[f.name] = flat[name]
    return cls(**kwargs)
