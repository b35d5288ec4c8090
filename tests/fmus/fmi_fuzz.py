"""FMI call-sequence fuzzing of one built FMU through fmpy: the worker run in a subprocess.

Hypothesis draws programs, lists of FMI calls on one or two instances of one FMU (FMI 2.0
through ``FMU2Slave`` or FMI 3.0 through ``FMU3Slave``): life-cycle calls in and out of
order, setters and getters of every variable with in-range, boundary, out-of-range and
non-finite values, steps of NaN, infinite, huge, tiny, zero and negative size or time, FMU
states got, serialized, restored, corrupted and moved to the other instance, resets and
fresh instances. Each call's outcome is checked against what docs/fmus.md ("Bad input",
"State, reset, several instances") promises, using only the modelDescription:

- the status: every call returns OK, ``doStep`` returns OK or Discard (never Error/Fatal);
- a refused value, an out-of-order call and a discarded step come with a log message;
- a value strictly inside its declared range is accepted, one outside it (or NaN/inf) is
  refused, named in the log and the old value kept; every later step is discarded until
  it is fixed;
- a discarded step leaves the outputs (and time) unchanged; outputs are finite after an
  OK step;
- a restored state replays the calls since it was saved bit for bit (also serialized, and
  in the other instance); a reset gives the fresh instance's outputs;
- two interleaved instances give what each gives alone (no cross-talk).

Run one batch: ``python tests/fmus/fmi_fuzz.py FMU --seed S --count N --report R.json``
(``--start K`` skips the first K programs of the seed; ``R.json.current`` holds the program
being run, so a parent that sees this process die knows which one crashed). Replay one
program: ``--replay PROGRAM.json``. :func:`fuzz` runs batches in subprocesses and counts
crashes and hangs (tests/fmus/test_fmi_fuzz.py, tests/fmus/soak_fmi.py).
"""

from __future__ import annotations

import argparse
import copy
import faulthandler
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FuzzSummary", "fuzz"]

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
#: The step-size limit parameter of each model (docs/fmus.md, "Rates and start-up settings").
LIMITS = {
    "HmcvtPlant": "numerics_max_communication_step",
    "FuzzyStartController": "control_max_step",
}
#: In-range draws of these parameters stay above a floor: their lower bounds cost time in
#: proportion to the step (RK4 sub-steps, controller samples), bounded by design but slow.
COST_FLOORS = {"numerics_max_step": 1e-3, "control_sample_period": 1e-2}
LEGAL_STEP_MAX = 2.0  # the largest step size drawn below every limit [s]
UNKNOWN_VR = 100_000
#: The models whose library may refuse a step on its own (a stall, a bad input combination).
LIBRARY_REFUSALS = {"HmcvtPlant", "FuzzyStartController"}
#: How a discard for a refused value or start time reads; not a library refusal.
FAULTS = ("(value rejected)", "discarded: start time must be finite", "invalid parameters")
KIND = {"Real": float, "Float64": float, "Integer": int, "Int32": int, "Boolean": bool}


# -- the FMU as its modelDescription declares it ----------------------------------------------
@dataclass(frozen=True)
class Var:
    """One model variable as declared in the modelDescription."""

    name: str
    vr: int
    kind: type
    causality: str
    min: float | None
    max: float | None
    start: Any


@dataclass
class FmuInfo:
    """The variables of one extracted FMU."""

    folder: Path
    model: str
    fmi3: bool
    variables: list[Var]

    @classmethod
    def read(cls, folder: Path) -> FmuInfo:
        from fmpy import read_model_description

        md = read_model_description(str(folder))
        variables = []
        for v in md.modelVariables:
            kind = KIND[v.type]
            start = None if v.start is None else _parse(kind, v.start)
            low = None if v.min is None else float(v.min)
            high = None if v.max is None else float(v.max)
            variables.append(Var(v.name, v.valueReference, kind, v.causality, low, high, start))
        return cls(folder, md.coSimulation.modelIdentifier, md.fmiVersion == "3.0", variables)

    def of(self, *causalities: str) -> list[Var]:
        return [v for v in self.variables if v.causality in causalities]

    def by_vr(self, vr: int, kind: type) -> Var | None:
        return next((v for v in self.variables if v.vr == vr and v.kind is kind), None)

    @property
    def outputs(self) -> list[Var]:
        return [v for v in self.of("output") if v.kind is not int]


def _parse(kind: type, text: Any) -> Any:
    if kind is bool:
        return str(text).lower() in ("true", "1")
    return kind(float(text)) if kind is int else float(text)


