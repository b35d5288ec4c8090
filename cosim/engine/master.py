"""Fixed-step multi-rate co-simulation master over fmpy (FMI 2.0 and 3.0): checks, run loop."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.engine.instance import FmuInstance, Variable
from cosim.engine.observers import Observer, StopWhen
from cosim.engine.recorder import Recorder
from cosim.engine.schedule import find_algebraic_loop, output_dependencies, step_order
from cosim.engine.system import TICKS_PER_SECOND, Connection, System, to_ticks
from cosim.errors import AlgebraicLoopError, ConfigurationError, CosimStepError

__all__ = ["ALGORITHMS", "Master", "StepPlan", "Transfer", "simulate"]

ALGORITHMS = ("gauss-seidel", "jacobi")
"""Gauss-Seidel: each component sees the outputs of the components stepped before it in
the same macro step. Jacobi: every component sees the outputs from the start of the step."""

_SETTABLE = {"parameter", "input"}


@dataclass(frozen=True)
class Transfer:
    """Connections into one instance, resolved once: where their values come from, one set.

    Parameters
    ----------
    sources : tuple of (str, int)
        Per connection, the source instance and the position of the source variable in
        that instance's watched outputs.
    target : FmuInstance
    put : callable
        Sets the destination inputs, in the order of ``sources``, in one call per type.
    stale : str or None
        The destination, if an output of it feeds through from an input: its outputs must
        be read again after a transfer.
    """

    sources: tuple[tuple[str, int], ...]
    target: FmuInstance
    put: Callable[[Sequence[float | int | bool | str]], None]
    stale: str | None


@dataclass(frozen=True)
class StepPlan:
    """One component's share of a macro step.

    Parameters
    ----------
    name : str
        Instance name.
    instance : FmuInstance
    every : int, >= 1
        It steps at every ``every``-th macro step (its own step is that many macro steps).
    substeps : int, >= 1
        Steps of its own size per macro step in which it steps.
    step_ticks : int
        Its own step [ns].
    inputs : Transfer or None
        Its inputs, set right before its step (Gauss-Seidel; None for Jacobi and for a
        component without inputs).
    step : callable
        ``step(t_s, h_s)``: its ``fmi2DoStep`` / ``fmi3DoStep``.
    """

    name: str
    instance: FmuInstance
    every: int
    substeps: int
    step_ticks: int
    inputs: Transfer | None
    step: Callable[[float, float], None]


class _Outputs:
    """The watched outputs of every instance: read in bulk, read again only when stale."""

    def __init__(self, instances: Mapping[str, FmuInstance], watched: Mapping[str, list[str]]):
        self._instances = instances
        self._read: dict[str, Callable[[], list]] = {}
        self.slots: dict[str, dict[str, int]] = {}
        for name, inst in instances.items():
            layout, self._read[name] = inst.getter(watched[name])
            self.slots[name] = {v: i for i, v in enumerate(layout)}
        self._values: dict[str, list] = {}
        self._stale: set[str] = set()  # feedthrough components whose inputs changed
        self._sent: dict[int, list] = {}  # id(transfer) -> the values it set last

    def refresh(self, name: str, t: int) -> None:
        """Read the outputs of ``name`` at ``t`` [ns]."""
        self._values[name] = self._instances[name].call(t, self._read[name])
        self._stale.discard(name)

    def current(self, name: str, t: int) -> list:
        """Return the outputs of ``name``, read again first if its inputs changed."""
        if name in self._stale:
            self.refresh(name, t)
        return self._values[name]

    def transfer(self, transfer: Transfer, t: int) -> None:
        """Set the destination inputs of ``transfer`` from its sources' current outputs.

        Only changed values are sent: an FMI input keeps its value until it is set, and
        nothing else sets these inputs during a run.
        """
        values = [self.current(source, t)[slot] for source, slot in transfer.sources]
        if values == self._sent.get(id(transfer)):
            return
        transfer.target.call(t, transfer.put, values)
        self._sent[id(transfer)] = values
        if transfer.stale is not None:
            self._stale.add(transfer.stale)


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
    instances : mapping of str to FmuInstance or None
        Instances to run, by component name, already instantiated (and reset if they ran
        before) by their owner, which also frees them: :meth:`run_loaded` runs them and
        :meth:`run` must not be called (:class:`cosim.engine.pool.InstancePool`). None: the
        master opens its own and :meth:`run` loads and frees them.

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
        instances: Mapping[str, FmuInstance] | None = None,
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise ConfigurationError(
                [f"algorithm must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}"]
            )
        system.check()
        self.system = system
        self.algorithm = algorithm
        self._owned = instances is None
        if instances is None:
            instances = {c.name: FmuInstance.open(c.name, Path(c.fmu)) for c in system.components}
        self._instances = dict(instances)
        wrong = [
            c.name
            for c in system.components
            if c.name not in self._instances or self._instances[c.name].fmu_path != Path(c.fmu)
        ]
        wrong += sorted(set(self._instances) - {c.name for c in system.components})
        if wrong:
            raise ConfigurationError(
                [
                    "the instances given must be one per component, of its FMU; "
                    f"missing, of another FMU or not a component: {', '.join(wrong)}"
                ]
            )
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
                problem = var.value_problem(value)
                if problem:
                    found.append(f"component {comp.name!r}: {name} {problem}")
        return found

    def _lookup(self, instance: str, name: str, found: list[str], where: str) -> Variable | None:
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
    def run(self, observers: Sequence[Observer] = (), until: StopWhen | None = None) -> np.ndarray:
        """Instantiate, run (:meth:`run_loaded`) and free the instances.

        Parameters
        ----------
        observers : sequence of Observer
            Called with the recorded values at every communication point, after the
            master's own recorder.
        until : StopWhen or None
            Ends the run before the stop time; None: run to the stop time.

        Returns
        -------
        numpy.ndarray
            Structured array, ``time`` [s] first, then the recorded variables named
            ``instance.variable``, one row per communication point.

        Raises
        ------
        CosimStepError
            If an FMU call fails; it names the component, the time and the FMU's log, and
            a failure while stepping carries the rows recorded until then (``recording``).
        """
        if not self._owned:
            raise ConfigurationError(["this master runs instances it was given: use run_loaded"])
        start_s = self.system.experiment.start_time_s
        try:
            for name in self.order:
                self._instances[name].load(start_s)
            return self.run_loaded(observers, until)
        finally:
            for inst in self._instances.values():
                inst.release()

    def run_loaded(
        self, observers: Sequence[Observer] = (), until: StopWhen | None = None
    ) -> np.ndarray:
        """Set up and initialize the instantiated instances, step to the stop time, terminate.

        Each instance must be freshly instantiated or reset (``fmi2Reset``); parameters
        are set from the system. :meth:`run` calls this between loading and freeing.

        Parameters
        ----------
        observers : sequence of Observer
            As for :meth:`run`.
        until : StopWhen or None
            As for :meth:`run`: the run then terminates at that point.

        Returns
        -------
        numpy.ndarray
            As for :meth:`run`.
        """
        exp = self.system.experiment
        start, stop, macro = to_ticks(exp.start_time_s), to_ticks(exp.stop_time_s), self._macro
        insts = [self._instances[n] for n in self.order]
        for inst in insts:
            for name, value in self.system.component(inst.name).parameters.items():
                inst.call(start, inst.setter([name]), [value])  # one call each: clear errors
        for inst in insts:
            inst.call(start, inst.enter_initialization, start / TICKS_PER_SECOND)
        outputs = _Outputs(self._instances, {n: self._watched(n) for n in self.order})
        incoming = {n: self._transfer(n, self._into(n), outputs) for n in self.order}
        transfers = [t for t in incoming.values() if t is not None]
        for _ in insts:  # propagate the initial values along the connections
            for transfer in transfers:
                for source, _slot in transfer.sources:
                    outputs.refresh(source, start)
                outputs.transfer(transfer, start)
        for inst in insts:
            inst.call(start, inst.slave.exitInitializationMode)
        for name in self.order:
            outputs.refresh(name, start)
        for transfer in transfers:
            outputs.transfer(transfer, start)

        recorder = Recorder(self.record, self._record_types(), (stop - start) // macro + 1)
        watchers = (recorder, *observers)
        recorded = [(n, outputs.slots[n][v]) for n, _, v in (r.partition(".") for r in self.record)]
        sources = list(dict.fromkeys(name for name, _ in recorded))

        watch = None if until is None else until.columns(self.record)

        def observe(t: int) -> bool:  # record the point; True: ``until`` ends the run there
            now = {name: outputs.current(name, t) for name in sources}
            row = [now[name][slot] for name, slot in recorded]
            for watcher in watchers:
                watcher.observe(t / TICKS_PER_SECOND, row)
            return watch is not None and bool(
                until.test(t / TICKS_PER_SECOND, *(row[i] for i in watch))
            )

        plan = self._plan(incoming)
        delayed = self._delayed(plan, outputs)
        end = start
        try:
            ended = observe(start)
            for k in range(0 if ended else (stop - start) // macro):
                t = start + k * macro
                for step in plan:
                    if k % step.every:
                        continue
                    if step.inputs is not None:
                        outputs.transfer(step.inputs, t)
                    inst, h = step.instance, step.step_ticks
                    for j in range(step.substeps):
                        tj = t + j * h
                        inst.call(tj, step.step, tj / TICKS_PER_SECOND, h / TICKS_PER_SECOND)
                    outputs.refresh(step.name, t + h * step.substeps)
                for transfer, both in delayed:
                    if (k + 1) % both == 0:
                        outputs.transfer(transfer, t + macro)
                end = t + macro
                if observe(end):
                    break
        except CosimStepError as err:
            err.recording = recorder.result()  # up to the last complete macro step
            raise
        for inst in insts:
            inst.call(end, inst.slave.terminate)
        return recorder.result()

    def _into(self, name: str) -> list[Connection]:
        """Return the connections ending at instance ``name``."""
        return [con for con in self.system.connections if con.end_component == name]

    def _transfer(
        self, name: str, connections: Sequence[Connection], outputs: _Outputs
    ) -> Transfer | None:
        """Return the transfer of ``connections`` (all into ``name``), None if there are none."""
        if not connections:
            return None
        target = self._instances[name]
        return Transfer(
            sources=tuple(
                (con.start_component, outputs.slots[con.start_component][con.start_variable])
                for con in connections
            ),
            target=target,
            put=target.setter([con.end_variable for con in connections]),
            stale=name if any(self._feedthrough[name].values()) else None,
        )

    def _plan(self, incoming: Mapping[str, Transfer | None]) -> list[StepPlan]:
        macro, jacobi = self._macro, self.algorithm == "jacobi"
        return [
            StepPlan(
                name=name,
                instance=self._instances[name],
                every=max(1, self._own[name] // macro),
                substeps=max(1, macro // self._own[name]),
                step_ticks=self._own[name],
                inputs=None if jacobi else incoming[name],  # Jacobi transfers after
                step=self._instances[name].stepper(),
            )
            for name in self.order
        ]

    def _delayed(self, plan: Sequence[StepPlan], outputs: _Outputs) -> list[tuple[Transfer, int]]:
        """Jacobi: the transfers, by destination and by the macro-step period at which both
        ends of their connections have completed a step."""
        if self.algorithm != "jacobi":
            return []
        every = {step.name: step.every for step in plan}
        groups: dict[tuple[str, int], list[Connection]] = {}
        for con in self.system.connections:
            both = math.lcm(every[con.start_component], every[con.end_component])
            groups.setdefault((con.end_component, both), []).append(con)
        return [
            (self._transfer(name, connections, outputs), both)
            for (name, both), connections in groups.items()
        ]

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


def simulate(
    system: System,
    *,
    algorithm: str = "gauss-seidel",
    record: Sequence[str] | None = None,
    until: StopWhen | None = None,
) -> np.ndarray:
    """Run ``system`` with the fixed-step master; return the recording.

    Parameters
    ----------
    system : System
    algorithm : {"gauss-seidel", "jacobi"}
        See :class:`Master`.
    record : sequence of str or None
        Variables as ``instance.variable``; None records every output.
    until : StopWhen or None
        Ends the run at the first point where its test holds (:class:`StopWhen`).

    Returns
    -------
    numpy.ndarray
        Structured array, ``time`` [s] first.
    """
    return Master(system, algorithm=algorithm, record=record).run(until=until)
