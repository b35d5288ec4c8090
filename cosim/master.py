"""Fixed-step multi-rate co-simulation master over fmpy's FMU2Slave."""

from __future__ import annotations

import heapq
import math
import tempfile
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription

from cosim.errors import AlgebraicLoopError, ConfigurationError, CosimStepError
from cosim.recorder import Recorder
from cosim.system import TICKS_PER_SECOND, Connection, System, to_ticks

__all__ = [
    "ALGORITHMS",
    "Master",
    "find_algebraic_loop",
    "output_dependencies",
    "simulate",
    "step_order",
]

ALGORITHMS = ("gauss-seidel", "jacobi")
"""Gauss-Seidel: each component sees the outputs of the components stepped before it in
the same macro step. Jacobi: every component sees the outputs from the start of the step."""

_LOG_LINES = 50
_FMI2_FATAL = 4
_SETTABLE = {"parameter", "input"}
_GET = {t: f"get{t}" for t in ("Real", "Integer", "Boolean", "String")}
_SET = {t: f"set{t}" for t in ("Real", "Integer", "Boolean", "String")}
_CAST = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def output_dependencies(md: ModelDescription) -> dict[str, set[str]]:
    """Return the inputs each output depends on directly (feedthrough).

    Parameters
    ----------
    md : fmpy.model_description.ModelDescription

    Returns
    -------
    dict of str to set of str
        Output name -> names of the inputs it depends on. An output without a
        ``dependencies`` attribute depends on every input (FMI 2.0, section 3.3.1);
        ``dependencies=""`` declares no feedthrough.
    """
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    deps: dict[str, set[str]] = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:
            deps[unknown.variable.name] = set(inputs)
        else:
            deps[unknown.variable.name] = {v.name for v in unknown.dependencies} & inputs
    return deps


def find_algebraic_loop(
    connections: Iterable[Connection], feedthrough: Mapping[str, Mapping[str, set[str]]]
) -> list[str] | None:
    """Find a loop of direct feedthrough through the connections.

    Parameters
    ----------
    connections : iterable of Connection
    feedthrough : mapping
        Instance name -> output name -> inputs it depends on directly
        (see :func:`output_dependencies`).

    Returns
    -------
    list of str or None
        The variables of one loop as ``instance.variable`` in signal order, or None.
    """
    graph: dict[str, list[str]] = {}
    for con in connections:
        src = f"{con.start_component}.{con.start_variable}"
        dst = f"{con.end_component}.{con.end_variable}"
        graph.setdefault(src, []).append(dst)
    for instance, outputs in feedthrough.items():
        for output, inputs in outputs.items():
            for name in sorted(inputs):
                graph.setdefault(f"{instance}.{name}", []).append(f"{instance}.{output}")
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    for root in sorted(graph):
        if state.get(root):
            continue
        stack: list[tuple[str, Iterable[str]]] = [(root, iter(graph.get(root, ())))]
        path = [root]
        state[root] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                stack.pop()
                path.pop()
                state[node] = 2
            elif state.get(child) == 1:
                return path[path.index(child) :]
            elif not state.get(child):
                state[child] = 1
                path.append(child)
                stack.append((child, iter(graph.get(child, ()))))
    return None