# -- programs ---------------------------------------------------------------------------------
def programs(info: FmuInfo):
    """Return the hypothesis strategy of programs (lists of JSON-ready calls) for `info`."""
    from hypothesis import strategies as st

    settable = info.of("input", "parameter")
    others = [v for v in info.variables if v not in settable]
    starts = st.sampled_from([0.0, 0.0, 0.0, 2.0, 1e5, math.nan, math.inf])
    steps = st.one_of(
        st.floats(1e-4, 0.1),
        st.sampled_from([0.001, 0.005, 0.01, 0.06]),
        st.floats(0.1, LEGAL_STEP_MAX),
        st.sampled_from([5e-324, 1e-300, 1e-12, 0.0, -0.0, -0.005, -1e300]),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e7, 1e12, 1e300, "limit+"]),
    )
    times = st.sampled_from(["now"] * 12 + ["nan", "inf", "-inf", "neg", "huge", "jump", "back"])
    values = {v.name: _values(st, v) for v in info.variables}
    kinds = ["step"] * 6 + ["run"] * 3 + ["set"] * 5 + ["get"] * 2 + ["save"] * 2 + ["restore"] * 2
    kinds += ["corrupt", "reset", "terminate", "enter", "exit", "new"]
    kinds += [] if info.fmi3 else ["setup"]

    def setter(draw: Any, i: int) -> list:
        how = draw(st.integers(0, 6))
        if how < 4 or not others:
            var = draw(st.sampled_from(settable))
        elif how == 4:
            var = draw(st.sampled_from(others))
        elif how == 5:  # a valueReference of another type
            var = draw(st.sampled_from(info.variables))
            return ["set", i, var.vr, "int" if var.kind is float else "float", 1]
        else:
            return ["set", i, UNKNOWN_VR, "float", 0.5]
        return ["set", i, var.vr, _kname(var), draw(values[var.name])]

    def body_op(draw: Any, insts: list[int]) -> list:
        kind, i = draw(st.sampled_from(kinds)), draw(st.sampled_from(insts))
        if kind == "step":
            return ["step", i, draw(times), draw(steps)]
        if kind == "run":
            return ["run", i, draw(st.integers(1, 40)), draw(st.floats(1e-3, 0.02))]
        if kind == "set":
            return setter(draw, i)
        if kind == "get":
            if draw(st.integers(0, 9)) == 0:
                return ["get", i, UNKNOWN_VR, "bool"]
            var = draw(st.sampled_from(info.variables))
            return ["get", i, var.vr, _kname(var)]
        if kind == "save":
            return ["save", i, draw(st.booleans())]
        if kind == "corrupt":
            return ["corrupt", i, draw(st.sampled_from(CORRUPTIONS))]
        if kind in ("enter", "setup"):
            return [kind, i, draw(starts)]
        return [kind, i]

    @st.composite
    def program(draw: Any) -> list:
        insts = [0, 1] if draw(st.integers(0, 2)) == 0 else [0]
        ops: list[list] = []
        for i in insts:
            prelude = draw(st.sampled_from(["init"] * 4 + ["init-set"] * 3 + ["none", "half"]))
            t0 = draw(starts) if draw(st.integers(0, 5)) == 0 else 0.0
            ops += [] if info.fmi3 or prelude == "none" else [["setup", i, t0]]
            ops += [] if prelude == "none" else [["enter", i, t0]]
            if prelude == "init-set":
                ops += [setter(draw, i) for _ in range(draw(st.integers(0, 4)))]
            ops += [["exit", i]] if prelude in ("init", "init-set") else []
        for _ in range(draw(st.integers(1, 12))):
            if draw(st.integers(0, 3)) > 0:
                ops.append(body_op(draw, insts))
                continue
            # a checkpoint: save, a few calls, then restore (or move the state over)
            i = draw(st.sampled_from(insts))
            ops.append(["save", i, draw(st.booleans())])
            ops += [body_op(draw, insts) for _ in range(draw(st.integers(0, 6)))]
            moved = len(insts) > 1 and draw(st.integers(0, 2)) == 0
            ops.append(["transfer", i, 1 - i] if moved else ["restore", i])
        return ops

    return program()


