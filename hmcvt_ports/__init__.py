"""Declarations of the simulation objects: their ports and their parameters, each once.

A simulation object (the plant, the controller, the pedal source) declares its ports once,
next to its code, as a :class:`Ports` collection of :class:`Port` records: name,
causality, Python type (which fixes the FMI type), variability, SI unit and display unit,
description, valid range, start value and, for inputs, the signal of the reference run.
Its parameters are frozen :class:`Validated` dataclasses of :func:`param` fields, coded
choices :class:`Coded` enums, with flat FMU names (:func:`flatten`, :func:`unflatten`).
The FMU adapters of every FMI version, the docs, the study and the tests read these
records; nothing else spells them again (docs/architecture.md). numpy-free and
FMI-library-free, so the plain libraries and the FMUs can import it.

``ports`` holds the port record and its checks, ``params`` the parameter idiom (it imports
``ports``), ``files`` the atomic file writes every layer shares (import it as
``hmcvt_ports.files``); this package imports only the standard library.
"""

from hmcvt_ports.params import (
    Coded,
    Validated,
    check,
    flat_fields,
    flatten,
    param,
    parameter_ports,
    unflatten,
)
from hmcvt_ports.ports import (
    CAUSALITIES,
    KINDS,
    NOT_YET,
    UNITS,
    VARIABILITIES,
    Port,
    Ports,
    number_problem,
    range_text,
)

__all__ = [
    "CAUSALITIES",
    "KINDS",
    "NOT_YET",
    "UNITS",
    "VARIABILITIES",
    "Coded",
    "Port",
    "Ports",
    "Validated",
    "check",
    "flat_fields",
    "flatten",
    "number_problem",
    "param",
    "parameter_ports",
    "range_text",
    "unflatten",
]
