"""One FMU instance of the master (FMI 2.0 or 3.0): typed access by name, calls, its log.

The master speaks FMI through this class only; what differs between the FMI versions
(the fmpy class, the instantiation, the start time, the names of the typed accessors) is
decided here once per instance, so the run loop in ``cosim/engine/master.py`` is the same for
both and a system may mix them.
"""

from __future__ import annotations

import atexit
import functools
import os
import shutil
import sys
import tempfile
import threading
from collections import deque
from collections.abc import Callable, Sequence
from ctypes import Array, byref
from dataclasses import dataclass
from pathlib import Path

from fmpy import calloc, fmi3, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2Boolean,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3ValueReference
from fmpy.model_description import ModelDescription

from cosim.engine.archive import safe_extract
from cosim.engine.fmu_check import check_fmu, file_digest
from cosim.engine.system import TICKS_PER_SECOND
from cosim.errors import ConfigurationError, CosimStepError

__all__ = ["FmuInstance", "Variable", "base_type", "extracted"]

_LOG_LINES = 50
_ERROR = 3
_FATAL = 4
_LABELS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")
_WARNING = 1
_LARGEST_REAL = sys.float_info.max
_INTEGER_BITS = {"Integer": (32, True), "Int8": (8, True), "UInt8": (8, False)}
_INTEGER_BITS |= {"Int16": (16, True), "UInt16": (16, False), "Int32": (32, True)}
_INTEGER_BITS |= {"UInt32": (32, False), "Int64": (64, True), "UInt64": (64, False)}
_FMI2_TYPES = {"Real": fmi2Real, "Integer": fmi2Integer, "Boolean": fmi2Boolean}
_FMI3_BASE = {"Float32": "Real", "Float64": "Real", "Boolean": "Boolean", "String": "String"}
_FMI3_INTEGERS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")


_EXTRACTED: dict[str, Path] = {}
_EXTRACTING = threading.Lock()


def extracted(fmu_path: Path) -> Path:
    """Return a folder holding the extracted FMU, extracted once per content and process.

    Runs one after the other (a study, a sweep) reuse the extraction of an FMU whose bytes
    are the same; extraction is :func:`cosim.engine.archive.safe_extract` (the FMU is untrusted)
    into a temporary folder of this process, removed when the process exits.

    Raises
    ------
    ConfigurationError
        If the file cannot be read; what ``safe_extract`` raises for a bad archive.
    """
    digest = file_digest(fmu_path)
    with _EXTRACTING:
        folder = _EXTRACTED.get(digest)
        if folder is None or not folder.is_dir():
            dest = _extraction_root() / digest[:20]
            try:
                folder = safe_extract(fmu_path, dest)
            except BaseException:
                shutil.rmtree(dest, ignore_errors=True)
                raise
            _EXTRACTED[digest] = folder
    return folder