def _values(st: Any, var: Var) -> Any:
    """The values a program sets `var` to: in range, on and past its bounds, non-finite."""
    if var.kind is bool:
        return st.booleans()
    low = -1e6 if var.min is None else var.min
    high = max(low + 1.0, 1e3 if var.max is None else var.max)
    if var.kind is int:
        edges = [int(low), int(high), int(low) - 1, int(high) + 1, 0, -1, 2**31 - 1, -(2**31)]
        return st.integers(int(low), int(high)) | st.sampled_from(edges)
    floor = max(low, COST_FLOORS.get(var.name, low))
    edges = [low, high, math.nextafter(low, -math.inf), math.nextafter(high, math.inf)]
    odd = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 5e-324, 1e300, -1e300]
    return st.one_of(
        st.floats(floor, max(floor, high)),
        st.sampled_from(edges + odd + ([var.start] if var.start is not None else [])),
        st.floats(allow_nan=True, allow_infinity=True),
    )


def _kname(var: Var) -> str:
    return {float: "float", int: "int", bool: "bool"}[var.kind]


#: Ways of corrupting a serialized state handed to ``SetFMUstate`` (all must be refused).
CORRUPTIONS = ["garbage", "truncated", "list", "format", "model", "missing"]


# -- the expected behaviour -------------------------------------------------------------------
@dataclass
class Expect:
    """What the docs promise about one instance, tracked from the calls made."""

    values: dict[str, Any]
    phase: str = "instantiated"
    time: float = 0.0
    faults: set[str] = field(default_factory=set)
    params_invalid: bool = False


@dataclass
class Slot:
    """A saved FMU state with the calls made since and their outcomes."""

    handle: Any
    data: bytes | None
    expect: Expect
    segment: list[tuple[list, Any]] = field(default_factory=list)


class ContractError(Exception):
    """A call did not do what the docs promise."""


def _key(values: Any) -> Any:
    """A comparable form that tells -0.0 from 0.0 and NaN from everything (bit identity)."""
    if isinstance(values, float):
        return values.hex()
    if isinstance(values, (list, tuple)):
        return tuple(_key(v) for v in values)
    return values


