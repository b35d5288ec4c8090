"""The system description: components, connections, experiment; the study's wiring."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import ConfigurationError

__all__ = [
    "CONTROLLER",
    "PEDAL",
    "PLANT",
    "STUDY_CONNECTIONS",
    "STUDY_INSTANCES",
    "TICKS_PER_SECOND",
    "Component",
    "Connection",
    "Experiment",
    "System",
    "hmcvt_system",
    "to_ticks",
]

TICKS_PER_SECOND = 1_000_000_000
"""The master's time unit is the nanosecond (as in libcosim)."""

ParameterValue = float | int | bool | str


def to_ticks(seconds: float, what: str = "time") -> int:
    """Convert a time to integer nanosecond ticks.

    Parameters
    ----------
    seconds : float
        Time or step [s]; must be a whole number of nanoseconds (to 1e-6 ns).
    what : str
        Name used in the error message.

    Returns
    -------
    int
        ``round(seconds * 1e9)``.

    Raises
    ------
    ConfigurationError
        If ``seconds`` is not finite or not a whole number of nanoseconds.
    """
    if not math.isfinite(seconds):
        raise ConfigurationError([f"{what} must be a finite number of seconds, got {seconds}"])
    ticks = round(seconds * TICKS_PER_SECOND)
    if abs(ticks - seconds * TICKS_PER_SECOND) > 1e-6 * max(1.0, abs(ticks)):
        raise ConfigurationError(
            [f"{what} must be a whole number of nanoseconds, got {seconds!r} s"]
        )
    return ticks


@dataclass(frozen=True)
class Component:
    """One FMU instance of the system.

    Parameters
    ----------
    name : str
        Instance name (unique in the system; no dots).
    fmu : Path
        The FMU file.
    parameters : mapping of str to float, int, bool or str
        Start values set before initialization, by FMU variable name.
    step_size_s : float or None, > 0
        The component's own communication step [s]; it must divide the macro step or
        be a whole multiple of it. None: the macro step.
    """

    name: str
    fmu: Path
    parameters: Mapping[str, ParameterValue] = field(default_factory=dict)
    step_size_s: float | None = None


@dataclass(frozen=True)
class Connection:
    """A signal from an output of one component to an input of another.

    Parameters
    ----------
    start_component, start_variable : str
        The source: component instance name and output variable name.
    end_component, end_variable : str
        The destination: component instance name and input variable name.
    """

    start_component: str
    start_variable: str
    end_component: str
    end_variable: str

    @classmethod
    def parse(cls, start: str, end: str) -> Connection:
        """Build a connection from ``"instance.variable"`` strings.

        Parameters
        ----------
        start, end : str
            Source and destination as ``instance.variable``.

        Returns
        -------
        Connection
        """
        parts = []
        for text in (start, end):
            name, dot, variable = text.partition(".")
            if not (name and dot and variable):
                raise ConfigurationError(
                    [f"a connection end must be 'instance.variable', got {text!r}"]
                )
            parts += [name, variable]
        return cls(*parts)

    def __str__(self) -> str:
        return (
            f"{self.start_component}.{self.start_variable} -> "
            f"{self.end_component}.{self.end_variable}"
        )


@dataclass(frozen=True)
class Experiment:
    """Fixed-step experiment settings.

    Parameters
    ----------
    stop_time_s : float, > start_time_s
        End of the run [s].
    step_size_s : float, > 0
        Macro (communication) step [s]; results are recorded at every macro step.
    start_time_s : float
        Start of the run [s].
    """

    stop_time_s: float
    step_size_s: float
    start_time_s: float = 0.0