def _strongly_connected(nodes: Sequence[str], edges: set[tuple[str, str]]) -> list[list[str]]:
    """Tarjan's algorithm; components in no particular order."""
    succ: dict[str, list[str]] = {n: [] for n in nodes}
    for a, b in sorted(edges):
        succ[a].append(b)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    result: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in succ[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                group.append(top)
                if top == node:
                    break
            result.append(group)

    for n in nodes:
        if n not in index:
            visit(n)
    return result


def _priority_toposort(
    nodes: Sequence[str], edges: set[tuple[str, str]], key: Callable[[str], tuple]
) -> list[str]:
    """Kahn's algorithm, smallest key first; a cycle is broken at its smallest key."""
    remaining = set(nodes)
    indegree = {n: 0 for n in nodes}
    for a, b in edges:
        if a in remaining and b in remaining and a != b:
            indegree[b] += 1
    ready = [(key(n), n) for n in nodes if indegree[n] == 0]
    heapq.heapify(ready)
    order: list[str] = []
    while remaining:
        if not ready:
            pick = min(remaining, key=key)
            ready.append((key(pick), pick))
        _, node = heapq.heappop(ready)
        if node not in remaining:
            continue
        remaining.discard(node)
        order.append(node)
        for a, b in edges:
            if a == node and b in remaining and a != b:
                indegree[b] -= 1
                if indegree[b] == 0:
                    heapq.heappush(ready, (key(b), b))
    return order


def step_order(
    instances: Sequence[str],
    connections: Iterable[Connection],
    feedthrough: Mapping[str, Mapping[str, set[str]]],
    step_ticks: Mapping[str, int],
) -> list[str]:
    """Derive the Gauss-Seidel step order.

    Every component is stepped after the components it takes inputs from, except
    inside a feedback cycle. Inside a cycle a component whose receiving input feeds
    through to an output is stepped after its source; the remaining ties go to the
    component with the longer step first ("slowest first": the controller before the
    plant), then to declaration order. Connections that point backwards in the order
    carry the value from the start of the macro step (a one-step delay).

    Parameters
    ----------
    instances : sequence of str
        Instance names in declaration order.
    connections : iterable of Connection
    feedthrough : mapping
        Instance -> output -> inputs it depends on (:func:`output_dependencies`).
    step_ticks : mapping of str to int
        Each instance's own step [ns].

    Returns
    -------
    list of str
        Instance names in step order.
    """
    connections = list(connections)
    rank = {name: i for i, name in enumerate(instances)}

    def key(name: str) -> tuple[int, int]:
        return (-step_ticks[name], rank[name])

    edges = {
        (c.start_component, c.end_component)
        for c in connections
        if c.start_component != c.end_component
    }
    fed = {
        (c.start_component, c.end_component)
        for c in connections
        if c.start_component != c.end_component
        and any(c.end_variable in ins for ins in feedthrough.get(c.end_component, {}).values())
    }
    groups = _strongly_connected(list(instances), edges)
    group_of = {n: i for i, g in enumerate(groups) for n in g}
    group_edges = {(group_of[a], group_of[b]) for a, b in edges if group_of[a] != group_of[b]}
    group_ids = [str(i) for i in range(len(groups))]
    group_order = _priority_toposort(
        group_ids,
        {(str(a), str(b)) for a, b in group_edges},
        lambda g: (min(rank[n] for n in groups[int(g)]),),
    )
    order: list[str] = []
    for g in group_order:
        members = groups[int(g)]
        inner = {(a, b) for a, b in fed if a in members and b in members}
        order += _priority_toposort(sorted(members, key=key), inner, key)
    return order


@dataclass
class _Var:
    name: str
    vr: int
    type: str
    causality: str


class _Instance:
    """One loaded FMU: value references by name, typed get/set, the captured log."""

    def __init__(self, name: str, md: ModelDescription, fmu_path: Path) -> None:
        self.name = name
        self.md = md
        self.fmu_path = fmu_path
        self.vars = {
            v.name: _Var(v.name, v.valueReference, _base_type(v.type), v.causality)
            for v in md.modelVariables
        }
        self.log: deque[str] = deque(maxlen=_LOG_LINES)
        self.slave: FMU2Slave | None = None
        self.instantiated = False
        self.fatal = False  # after fmi2Fatal no further FMI call is allowed

    def load(self, unzip_dir: str) -> None:
        def logger(_env, _inst, status, _category, message) -> None:
            labels = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
            label = labels[status] if 0 <= status < len(labels) else str(status)
            text = message.decode("utf-8", "replace") if message else ""
            self.log.append(f"[{label}] {text}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = callbacks  # keep the ctypes callbacks alive
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self.slave.instantiate(callbacks=callbacks, loggingOn=True)
        self.instantiated = True

    def getter(self, names: Sequence[str]) -> tuple[list[str], Callable[[], list]]:
        """Return a function reading ``names`` in bulk, one FMI call per type.

        Returns
        -------
        layout : list of str
            ``names`` grouped by type (first-seen type first): the order of the values.
        read : callable
            Returns the current values in the order of ``layout``.
        """
        by_type: dict[str, list[str]] = {}
        for name in names:
            by_type.setdefault(self.vars[name].type, []).append(name)
        calls = [
            (getattr(self.slave, _GET[typ]), [self.vars[n].vr for n in group])
            for typ, group in by_type.items()
        ]
        layout = [n for group in by_type.values() for n in group]
        if len(calls) == 1:
            fn, vrs = calls[0]
            return layout, lambda: fn(vrs)
        return layout, lambda: [v for fn, vrs in calls for v in fn(vrs)]

    def setter(self, name: str) -> Callable[[float | int | bool | str], None]:
        """Return a function setting ``name`` (converted to its FMI type)."""
        var = self.vars[name]
        fn, cast, vrs = getattr(self.slave, _SET[var.type]), _CAST[var.type], [var.vr]
        return lambda value: fn(vrs, [cast(value)])

    def set(self, name: str, value: float | int | bool | str) -> None:
        self.setter(name)(value)


def _load_description(name: str, path: Path) -> _Instance:
    try:
        md = read_model_description(str(path))
    except Exception as err:  # fmpy raises ValidationError, zipfile.BadZipFile, KeyError...
        raise ConfigurationError(
            [f"component {name!r}: {path} is not a valid FMI 2.0 FMU: {err}"]
        ) from err
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ConfigurationError(
            [
                f"component {name!r}: {path} must be an FMI 2.0 co-simulation FMU, "
                f"got FMI {md.fmiVersion} without CoSimulation"
            ]
        )
    return _Instance(name, md, path)


def _base_type(fmi_type: str) -> str:
    return "Integer" if fmi_type == "Enumeration" else fmi_type


def _value_problem(var: _Var, value: object) -> str | None:
    ok = {
        "Real": isinstance(value, int | float) and not isinstance(value, bool),
        "Integer": isinstance(value, int) and not isinstance(value, bool),
        "Boolean": isinstance(value, bool),
        "String": isinstance(value, str),
    }[var.type]
    if not ok:
        return f"is {var.type}, got {type(value).__name__} {value!r}"
    if var.type == "Real" and not math.isfinite(value):
        return f"must be finite, got {value}"
    return None


class Master:
    """Fixed-step multi-rate master (Gauss-Seidel or Jacobi).

    The master works in integer nanosecond ticks. The macro step ``H`` is the
    experiment's step; each component has its own step ``h``, which divides ``H``
    (the component takes ``H/h`` sub-steps per macro step, inputs held) or is a
    multiple ``k*H`` (the component steps every ``k``-th macro step). Results are
    recorded after initialization and after every macro step.

    Gauss-Seidel (default): components are stepped in :attr:`order`; before its step a
    component's inputs are set from the current outputs of its sources, so a source
    stepped earlier in the same macro step passes its new value and a source stepped
    later (a feedback path) passes the value from the start of the step: in the study
    ``pedal.do_step; controller inputs from the pedal now and the plant at t;
    controller.do_step; plant inputs; plant.do_step; record`` - the controller sees
    the plant one step late (docs/conventions.md). Jacobi: every component steps from
    the inputs transferred at the end of the previous macro step; a connection is
    updated when both ends have completed a step (libcosim's fixed-step rule).

    Parameters
    ----------
    system : System
    algorithm : {"gauss-seidel", "jacobi"}
    record : sequence of str or None
        Variables to record as ``instance.variable``; None records every output.

    Raises
    ------
    ConfigurationError
        Listing every problem of the system (unknown component or variable, wrong
        causality, type mismatch, missing FMU, bad step); :class:`AlgebraicLoopError`
        for a loop of direct feedthrough.
    """

    def __init__(
        self,
        system: System,
        *,
        algorithm: str = "gauss-seidel",
        record: Sequence[str] | None = None,
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise ConfigurationError(
                [f"algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}"]
            )
        system.check()
        self.system = system
        self.algorithm = algorithm
        self._instances = {
            c.name: _load_description(c.name, Path(c.fmu)) for c in system.components
        }
        problems = self._variable_problems()
        self.record = self._record_list(record, problems)
        if problems:
            raise ConfigurationError(problems)
        feedthrough = {n: output_dependencies(i.md) for n, i in self._instances.items()}
        self._feedthrough = feedthrough
        loop = find_algebraic_loop(system.connections, feedthrough)
        if loop:
            raise AlgebraicLoopError(loop)
        exp = system.experiment
        self._macro = to_ticks(exp.step_size_s)
        self._own = system.step_ticks()
        self.order: list[str] = step_order(
            [c.name for c in system.components], system.connections, feedthrough, self._own
        )
        """Instance names in step order."""

    # -- checks ---------------------------------------------------------------------
    def _variable_problems(self) -> list[str]:
        found: list[str] = []
        for con in self.system.connections:
            src = self._lookup(con.start_component, con.start_variable, found, str(con))
            dst = self._lookup(con.end_component, con.end_variable, found, str(con))
            if src and src.causality != "output":
                found.append(
                    f"connection {con}: {con.start_component}.{src.name} has causality "
                    f"{src.causality!r}; a connection must start at an output"
                )
            if dst and dst.causality != "input":
                found.append(
                    f"connection {con}: {con.end_component}.{dst.name} has causality "
                    f"{dst.causality!r}; a connection must end at an input"
                )
            if src and dst and src.type != dst.type:
                found.append(
                    f"connection {con}: type mismatch, {con.start_component}.{src.name} "
                    f"is {src.type} but {con.end_component}.{dst.name} is {dst.type}"
                )
        for comp in self.system.components:
            for name, value in comp.parameters.items():
                var = self._lookup(comp.name, name, found, f"component {comp.name!r}")
                if var is None:
                    continue
                if var.causality not in _SETTABLE:
                    found.append(
                        f"component {comp.name!r}: {name} has causality {var.causality!r}; "
                        "only parameters and inputs take start values"
                    )
                problem = _value_problem(var, value)
                if problem:
                    found.append(f"component {comp.name!r}: {name} {problem}")
        return found

    def _lookup(self, instance: str, name: str, found: list[str], where: str) -> _Var | None:
        inst = self._instances.get(instance)
        if inst is None:
            return None  # reported by System.problems()
        var = inst.vars.get(name)
        if var is None:
            close = sorted(v for v in inst.vars if v.split("_")[0] == name.split("_")[0])
            hint = f" (similar: {', '.join(close[:5])})" if close else ""
            found.append(
                f"{where}: {instance} ({inst.md.modelName}) has no variable {name!r}{hint}"
            )
        return var

    def _record_list(self, record: Sequence[str] | None, found: list[str]) -> list[str]:
        if record is None:
            return [
                f"{n}.{v.name}"
                for n, inst in self._instances.items()
                for v in inst.vars.values()
                if v.causality == "output" and v.type != "String"
            ]
        names = []
        for item in record:
            instance, _, name = item.partition(".")
            if instance not in self._instances:
                known = ", ".join(self._instances)
                found.append(f"record {item!r}: unknown component {instance!r}; known: {known}")
                continue
            var = self._lookup(instance, name, found, f"record {item!r}")
            if var is not None and var.type == "String":
                found.append(f"record {item!r}: String variables cannot be recorded")
            elif var is not None:
                names.append(item)
        return names

    # -- run ------------------------------------------------------------------------
    def run(self) -> np.ndarray:
        """Instantiate, initialize, step to the stop time and terminate.

        Returns
        -------
        numpy.ndarray
            Structured array, ``time`` [s] first, then the recorded variables named
            ``instance.variable``, one row per communication point.

        Raises
        ------
        CosimStepError
            If an FMU call fails; it names the component, the time and the FMU's log.
        """
        with tempfile.TemporaryDirectory(prefix="hmcvt_cosim_") as tmp:
            try:
                return self._run(tmp)
            finally:
                self._release()

    def _call(self, inst: _Instance, time_ticks: int, fn: Callable, *args: object) -> object:
        try:
            return fn(*args)
        except FMICallException as err:
            inst.fatal = err.status == _FMI2_FATAL
            raise CosimStepError(
                inst.name, time_ticks / TICKS_PER_SECOND, err.status, list(inst.log), err.function
            ) from err

    def _run(self, tmp: str) -> np.ndarray:
        exp = self.system.experiment
        start = to_ticks(exp.start_time_s)
        stop = to_ticks(exp.stop_time_s)
        start_s = start / TICKS_PER_SECOND
        insts = [self._instances[n] for n in self.order]
        for i, inst in enumerate(insts):
            unzip = extract(str(inst.fmu_path), unzipdir=str(Path(tmp) / f"{i}_{inst.name}"))
            try:
                inst.load(unzip)
            except FMICallException as err:
                raise CosimStepError(inst.name, start_s, err.status, list(inst.log)) from err
            except Exception as err:  # fmpy raises a bare Exception on fmi2Instantiate
                raise CosimStepError(
                    inst.name, start_s, 3, [*inst.log, str(err)], "fmi2Instantiate"
                ) from err
        for inst in insts:
            self._call(inst, start, inst.slave.setupExperiment, None, start_s)
            for name, value in self.system.component(inst.name).parameters.items():
                self._call(inst, start, inst.set, name, value)
        for inst in insts:
            self._call(inst, start, inst.slave.enterInitializationMode)

        watched = {n: self._instances[n].getter(self._watched(n)) for n in self.order}
        readers = {n: read for n, (_, read) in watched.items()}
        positions = {n: {v: i for i, v in enumerate(layout)} for n, (layout, _) in watched.items()}
        cache: dict[str, list] = {}
        feeds = {n for n, deps in self._feedthrough.items() if any(deps.values())}
        dirty: set[str] = set()  # feedthrough components whose inputs changed

        def refresh(name: str, t: int) -> None:
            cache[name] = self._call(self._instances[name], t, readers[name])
            dirty.discard(name)

        # a connection, resolved once: source, its slot in the cache, destination, setter
        links = {
            con: (
                con.start_component,
                positions[con.start_component][con.start_variable],
                self._instances[con.end_component],
                self._instances[con.end_component].setter(con.end_variable),
                con.end_component if con.end_component in feeds else None,
            )
            for con in self.system.connections
        }
        incoming = {n: [] for n in self.order}
        for con in self.system.connections:
            incoming[con.end_component].append(links[con])

        def transfer(link: tuple, t: int) -> None:
            src, slot, dst, put, marks = link
            if src in dirty:
                refresh(src, t)
            self._call(dst, t, put, cache[src][slot])
            if marks is not None:
                dirty.add(marks)

        for _ in range(len(insts)):  # propagate initial values along the connections
            for inst in insts:
                for link in incoming[inst.name]:
                    refresh(link[0], start)
                    transfer(link, start)
        for inst in insts:
            self._call(inst, start, inst.slave.exitInitializationMode)
        for name in self.order:
            refresh(name, start)
        for con in self.system.connections:
            transfer(links[con], start)

        macro = self._macro
        every = {n: max(1, self._own[n] // macro) for n in self.order}
        rec_names = [(n, v) for n, _, v in (r.partition(".") for r in self.record)]
        rec_sources = list(dict.fromkeys(n for n, _ in rec_names))
        rec_slots = [(n, positions[n][v]) for n, v in rec_names]
        recorder = Recorder(self.record, self._record_types(), (stop - start) // macro + 1)

        def record(t: int) -> None:
            for name in rec_sources:
                if name in dirty:
                    refresh(name, t)
            recorder.append(t / TICKS_PER_SECOND, [cache[n][i] for n, i in rec_slots])

        record(start)
        jacobi = self.algorithm == "jacobi"
        plan = [
            (
                name,
                self._instances[name],
                every[name],
                [] if jacobi else incoming[name],  # Jacobi transfers after the step
                self._own[name],
                max(1, macro // self._own[name]),
            )
            for name in self.order
        ]
        delayed = [  # Jacobi: a connection is updated when both ends have completed a step
            (links[c], math.lcm(every[c.start_component], every[c.end_component]))
            for c in self.system.connections
            if jacobi
        ]
        for k in range((stop - start) // macro):
            t = start + k * macro
            for name, inst, every_k, inputs, h, substeps in plan:
                if k % every_k:
                    continue
                for link in inputs:
                    transfer(link, t)
                for j in range(substeps):
                    tj = t + j * h
                    self._call(
                        inst, tj, inst.slave.doStep, tj / TICKS_PER_SECOND, h / TICKS_PER_SECOND
                    )
                refresh(name, t + h * substeps)
            for link, both in delayed:
                if (k + 1) % both == 0:
                    transfer(link, t + macro)
            record(t + macro)
        for inst in insts:
            self._call(inst, stop, inst.slave.terminate)
        return recorder.result()

    def _watched(self, name: str) -> list[str]:
        names = {c.start_variable for c in self.system.connections if c.start_component == name}
        names |= {r.partition(".")[2] for r in self.record if r.partition(".")[0] == name}
        return sorted(names)

    def _record_types(self) -> list[str]:
        types = []
        for item in self.record:
            instance, _, name = item.partition(".")
            types.append(self._instances[instance].vars[name].type)
        return types

    def _release(self) -> None:
        # FMI 2.0 allows no call after fmi2Fatal, not even fmi2FreeInstance. pythonfmu 0.7.0
        # has already released the instance's Python objects when it reported the fatal
        # error; fmi2FreeInstance would release them again and a later collection crashes.
        for inst in self._instances.values():
            if inst.instantiated and not inst.fatal:
                inst.slave.freeInstance()
            inst.instantiated = False


def simulate(
    system: System, *, algorithm: str = "gauss-seidel", record: Sequence[str] | None = None
) -> np.ndarray:
    """Run ``system`` with the fixed-step master; return the recording.

    Parameters
    ----------
    system : System
    algorithm : {"gauss-seidel", "jacobi"}
        See :class:`Master`.
    record : sequence of str or None
        Variables as ``instance.variable``; None records every output.

    Returns
    -------
    numpy.ndarray
        Structured array, ``time`` [s] first.
    """
    return Master(system, algorithm=algorithm, record=record).run()