class Runner:
    """Run programs on up to three instances (two interleaved, one solo) of one FMU."""

    def __init__(self, info: FmuInfo) -> None:
        self.info = info
        self.inst: list[Any] = [None, None, None]
        self.expect: list[Expect] = [self._fresh() for _ in range(3)]
        self.slots: list[Slot | None] = [None, None, None]
        self.calls = 0
        self.stats: Counter[str] = Counter()  # what the programs exercised
        self.fresh_outputs: Any = None
        self.limit = LIMITS.get(info.model)

    def _fresh(self) -> Expect:
        values = {v.name: v.start for v in self.info.of("input", "parameter")}
        return Expect(values=values)

    # -- FMI calls with their status --------------------------------------------------------
    def _call(self, i: int, name: str, *args: Any) -> tuple[int, Any]:
        from fmpy.fmi1 import FMICallException

        self.calls += 1
        try:
            return OK, getattr(self.inst[i].fmu, name)(*args)
        except FMICallException as err:
            if err.status == FATAL:
                self.inst[i] = None  # the wrapper freed the Python object: never call it again
            return err.status, None

    def _accessor(self, kind: type, action: str) -> str:
        names = (
            {float: "Float64", int: "Int32", bool: "Boolean"}
            if self.info.fmi3
            else {float: "Real", int: "Integer", bool: "Boolean"}
        )
        return f"{action}{names[kind]}"

    def _get(self, i: int, kind: type, vr: int) -> Any:
        status, got = self._call(i, self._accessor(kind, "get"), [vr])
        self._need(status == OK, f"get of valueReference {vr} returned status {status}")
        return kind(got[0])

    def outputs(self, i: int) -> tuple:
        values = []
        for kind in (float, bool):
            vrs = [v.vr for v in self.info.outputs if v.kind is kind]
            if vrs:
                status, got = self._call(i, self._accessor(kind, "get"), vrs)
                self._need(status == OK, f"getting the outputs returned status {status}")
                values += [kind(x) for x in got]
        return tuple(values)

    def _errors_since(self, i: int, mark: int) -> list[str]:
        return [m for s, m in self.inst[i].messages[mark:] if s >= DISCARD]

    def _logs_since(self, i: int, mark: int) -> list[str]:
        return [m for _, m in self.inst[i].messages[mark:]]

    @staticmethod
    def _need(condition: bool, message: str) -> None:
        if not condition:
            raise ContractError(message)

    # -- life cycle of the harness ------------------------------------------------------------
    def instantiate(self, i: int) -> None:
        from fmu_instance import Instance

        self.drop(i)
        self.inst[i] = Instance(self.info.folder, f"fuzz{i}")
        self.expect[i] = self._fresh()
        self.calls += 1
        outputs = self.outputs(i)
        if self.fresh_outputs is None:
            self.fresh_outputs = outputs
        self._need(_key(outputs) == _key(self.fresh_outputs), "a fresh instance differs")

    def drop(self, i: int) -> None:
        """Free the saved state and the instance `i`."""
        self._free_slot(i)
        if self.inst[i] is not None:
            self.inst[i].fmu.freeInstance()
            self.inst[i] = None

    def _free_slot(self, i: int) -> None:
        slot, self.slots[i] = self.slots[i], None
        if slot is not None and slot.handle is not None and self.inst[i] is not None:
            status, _ = self._call(i, "freeFMUState", slot.handle)
            self._need(status == OK, f"freeFMUState returned status {status}")

    def begin(self) -> None:
        """Start a program: every live instance reset, nothing saved."""
        for i in range(3):
            self._free_slot(i)
            if self.inst[i] is None:
                self.instantiate(i)
            else:
                status, _ = self._call(i, "reset")
                self._need(status == OK, f"reset returned status {status}")
                self.expect[i] = self._fresh()
            self.inst[i].messages.clear()

    # -- one call ---------------------------------------------------------------------------
    def execute(self, op: list, record: bool = True) -> Any:
        """Run one call of a program on its instance; check it; return its outcome."""
        kind, i = op[0], op[1]
        if self.inst[i] is None and kind != "new":
            return None  # a fatal status already stopped this instance (reported)
        mark = len(self.inst[i].messages) if self.inst[i] is not None else 0
        self.stats[kind] += 1
        outcome = getattr(self, f"_op_{kind}")(i, mark, *op[2:])
        slot = self.slots[i]
        if record and slot is not None and kind not in ("save", "restore", "transfer", "new"):
            slot.segment.append((op, outcome))
        return outcome

    def _op_new(self, i: int, mark: int) -> Any:
        self.instantiate(i)
        return self.fresh_outputs

    def _op_reset(self, i: int, mark: int) -> Any:
        status, _ = self._call(i, "reset")
        self._need(status == OK, f"reset returned status {status}")
        self.expect[i] = self._fresh()
        outputs = self.outputs(i)
        self._need(_key(outputs) == _key(self.fresh_outputs), "outputs after reset differ")
        return status, outputs

    def _out_of_order(self, i: int, mark: int, status: int, what: str, allowed: bool) -> None:
        self._need(status == OK, f"{what} returned status {status}")
        errors = self._errors_since(i, mark)
        if allowed:
            self._need(not errors, f"{what} in phase {self.expect[i].phase} logged {errors}")
        else:
            self._need(bool(errors), f"{what} in phase {self.expect[i].phase} was not refused")

    def _op_setup(self, i: int, mark: int, t0: float) -> Any:
        e = self.expect[i]
        status, _ = self._call(i, "setupExperiment", None, t0)
        allowed = e.phase == "instantiated"
        self._out_of_order(i, mark, status, "setupExperiment", allowed and math.isfinite(t0))
        if allowed:
            if math.isfinite(t0):
                e.time = t0
                e.faults.discard("start_time")
            else:
                e.faults.add("start_time")
        return status, bool(self._errors_since(i, mark))

    def _op_enter(self, i: int, mark: int, t0: float) -> Any:
        e = self.expect[i]
        args = (None, t0) if self.info.fmi3 else ()
        status, _ = self._call(i, "enterInitializationMode", *args)
        allowed = e.phase == "instantiated"
        self._out_of_order(i, mark, status, "enterInitializationMode", allowed)
        if allowed:
            e.phase = "init"
            if self.info.fmi3 and math.isfinite(t0):
                e.time = t0  # a host steps from its start time (pythonfmu3 drops startTime)
        return status, bool(self._errors_since(i, mark))

    def _op_exit(self, i: int, mark: int) -> Any:
        e = self.expect[i]
        status, _ = self._call(i, "exitInitializationMode")
        self._need(status == OK, f"exitInitializationMode returned status {status}")
        errors = self._errors_since(i, mark)
        if e.phase == "init":
            self._need(
                all("invalid parameters" in m or "cannot apply" in m for m in errors),
                f"exitInitializationMode logged {errors}",
            )
            e.params_invalid = bool(errors)
            e.phase = "step"
        else:
            self._need(bool(errors), f"exitInitializationMode in phase {e.phase} was not refused")
        return status, bool(errors)

    def _op_terminate(self, i: int, mark: int) -> Any:
        status, _ = self._call(i, "terminate")
        self._out_of_order(i, mark, status, "terminate", allowed=True)
        self.expect[i].phase = "terminated"
        return status, bool(self._errors_since(i, mark))

    def _op_set(self, i: int, mark: int, vr: int, kname: str, value: Any) -> Any:
        e, kind = self.expect[i], {"float": float, "int": int, "bool": bool}[kname]
        var = self.info.by_vr(vr, kind)
        value = kind(value)
        before = self._get(i, kind, vr) if var is not None else None
        status, _ = self._call(i, self._accessor(kind, "set"), [vr], [value])
        self._need(status == OK, f"set of {var.name if var else vr} returned status {status}")
        errors = self._errors_since(i, mark)
        if var is None:
            self._need(bool(errors), f"setting unknown valueReference {vr} ({kname}) not logged")
            return status, True, None
        after = self._get(i, kind, vr)
        fixed = var.causality == "parameter" and e.phase == "step"
        if var.causality not in ("input", "parameter") or fixed or e.phase == "terminated":
            self._need(bool(errors), f"setting {var.causality} {var.name} in {e.phase} not refused")
            self._need(_key(after) == _key(before), f"refused set changed {var.name}")
            return status, True, after
        verdict = _verdict(var, value)
        refused = any(var.name in m for m in errors)
        self._need(verdict is not True or not errors, f"{var.name} = {value!r} refused: {errors}")
        self._need(verdict is not False or refused, f"{var.name} = {value!r} not refused")
        self.stats["value refused" if refused else "value accepted"] += 1
        if refused:
            self._need(_key(after) == _key(e.values[var.name]), f"refused {var.name} changed")
            e.faults.add(var.name)
        else:
            self._need(not errors, f"accepted {var.name} = {value!r} logged {errors}")
            self._need(_key(after) == _key(value), f"{var.name} reads {after!r} after {value!r}")
            e.values[var.name] = value
            e.faults.discard(var.name)
        return status, refused, after

    def _op_get(self, i: int, mark: int, vr: int, kname: str) -> Any:
        kind = {"float": float, "int": int, "bool": bool}[kname]
        var = self.info.by_vr(vr, kind)
        value = self._get(i, kind, vr)
        errors = self._errors_since(i, mark)
        if var is None:
            self._need(bool(errors), f"getting unknown valueReference {vr} ({kname}) not logged")
        elif var.name in self.expect[i].values:
            self._need(not errors, f"getting {var.name} logged {errors}")
            expected = self.expect[i].values[var.name]
            self._need(_key(value) == _key(expected), f"{var.name} = {value!r}, not {expected!r}")
        else:  # an output may rebuild the library object (invalid parameters are logged)
            self._need(all("invalid parameters" in m for m in errors), f"get logged {errors}")
        return value

    def _step_size(self, i: int, h: Any) -> float:
        if h != "limit+":
            return h
        limit = self.expect[i].values[self.limit] if self.limit else 1e7
        return math.nextafter(limit, math.inf)

    def _op_step(self, i: int, mark: int, tmode: str, h: Any) -> Any:
        e = self.expect[i]
        h = self._step_size(i, h)
        t = {"now": e.time, "nan": math.nan, "inf": math.inf, "-inf": -math.inf, "neg": -1.0}.get(
            tmode, {"huge": 1e300, "jump": e.time + 1000.0, "back": e.time - 0.5}.get(tmode)
        )
        before = self.outputs(i)
        mark = len(self.inst[i].messages)
        status, _ = self._call(i, "doStep", t, h)
        logs = self._logs_since(i, mark)
        self._need(status in (OK, DISCARD), f"doStep({t!r}, {h!r}) returned status {status}")
        limit = e.values[self.limit] if self.limit else math.inf
        reasons = {
            f"phase {e.phase}": e.phase != "step",
            "bad time or step size": not (math.isfinite(t) and math.isfinite(h) and h > 0),
            f"step above {self.limit}": h > limit,
            f"refused values {sorted(e.faults)}": bool(e.faults),
            "invalid parameters": e.params_invalid,
        }
        known = [reason for reason, holds in reasons.items() if holds]
        after = self.outputs(i)
        self.stats["step OK" if status == OK else "step discarded"] += 1
        if status == DISCARD:
            self._need(bool(logs), f"doStep({t!r}, {h!r}) discarded without a log message")
            library = [m for m in logs if "discarded" in m and not any(f in m for f in FAULTS)]
            self._need(
                bool(known) or (self.info.model in LIBRARY_REFUSALS and bool(library)),
                f"doStep({t!r}, {h!r}) discarded for no documented reason: {logs}",
            )
            self._need(_key(after) == _key(before), f"discarded doStep({t!r}, {h!r}) moved outputs")
        else:
            self._need(not known, f"doStep({t!r}, {h!r}) returned OK, not Discard ({known})")
            self._need(
                all(math.isfinite(x) for x in after), f"doStep({t!r}, {h!r}): outputs {after}"
            )
            if self.info.fmi3:
                [clock] = self.info.of("independent")
                now = self._get(i, float, clock.vr)
                self._need(now == t + h, f"time reads {now!r} after doStep({t!r}, {h!r})")
            e.time = t + h
        return status, _key(after)

    def _op_run(self, i: int, mark: int, n: int, h: float) -> Any:
        outcomes = []
        for _ in range(n):
            outcomes.append(self._op_step(i, len(self.inst[i].messages), "now", h))
            if outcomes[-1][0] != OK:
                break
        return tuple(outcomes)

    def _op_save(self, i: int, mark: int, serialize: bool) -> Any:
        self._free_slot(i)
        status, handle = self._call(i, "getFMUState")
        self._need(status == OK, f"getFMUState returned status {status}")
        data = None
        if serialize:
            status, data = self._call(i, "serializeFMUState", handle)
            self._need(status == OK, f"serializeFMUState returned status {status}")
            status, _ = self._call(i, "freeFMUState", handle)
            self._need(status == OK, f"freeFMUState returned status {status}")
            handle = None
        errors = self._errors_since(i, mark)
        self._need(all("invalid parameters" in m for m in errors), f"getFMUState logged {errors}")
        self.slots[i] = Slot(handle, data, copy.deepcopy(self.expect[i]))
        return status

    def _load(self, i: int, data: bytes) -> None:
        status, handle = self._call(i, "deserializeFMUState", data)
        self._need(status == OK, f"deserializeFMUState returned status {status}")
        status, _ = self._call(i, "setFMUState", handle)
        self._need(status == OK, f"setFMUState returned status {status}")
        status, _ = self._call(i, "freeFMUState", handle)
        self._need(status == OK, f"freeFMUState returned status {status}")

    def _replay(self, i: int, slot: Slot, what: str) -> None:
        self.expect[i] = copy.deepcopy(slot.expect)
        self.stats["replays"] += 1
        for k, (op, outcome) in enumerate(slot.segment):
            self.stats["calls replayed"] += 1
            again = self.execute([op[0], i, *op[2:]], record=False)
            self._need(
                _key(again) == _key(outcome),
                f"{what}: call {k} ({op}) gave {again}, first {outcome}",
            )

    def _op_restore(self, i: int, mark: int) -> Any:
        slot = self.slots[i]
        if slot is None:
            return None
        if slot.data is not None:
            self._load(i, slot.data)
        else:
            status, _ = self._call(i, "setFMUState", slot.handle)
            self._need(status == OK, f"setFMUState returned status {status}")
        self._need(not self._errors_since(i, mark), "setFMUState of a saved state logged an error")
        self._replay(i, slot, "restored run")
        return OK

    def _op_transfer(self, src: int, mark: int, dst: int) -> Any:
        slot = self.slots[src]
        if slot is None or self.inst[dst] is None:
            return None
        data = slot.data
        if data is None:
            status, data = self._call(src, "serializeFMUState", slot.handle)
            self._need(status == OK, f"serializeFMUState returned status {status}")
        self._free_slot(dst)
        dst_mark = len(self.inst[dst].messages)
        self._load(dst, data)
        self._need(not self._errors_since(dst, dst_mark), "a moved state was refused")
        self._replay(dst, slot, "state moved to the other instance")
        return OK

    def _op_corrupt(self, i: int, mark: int, how: str) -> Any:
        data = _corrupt(self, i, how)
        before = self.outputs(i)
        mark = len(self.inst[i].messages)
        self._load(i, data)
        errors = self._errors_since(i, mark)
        self._need(any("state refused" in m for m in errors), f"corrupt state ({how}) not refused")
        self._need(_key(self.outputs(i)) == _key(before), f"corrupt state ({how}) changed outputs")
        return OK