@dataclass(frozen=True)
class System:
    """A complete co-simulation system.

    Parameters
    ----------
    name : str
        System name (the SSP ``System`` name).
    components : tuple of Component
        The FMU instances, in declaration order (the tie-break of the step order).
    connections : tuple of Connection
        Output-to-input connections; an input takes at most one connection.
    experiment : Experiment
    """

    name: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]
    experiment: Experiment

    def component(self, name: str) -> Component:
        """Return the component called ``name``.

        Raises
        ------
        ConfigurationError
            If there is no such component.
        """
        for comp in self.components:
            if comp.name == name:
                return comp
        known = ", ".join(c.name for c in self.components)
        raise ConfigurationError([f"unknown component {name!r}; the system has: {known}"])

    def step_ticks(self) -> dict[str, int]:
        """Return each component's own step [ns]; the macro step where it has none.

        The steps must be valid (:meth:`check`).
        """
        macro = to_ticks(self.experiment.step_size_s)
        return {
            c.name: macro if c.step_size_s is None else to_ticks(c.step_size_s)
            for c in self.components
        }

    def problems(self) -> list[str]:
        """Check everything that does not need the FMUs; return the problems.

        Returns
        -------
        list of str
            One message per problem; empty when the system is consistent.
        """
        found: list[str] = []
        names = [c.name for c in self.components]
        if not names:
            found.append("the system has no components")
        for name in sorted({n for n in names if names.count(n) > 1}):
            found.append(f"component name {name!r} is used more than once")
        for name in names:
            if not name or "." in name:
                found.append(f"component name {name!r} must be non-empty and contain no '.'")
        for comp in self.components:
            if not Path(comp.fmu).is_file():
                found.append(f"component {comp.name!r}: FMU file not found: {comp.fmu}")
        found += self._connection_problems(set(names))
        found += self._step_problems()
        return found

    def _connection_problems(self, names: set[str]) -> list[str]:
        found: list[str] = []
        known = ", ".join(c.name for c in self.components)
        seen: dict[tuple[str, str], Connection] = {}
        for con in self.connections:
            for end in (con.start_component, con.end_component):
                if end not in names:
                    found.append(
                        f"connection {con}: unknown component {end!r}; the system has: {known}"
                    )
            key = (con.end_component, con.end_variable)
            if key in seen:
                found.append(f"input {key[0]}.{key[1]} has two connections: {seen[key]} and {con}")
            seen[key] = con
        return found

    def _step_problems(self) -> list[str]:
        exp = self.experiment
        found: list[str] = []
        try:
            macro = to_ticks(exp.step_size_s, "macro step")
            start = to_ticks(exp.start_time_s, "start time")
            stop = to_ticks(exp.stop_time_s, "stop time")
        except ConfigurationError as err:
            return err.problems
        if macro <= 0:
            return [f"macro step must be > 0 s, got {exp.step_size_s} s"]
        if stop <= start:
            found.append(
                f"stop time must be after the start time ({exp.start_time_s} s), "
                f"got {exp.stop_time_s} s"
            )
        elif (stop - start) % macro:
            found.append(
                f"the run from {exp.start_time_s} s to {exp.stop_time_s} s must be a whole "
                f"number of macro steps of {exp.step_size_s} s"
            )
        for comp in self.components:
            if comp.step_size_s is None:
                continue
            what = f"component {comp.name!r}: step"
            try:
                own = to_ticks(comp.step_size_s, what)
            except ConfigurationError as err:
                found += err.problems
                continue
            if own <= 0:
                found.append(f"{what} must be > 0 s, got {comp.step_size_s} s")
            elif macro % own and own % macro:
                found.append(
                    f"{what} {comp.step_size_s} s must divide the macro step "
                    f"{exp.step_size_s} s or be a whole multiple of it"
                )
        return found

    def check(self) -> None:
        """Raise :class:`ConfigurationError` listing every problem, if any."""
        found = self.problems()
        if found:
            raise ConfigurationError(found)


PEDAL, CONTROLLER, PLANT = "pedal", "controller", "plant"
"""Instance names of the study's three FMUs (the prefixes of its recorded columns)."""

STUDY_INSTANCES = {PEDAL: "PedalSource", CONTROLLER: "FuzzyStartController", PLANT: "HmcvtPlant"}
"""Instance name -> model identifier of the study's three FMUs, in step order."""

STUDY_CONNECTIONS = (
    Connection(PEDAL, "pedal", CONTROLLER, "pedal"),
    Connection(PEDAL, "pedal", PLANT, "pedal"),
    Connection(PLANT, "engine_speed", CONTROLLER, "engine_speed"),
    Connection(PLANT, "engine_speed_target", CONTROLLER, "engine_speed_target"),
    Connection(PLANT, "speed_ratio", CONTROLLER, "speed_ratio"),
    Connection(CONTROLLER, "sigma_cmd", PLANT, "sigma_cmd"),
    Connection(PLANT, "c1_slip_speed", CONTROLLER, "c1_slip_speed"),
    Connection(CONTROLLER, "c0_pressure_cmd", PLANT, "c0_pressure_cmd"),
    Connection(CONTROLLER, "c1_pressure_cmd", PLANT, "c1_pressure_cmd"),
)
"""The study's wiring (docs/conventions.md): pedal -> controller and plant, closed loop."""


def hmcvt_system(
    fmus: Mapping[str, Path],
    experiment: Experiment,
    *,
    parameters: Mapping[str, Mapping[str, ParameterValue]],
    step_sizes_s: Mapping[str, float],
    name: str = "hmcvt_start",
) -> System:
    """Wire the pedal, the fuzzy start controller and the plant.

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU file by model identifier (``HmcvtPlant``, ``FuzzyStartController``,
        ``PedalSource``), e.g. the result of ``fmus.build.build_all``.
    experiment : Experiment
        Stop time and macro step.
    parameters : mapping of str to mapping
        Parameter start values by instance name (``pedal``, ``controller``, ``plant``).
    step_sizes_s : mapping of str to float
        Own step of each instance [s]; instances not listed use the macro step.
    name : str
        System name.

    Returns
    -------
    System
    """
    missing = sorted(set(STUDY_INSTANCES.values()) - set(fmus))
    if missing:
        raise ConfigurationError(
            [
                f"no FMU given for {m}; expected keys: {', '.join(STUDY_INSTANCES.values())}"
                for m in missing
            ]
        )
    components = tuple(
        Component(
            name=instance,
            fmu=Path(fmus[model]),
            parameters=dict(parameters.get(instance, {})),
            step_size_s=step_sizes_s.get(instance),
        )
        for instance, model in STUDY_INSTANCES.items()
    )
    return System(name, components, STUDY_CONNECTIONS, experiment)