@functools.cache
def _extraction_root() -> Path:
    """The process's folder of FMU extractions, removed at exit."""
    root = Path(tempfile.mkdtemp(prefix="hmcvt_fmus_"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    return root


def _booleans(values: Array) -> list[bool]:
    return [v != 0 for v in values]


def base_type(fmi_type: str) -> str:
    """Return the FMI 2.0 base type of an FMI 2.0 or 3.0 variable type.

    ``Real``, ``Integer``, ``Boolean``, ``String``: an Enumeration and every FMI 3.0
    integer type is an Integer, ``Float32`` and ``Float64`` are Real. The same names are
    the SSP 1.0 connector and parameter types (``ssc:Real``, ...), and two variables of
    one base type can be connected across FMI versions.
    """
    if fmi_type == "Enumeration" or fmi_type in _FMI3_INTEGERS:
        return "Integer"
    return _FMI3_BASE.get(fmi_type, fmi_type)


def _accessor(fmi_version: str, fmi_type: str) -> str:
    """Return the fmpy accessor suffix (``getReal``, ``getFloat64``, ...) of a type."""
    if fmi_type == "Enumeration":
        return "Integer" if fmi_version == "2.0" else "Int64"
    return fmi_type


@dataclass(frozen=True)
class Variable:
    """A model variable as the master needs it.

    Parameters
    ----------
    name : str
    vr : int
        Value reference, read from the modelDescription (never hard-coded).
    type : {"Real", "Integer", "Boolean", "String"}
        The base type (:func:`base_type`).
    causality : str
        FMI causality (``input``, ``output``, ``parameter``, ...).
    accessor : str
        Suffix of the fmpy get/set methods of its FMI type (``Real``, ``Float64``, ...).
    """

    name: str
    vr: int
    type: str
    causality: str
    accessor: str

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
        if self.type == "Real" and not (abs(value) <= _LARGEST_REAL):  # also catches nan
            return f"must be finite, got {value}"
        if self.type == "Integer":
            bits, signed = _INTEGER_BITS[self.accessor]
            low, high = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
            if not low <= value <= high:
                return f"must be within [{low}, {high}] (FMI {self.accessor}), got {value}"
        return None


class FmuInstance:
    """One FMU of the system (FMI 2.0 or 3.0): its variables by name, typed get/set, calls.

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
            v.name: Variable(
                v.name,
                v.valueReference,
                base_type(v.type),
                v.causality,
                _accessor(md.fmiVersion, v.type),
            )
            for v in md.modelVariables
            if v.causality != "independent"  # FMI 3.0's time: neither set nor read
        }
        self.log: deque[str] = deque(maxlen=_LOG_LINES)
        self.slave: FMU2Slave | FMU3Slave | None = None
        self.fatal = False  # after a fatal status no further FMI call is allowed

    @property
    def fmi_version(self) -> str:
        """Return the FMU's ``fmiVersion`` (``"2.0"`` or ``"3.0"``)."""
        return self.md.fmiVersion

    @classmethod
    def open(cls, name: str, path: Path) -> FmuInstance:
        """Read the modelDescription of an FMI 2.0 or 3.0 co-simulation FMU.

        Raises
        ------
        ConfigurationError
            If the file is not such an FMU or its library is not safe to load here
            (:func:`cosim.engine.fmu_check.check_fmu`).
        """
        return cls(name, check_fmu(path, name), path)

    def load(self, time_s: float) -> None:
        """Instantiate the FMU from its extraction (:func:`extracted`), logging on.

        Raises
        ------
        ConfigurationError
            If the shared library does not load (e.g. a library it needs is missing).
        CosimStepError
            If the instantiation fails, with the FMU's log.
        """
        unzip = extracted(self.fmu_path)

        def record(status: int, message: bytes | None) -> None:
            label = _LABELS[status] if 0 <= status < len(_LABELS) else str(status)
            text = message.decode("utf-8", "replace") if message else ""
            self.log.append(f"[{label}] {text}")

        common = {
            "unzipDirectory": str(unzip),
            "modelIdentifier": self.md.coSimulation.modelIdentifier,
            "instanceName": self.name,
        }
        if self.fmi_version == "2.0":
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda _env, _inst, status, _cat, message: record(status, message)
            )
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = callbacks  # keep the ctypes callbacks alive
            slave = self._slave(FMU2Slave, guid=self.md.guid, **common)
            instantiate, function = (
                lambda: slave.instantiate(callbacks=callbacks, loggingOn=True),
                "fmi2",
            )
        else:
            slave = self._slave(FMU3Slave, guid=self.md.instantiationToken, **common)

            def instantiate() -> None:  # fmpy keeps its ctypes callback alive
                slave.instantiate(
                    loggingOn=True,
                    logMessage=lambda _env, status, _cat, message: record(status, message),
                )

            function = "fmi3"
        try:
            instantiate()
        except FMICallException as err:
            raise CosimStepError(self.name, time_s, err.status, list(self.log)) from err
        except Exception as err:  # fmpy raises a bare Exception when instantiation fails
            raise CosimStepError(
                self.name, time_s, _ERROR, [*self.log, str(err)], f"{function}Instantiate"
            ) from err
        self.slave = slave

    def _slave(self, kind: type, **options: object) -> FMU2Slave | FMU3Slave:
        """Return fmpy's slave of this FMU: its shared library loaded."""
        folder = os.getcwd()
        try:
            return kind(**options)
        except Exception as err:  # fmpy raises a bare Exception when the library does not load
            text = " ".join(str(err).split())
            raise ConfigurationError(
                [f"component {self.name!r}: {self.fmu_path}: its library does not load: {text}"]
            ) from err
        finally:
            os.chdir(folder)  # fmpy enters the library's folder and stays there on a failure

    def enter_initialization(self, start_s: float) -> None:
        """Give the FMU the start time and enter initialization mode.

        FMI 2.0: ``fmi2SetupExperiment`` then ``fmi2EnterInitializationMode``; FMI 3.0:
        ``fmi3EnterInitializationMode`` with the start time. Parameters and start values
        set before are kept.
        """
        if self.fmi_version == "2.0":
            self.slave.setupExperiment(None, start_s)
            self.slave.enterInitializationMode()
        else:
            self.slave.enterInitializationMode(startTime=start_s)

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
            self.fatal = err.status == _FATAL
            raise CosimStepError(
                self.name, time_ticks / TICKS_PER_SECOND, err.status, list(self.log), err.function
            ) from err

    def getter(self, names: Sequence[str]) -> tuple[list[str], Callable[[], list]]:
        """Return a function reading ``names`` in bulk, one FMI call per type.

        Value references and value buffers are built here once; a read is one call of the
        FMU's ``fmi2Get<Type>`` / ``fmi3Get<Type>`` per type.

        Returns
        -------
        layout : list of str
            ``names`` grouped by type (first-seen type first): the order of the values.
        read : callable
            Returns the current values in the order of ``layout``.
        """
        groups = self._groups(names)
        reads = [self._reader(accessor, group) for accessor, group in groups.items()]
        layout = [n for group in groups.values() for n in group]
        if len(reads) == 1:
            return layout, reads[0]
        return layout, lambda: [v for read in reads for v in read()]

    def setter(self, names: Sequence[str]) -> Callable[[Sequence[float | int | bool | str]], None]:
        """Return a function setting ``names`` to a sequence of values in that order.

        One call of ``fmi2Set<Type>`` / ``fmi3Set<Type>`` per type; a Real takes ints too.
        """
        groups = self._groups(names)
        if len(groups) == 1:
            ((accessor, group),) = groups.items()
            return self._writer(accessor, group)
        position = {n: i for i, n in enumerate(names)}
        writes = [
            (self._writer(accessor, group), [position[n] for n in group])
            for accessor, group in groups.items()
        ]

        def write(values: Sequence[float | int | bool | str]) -> None:
            for put, at in writes:
                put([values[i] for i in at])

        return write

    def stepper(self) -> Callable[[float, float], None]:
        """Return ``step(t_s, h_s)``: one ``fmi2DoStep`` / ``fmi3DoStep`` from ``t_s`` by ``h_s``.

        FMI 3.0's event, termination and early-return flags are ignored (co-simulation
        without events), as by fmpy's ``doStep``.
        """
        fn, check = self._function("DoStep")
        handle = self.slave.component
        if self.fmi_version == "2.0":
            return lambda t_s, h_s: check(fn(handle, t_s, h_s, True))
        flags = [byref(flag) for flag in (fmi3Boolean(), fmi3Boolean(), fmi3Boolean())]
        last = byref(fmi3Float64())
        return lambda t_s, h_s: check(fn(handle, t_s, h_s, True, *flags, last))

    def _groups(self, names: Sequence[str]) -> dict[str, list[str]]:
        """Return ``names`` by accessor (``Real``, ``Float64``, ...), first-seen first."""
        groups: dict[str, list[str]] = {}
        for name in names:
            groups.setdefault(self.vars[name].accessor, []).append(name)
        return groups

    def _function(self, name: str) -> tuple[Callable[..., int], Callable[[int], None]]:
        """Return the FMU's C function ``fmi2<name>`` / ``fmi3<name>`` and a status check.

        The check raises fmpy's ``FMICallException`` for a status above warning, as fmpy's
        wrappers do; :meth:`call` turns it into a :class:`CosimStepError`.
        """
        function = f"fmi{self.fmi_version[0]}{name}"
        fn = getattr(self.slave.dll, function)  # typed by fmpy when it loaded the binary

        def check(status: int) -> None:
            if status > _WARNING:
                raise FMICallException(function=function, status=status)

        return fn, check

    def _bound(
        self, direction: str, accessor: str, names: list[str]
    ) -> tuple[Callable[[], None], Array]:
        """Return ``fmi*<direction><accessor>`` bound to ``names`` and its value buffer.

        The bound call checks the status; ``direction`` is ``"Get"`` or ``"Set"``.
        """
        fn, check = self._function(f"{direction}{accessor}")
        n, handle = len(names), self.slave.component
        if self.fmi_version == "2.0":
            refs = (fmi2ValueReference * n)(*(self.vars[m].vr for m in names))
            values = (_FMI2_TYPES[accessor] * n)()
            args = (handle, refs, n, values)
        else:
            refs = (fmi3ValueReference * n)(*(self.vars[m].vr for m in names))
            values = (getattr(fmi3, f"fmi3{accessor}") * n)()
            args = (handle, refs, n, values, n)

        def call() -> None:
            check(fn(*args))

        return call, values

    def _reader(self, accessor: str, names: list[str]) -> Callable[[], list]:
        """Return a function reading ``names`` (all of ``accessor``) in one call."""
        if accessor == "String":  # strings need decoding: fmpy's method
            method, refs = self.slave.getString, [self.vars[m].vr for m in names]
            return lambda: [b.decode("utf-8") for b in method(refs)]
        call, values = self._bound("Get", accessor, names)
        convert = _booleans if accessor == "Boolean" else list

        def read() -> list:
            call()
            return convert(values)

        return read

    def _writer(self, accessor: str, names: list[str]) -> Callable[[Sequence], None]:
        """Return a function setting ``names`` (all of ``accessor``) in one call."""
        if accessor == "String":  # strings need encoding and must stay alive: fmpy's method
            method, refs = self.slave.setString, [self.vars[m].vr for m in names]
            return lambda items: method(refs, [str(v) for v in items])
        call, values = self._bound("Set", accessor, names)

        def write(items: Sequence) -> None:
            values[:] = items
            call()

        return write

    def reset(self, time_s: float) -> None:
        """Return the instance to its state right after instantiation (``fmi2Reset``).

        Its log is cleared; parameters and inputs are back at their start values, so a run
        set up again from here is a run of a fresh instance
        (:class:`cosim.engine.pool.InstancePool`).

        Raises
        ------
        CosimStepError
            If ``fmi2Reset`` fails.
        """
        self.log.clear()
        self.call(round(time_s * TICKS_PER_SECOND), self.slave.reset)

    def release(self) -> None:
        """Free the instance, unless it reported a fatal error (then no call is allowed).

        pythonfmu 0.7.0 has already released the instance's Python objects when it
        reported the fatal error; fmi2FreeInstance would release them again and a later
        collection crashes (docs/cosim.md). pythonfmu3 behaves alike.
        """
        if self.slave is not None and not self.fatal:
            self.slave.freeInstance()
        self.slave = None