def _verdict(var: Var, value: Any) -> bool | None:
    """True: the value must be accepted; False: refused; None: either (a declared bound).

    FMI 2.0 cannot declare an exclusive bound, so a value on a bound may be refused.
    """
    if var.kind is bool:
        return True
    if not math.isfinite(value):
        return False
    low = -math.inf if var.min is None else var.min
    high = math.inf if var.max is None else var.max
    if value < low or value > high:
        return False
    if var.kind is float and value in (low, high):
        return None
    return True


def _corrupt(runner: Runner, i: int, how: str) -> bytes:
    """A serialized state that ``SetFMUstate`` must refuse."""
    if how == "garbage":
        return b"\x00\xff not a state \x81"
    handle = runner._call(i, "getFMUState")[1]
    data = runner._call(i, "serializeFMUState", handle)[1]
    runner._call(i, "freeFMUState", handle)
    state = json.loads(data)
    if how == "truncated":
        return data[: len(data) // 2]
    if how == "list":
        return json.dumps([state]).encode()
    if how == "format":
        state["format"] = "hmcvt-fmu-state/0"
    elif how == "model":
        state["model"] = "SomeOtherModel"
    else:
        del state["values"]
    return json.dumps(state).encode()


# -- a program and a batch --------------------------------------------------------------------
def run_program(runner: Runner, program: list) -> list[str]:
    """Run one program; return the problems found (empty: it did what the docs promise)."""
    problems = []
    runner.begin()
    used = {op[1] for op in program} | {op[2] for op in program if op[0] == "transfer"}
    log: dict[int, list] = {0: [], 1: []}
    try:
        for op in program:
            outcome = runner.execute(op)
            log[op[1]].append((op, outcome))
        if used == {0, 1} and not any(op[0] == "transfer" for op in program):
            for i in (0, 1):  # no cross-talk: each instance's calls again, alone
                runner.stats["solo reruns"] += 1
                runner.begin()
                for k, (op, outcome) in enumerate(log[i]):
                    again = runner.execute([op[0], 2, *op[2:]])
                    runner._need(
                        _key(again) == _key(outcome),
                        f"instance {i} alone: call {k} ({op}) gave {again}, interleaved {outcome}",
                    )
    except ContractError as err:
        problems.append(str(err))
    except Exception:  # a harness error is reported like a mismatch
        problems.append("harness error: " + traceback.format_exc(limit=4))
    return problems


def _self_test(index: int) -> None:
    """Crash or hang at the program named by ``HMCVT_FUZZ_CRASH_AT`` / ``HMCVT_FUZZ_HANG_AT``.

    Only the test of the crash and hang accounting sets them.
    """
    if os.environ.get("HMCVT_FUZZ_CRASH_AT") == str(index):
        import ctypes

        ctypes.string_at(0)  # a segmentation fault
    if os.environ.get("HMCVT_FUZZ_HANG_AT") == str(index):
        time.sleep(3600)


def run_batch(fmu: Path, seed: int, count: int, start: int, report: Path, timeout_s: float) -> dict:
    """Run programs ``start .. count - 1`` of `seed`; write and return the JSON report."""
    from fmpy import extract
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as hypothesis_seed

    folder = Path(extract(str(fmu), tempfile.mkdtemp(prefix="fuzz_")))
    runner = Runner(FmuInfo.read(folder))
    result = {"fmu": str(fmu), "fmi": 3 if runner.info.fmi3 else 2, "seed": seed, "start": start}
    result.update(sequences=0, problem_count=0, problems=[], max_sequence_s=0.0)
    current = report.with_name(report.name + ".current")
    index = [0]

    @hypothesis_seed(seed)
    @settings(
        max_examples=count,
        database=None,
        deadline=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(programs(runner.info))
    def each(program: list) -> None:
        k, index[0] = index[0], index[0] + 1
        if k < start or k >= count:
            return
        current.write_text(json.dumps({"index": k, "program": program}))
        faulthandler.dump_traceback_later(timeout_s, exit=True)
        began = time.perf_counter()
        _self_test(k)
        problems = run_program(runner, program)
        faulthandler.cancel_dump_traceback_later()
        result["max_sequence_s"] = max(result["max_sequence_s"], time.perf_counter() - began)
        result["sequences"] += 1
        if problems:
            result["problem_count"] += 1
            if len(result["problems"]) < 20:
                result["problems"].append({"index": k, "problem": problems, "program": program})

    began = time.perf_counter()
    each()
    for i in range(3):
        runner.drop(i)
    result.update(calls=runner.calls, seconds=time.perf_counter() - began, generated=index[0])
    result["stats"] = dict(runner.stats)
    report.write_text(json.dumps(result, indent=1))
    current.unlink(missing_ok=True)
    return result


# -- the parent side: batches in subprocesses -------------------------------------------------
@dataclass
class FuzzSummary:
    """The outcome of :func:`fuzz` for one FMU."""

    fmu: str
    sequences: int = 0
    calls: int = 0
    seconds: float = 0.0
    max_sequence_s: float = 0.0
    crashes: list[dict] = field(default_factory=list)
    hangs: list[dict] = field(default_factory=list)
    mismatches: list[dict] = field(default_factory=list)
    mismatch_count: int = 0
    stats: Counter[str] = field(default_factory=Counter)


def fuzz(
    fmu: Path,
    seed: int,
    count: int,
    workdir: Path,
    timeout_s: float = 60.0,
    env: dict[str, str] | None = None,
) -> FuzzSummary:
    """Run `count` programs of `seed` on `fmu` in worker subprocesses; count what went wrong.

    A worker that dies (a signal, an abort, a hang past `timeout_s` on one program) is
    counted with the program it was running, and a new worker goes on after it.

    Parameters
    ----------
    fmu : Path
        The built FMU (FMI 2.0 or 3.0).
    seed : int
        Hypothesis seed: the same seed, count and code give the same programs.
    count : int
        Programs to run.
    workdir : Path
        Folder for the workers' reports.
    timeout_s : float
        Longest time one program may take [s]; past it the worker counts as hung.
    env : dict or None
        Extra environment variables of the workers.
    """
    summary = FuzzSummary(fmu=str(fmu))
    fd, name = tempfile.mkstemp(prefix=f"{Path(fmu).stem}_{seed}_", suffix=".json", dir=workdir)
    os.close(fd)  # a name of its own: batches of several FMUs may share `workdir`
    report = Path(name)
    current = report.with_name(report.name + ".current")
    start, began = 0, time.perf_counter()
    while start < count:
        command = [sys.executable, str(Path(__file__)), str(fmu), "--seed", str(seed)]
        command += ["--count", str(count), "--start", str(start), "--report", str(report)]
        command += ["--timeout", str(timeout_s)]
        current.unlink(missing_ok=True)
        report.unlink(missing_ok=True)
        try:
            done = subprocess.run(
                command,
                capture_output=True,
                text=True,
                env=None if env is None else {**os.environ, **env},
                timeout=timeout_s * (count - start + 2),
            )
            status, stderr = done.returncode, done.stderr
        except subprocess.TimeoutExpired as err:
            status, stderr = "killed", str(err.stderr or "")
        if status == 0 and report.is_file():
            result = json.loads(report.read_text())
            summary.sequences += result["sequences"]
            summary.calls += result["calls"]
            summary.max_sequence_s = max(summary.max_sequence_s, result["max_sequence_s"])
            summary.mismatch_count += result["problem_count"]
            summary.mismatches += [dict(p, seed=seed) for p in result["problems"]]
            summary.stats.update(result["stats"])
            break
        running = json.loads(current.read_text()) if current.is_file() else {"index": start}
        event = {"seed": seed, "status": status, "stderr": stderr[-3000:], **running}
        hang = status == "killed" or "Timeout (" in stderr
        (summary.hangs if hang else summary.crashes).append(event)
        summary.sequences += running["index"] - start + 1
        start = running["index"] + 1
    summary.seconds = time.perf_counter() - began
    return summary


def main(argv: list[str] | None = None) -> int:
    """Command line of the worker (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--report", type=Path, default=Path("fuzz_report.json"))
    parser.add_argument("--timeout", type=float, default=60.0, help="per program [s]")
    parser.add_argument("--replay", type=Path, default=None, help="run this program (JSON)")
    args = parser.parse_args(argv)
    faulthandler.enable()
    if args.replay is not None:
        from fmpy import extract

        program = json.loads(args.replay.read_text())
        program = program.get("program", program) if isinstance(program, dict) else program
        folder = Path(extract(str(args.fmu), tempfile.mkdtemp(prefix="fuzz_")))
        problems = run_program(Runner(FmuInfo.read(folder)), program)
        print("\n".join(problems) or "no problem")
        return 1 if problems else 0
    run_batch(args.fmu, args.seed, args.count, args.start, args.report, args.timeout)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))  # fmu_instance
    sys.exit(main())
