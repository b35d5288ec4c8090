"""The paper's start-up study: named scenarios, runs, the paper-vs-simulation table."""

from __future__ import annotations

import difflib
import json
import math
import multiprocessing
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cosim.errors import ConfigurationError, CosimStepError, RunError
from cosim.fmu_check import check_fmus
from cosim.master import ALGORITHMS, simulate
from cosim.metrics import StartMetrics, start_metrics
from cosim.results import ResultsFolder, column_units, replace_atomically
from cosim.system import (
    CONTROLLER,
    PEDAL,
    PLANT,
    STUDY_CONNECTIONS,
    STUDY_INSTANCES,
    Experiment,
    System,
    hmcvt_system,
)
from fmus.build import FMI_VERSIONS

if TYPE_CHECKING:
    from cosim.pool import InstancePool
    from hmcvt_plant.driver import PedalParams

__all__ = [
    "CLOSED_LOOP_PEDAL",
    "CONTROLLER_PERIOD_PARAMETER",
    "EXPORT_PEDAL",
    "JSON_SCHEMA_VERSION",
    "PAPER_PEDALS",
    "PAPER_RESULTS",
    "PEDAL_STEP_TIME_S",
    "STRATEGY_PARAMETER",
    "StudyResult",
    "StudySettings",
    "archive_pedal",
    "check_overrides",
    "check_pedals",
    "closed_loop_reference_columns",
    "comparison_table",
    "default_label",
    "export_study_ssp",
    "find_fmus",
    "json_rows",
    "pedal_profile",
    "profile_tag",
    "read_overrides",
    "run_file_name",
    "run_start",
    "run_study",
    "run_to_stall",
    "scenario_system",
    "simulate_study",
    "strategies",
    "strategy_name",
    "strategy_override",
    "study_report",
    "summary_rows",
    "write_closed_loop_reference",
    "write_overrides",
]

PAPER_PEDALS = (0.25, 0.5, 0.75)
"""Pedal openings of the paper's study [1]."""

PAPER_RESULTS: dict[float, tuple[float, float]] = {
    0.25: (21.0, 115.0),
    0.5: (11.0, 163.0),
    0.75: (7.0, 240.0),
}
"""Paper section 4.2: pedal -> (start time [s], engine speed drop [r/min])."""

EXPORT_PEDAL = 0.5
"""Pedal opening of the study archive that :func:`export_study_ssp` writes by default [1]."""

PEDAL_STEP_TIME_S = 0.0
"""The pedal is applied at the start of the run; the plant starts at the no-load governed
engine speed of that pedal (``initial_pedal``), so that speed is "just before the start"."""

CONTROLLER_PERIOD_PARAMETER = "control_sample_period"
"""FuzzyStartController parameter holding its sample period [s]; the controller's step."""


@dataclass(frozen=True)
class StudySettings:
    """Experiment settings of the study: the only source of its defaults.

    Parameters
    ----------
    stop_time_s : float, > 0
        Length of each run [s].
    step_size_s : float, > 0
        Macro step = the plant's step = the recording interval [s]; it must divide
        the controller's sample period (read from the controller FMU).
    algorithm : {"gauss-seidel", "jacobi"}
        Master algorithm (see :class:`cosim.master.Master`).
    fmi_version : {2, 3} or None
        FMI version of the FMUs that :func:`find_fmus` looks for; None: those of the
        given FMU folder, whichever version, or FMI 2.0 from ``fmus/`` or the user cache.
    """

    stop_time_s: float = 30.0
    step_size_s: float = 0.005
    algorithm: str = "gauss-seidel"
    fmi_version: int | None = None

    def __post_init__(self) -> None:
        problems = []
        for name, label in (("stop_time_s", "stop time"), ("step_size_s", "step")):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                problems.append(f"{label} must be a finite number > 0 s, got {value!r}")
        if self.algorithm not in ALGORITHMS:
            problems.append(
                f"algorithm must be one of {', '.join(ALGORITHMS)}, got {self.algorithm!r}"
            )
        if self.fmi_version is not None and (
            isinstance(self.fmi_version, bool) or self.fmi_version not in FMI_VERSIONS
        ):
            versions = ", ".join(str(v) for v in FMI_VERSIONS)
            problems.append(f"FMI version must be one of {versions}, got {self.fmi_version!r}")
        if problems:
            raise ConfigurationError(problems)

    @classmethod
    def from_options(cls, **options: float | str | None) -> StudySettings:
        """Return settings with the given fields; a None value keeps the default.

        The pattern of FMPy's ``simulate_fmu``: the command line passes every option,
        None where the user gave none, and the defaults come from this class alone.
        """
        return cls(**{k: v for k, v in options.items() if v is not None})


@dataclass(frozen=True)
class StudyResult:
    """One run of the study.

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    recording : numpy.ndarray
        Structured array, ``time`` first, then every output of the three FMUs as
        ``instance.variable`` (SI units).
    metrics : StartMetrics
    label : str
        Name of the run in tables and plots.
    overrides : mapping
        The FMU parameter values it changed, by ``"component.variable"``.
    provenance : mapping
        What made it (:func:`cosim.provenance.provenance`).
    """

    pedal: float
    recording: np.ndarray
    metrics: StartMetrics
    label: str = ""
    overrides: Mapping[str, float | int | bool] = field(default_factory=dict)
    provenance: Mapping[str, object] = field(default_factory=dict)


Overrides = Mapping[str, float | int | bool | str]
"""FMU parameter start values by ``"component.variable"`` (e.g. ``"plant.vehicle_mass"``)."""


def check_overrides(overrides: Overrides | None) -> dict[str, dict[str, float | int | bool]]:
    """Return parameter overrides by study instance, checked as the FMUs check them.

    Parameters
    ----------
    overrides : mapping or None
        ``"component.variable" -> value``: ``component`` one of the study's instances
        (``pedal``, ``controller``, ``plant``), ``variable`` one of its FMU parameters
        (docs/fmus.md), the value a number or bool in the parameter's SI unit, or a string
        to parse (as on the command line, ``--set``).

    Returns
    -------
    dict
        Instance -> parameter -> value.

    Raises
    ------
    ConfigurationError
        Listing every unknown name and refused value with the FMU's own message (each value
        against its declared range, then the library's check of the whole parameter set).
    """
    from fmus.build import adapter_class

    grouped: dict[str, dict[str, float | int | bool | str]] = {}
    problems = []
    for key, value in dict(overrides or {}).items():
        instance, dot, name = str(key).partition(".")
        if not (dot and name) or instance not in STUDY_INSTANCES:
            problems.append(
                f"{key!r}: a parameter is named component.variable with component one of "
                f"{', '.join(STUDY_INSTANCES)}"
            )
            continue
        grouped.setdefault(instance, {})[name] = value
    checked: dict[str, dict[str, float | int | bool]] = {}
    for instance, values in grouped.items():
        slave = adapter_class(STUDY_INSTANCES[instance])(instance_name=instance)
        ports = {p.name: p for p in slave.variables if p.causality == "parameter"}
        parsed = {}
        for name, value in values.items():
            port = ports.get(name)
            if port is None:
                close = difflib.get_close_matches(name, ports, n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else " (docs/fmus.md)"
                problems.append(f"{instance}.{name}: {instance} has no parameter {name!r}{hint}")
                continue
            try:
                value = port.parse(value) if isinstance(value, str) else value
            except ValueError as err:
                problems.append(f"{instance}.{err}")
                continue
            if port.kind is int and not isinstance(value, bool) and value == int(value):
                value = int(value)
            parsed[name] = value
        problems += [f"{instance}: {p}" for p in slave.parameter_problems(parsed)]
        checked[instance] = parsed
    if problems:
        raise ConfigurationError(problems)
    return checked


def read_overrides(path: str | Path) -> dict[str, str]:
    """Read a parameter file and check it as :func:`check_overrides` does.

    One ``component.variable=value`` per line (SI units, the names of ``--set``); blank
    lines are skipped and ``#`` starts a comment. :func:`write_overrides` writes this
    format (``hmcvt identify --out DIR`` writes ``identified_model.txt``); the command
    line reads it with ``--set-file FILE``.

    Parameters
    ----------
    path : path
        The parameter file (UTF-8 text).

    Returns
    -------
    dict of str to str
        ``"component.variable" -> value text``, in file order; pass it as ``overrides``.

    Raises
    ------
    ConfigurationError
        Naming the file, and the line where the syntax is wrong or a name repeats, then
        every value :func:`check_overrides` refuses; also for a missing, unreadable or
        empty file.
    """
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        reason = "no such file" if isinstance(err, FileNotFoundError) else str(err)
        raise ConfigurationError([f"parameter file {source}: cannot be read ({reason})"]) from err
    found: dict[str, str] = {}
    where: dict[str, int] = {}
    problems = []
    for number, line in enumerate(lines, start=1):
        text = line.partition("#")[0].strip()
        if not text:
            continue
        key, eq, value = (part.strip() for part in text.partition("="))
        if not (eq and key and value):
            problems.append(
                f"{source}, line {number}: expected component.variable=value, got {text!r}"
            )
        elif key in found:
            problems.append(f"{source}, line {number}: {key} is already set on line {where[key]}")
        else:
            found[key], where[key] = value, number
    if not found and not problems:
        problems.append(f"{source}: no component.variable=value line")
    if problems:
        raise ConfigurationError(problems)
    try:
        check_overrides(found)
    except ConfigurationError as err:
        raise ConfigurationError([f"{source}: {p}" for p in err.problems]) from err
    return found


def write_overrides(
    path: str | Path, overrides: Mapping[str, float | int | bool], comments: Sequence[str] = ()
) -> Path:
    """Write a parameter file that :func:`read_overrides` reads.

    Parameters
    ----------
    path : path
        The file to write.
    overrides : mapping
        ``"component.variable" -> value`` (SI); floats are written with ``repr``, so they
        are read back exactly.
    comments : sequence of str
        Lines written first, each after ``# ``.

    Returns
    -------
    Path
    """
    lines = [f"# {c}" for c in comments]
    lines += [f"{key}={value!r}" for key, value in overrides.items()]
    out = Path(path)
    text = "\n".join(lines) + "\n"
    replace_atomically(out, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return out


STRATEGY_PARAMETER = "controller.control_strategy"
"""The controller FMU parameter that selects the strategy (``fuzzy_ctrl.ControlStrategy``)."""


def strategies() -> tuple[str, ...]:
    """Return the controller's strategy names: ``("fuzzy", "ramp", "pi")``."""
    from fuzzy_ctrl import ControlStrategy

    return tuple(m.name.lower() for m in ControlStrategy)


def strategy_override(name: str) -> dict[str, int]:
    """Return the override that selects a strategy by name, ``{STRATEGY_PARAMETER: code}``.

    Raises
    ------
    ConfigurationError
        For an unknown name (the known ones are named).
    """
    from fuzzy_ctrl import ControlStrategy

    if name not in strategies():
        raise ConfigurationError(
            [f"strategy must be one of {', '.join(strategies())}, got {name!r}"]
        )
    return {STRATEGY_PARAMETER: int(ControlStrategy[name.upper()])}


def strategy_name(overrides: Mapping[str, Mapping[str, object]]) -> str:
    """Return the strategy name that checked overrides select (the default if none)."""
    from fuzzy_ctrl import ControlStrategy, default_controller_params

    instance, _, name = STRATEGY_PARAMETER.partition(".")
    code = overrides.get(instance, {}).get(name, default_controller_params().control.strategy)
    return ControlStrategy(int(code)).name.lower()


def archive_pedal(system: System) -> tuple[float, float] | None:
    """Return (pedal opening [1], step time [s]) if ``system`` is the study's, else None.

    The study's system has the instances of :data:`STUDY_INSTANCES` with those FMUs and
    the pedal source's step profile (as :func:`scenario_system` and ``hmcvt export-ssp``
    write it).
    """
    from fmpy import read_model_description

    from hmcvt_plant.driver import STEP, default_pedal_params

    models = {}
    for comp in system.components:
        models[comp.name] = read_model_description(str(comp.fmu)).coSimulation.modelIdentifier
    if models != STUDY_INSTANCES:
        return None
    values, default = system.component(PEDAL).parameters, default_pedal_params()
    if values.get("profile", default.profile) != STEP:
        return None
    opening = values.get("step_opening", default.step_opening)
    return float(opening), float(values.get("step_time", default.step_time))


def find_fmus(fmu_dir: str | Path | None = None, fmi: int | None = None) -> dict[str, Path]:
    """Return the study's FMU files by model identifier.

    Parameters
    ----------
    fmu_dir : path or None
        Folder written by ``hmcvt build-fmus --out DIR``: ``HmcvtPlant.fmu``,
        ``FuzzyStartController.fmu`` and ``PedalSource.fmu`` of FMI 2.0 in it, of FMI 3.0
        in its ``fmi3/`` (:func:`fmus.build.version_folder`), or in it if its ``fmi3/``
        holds none (e.g. ``fmus/fmi3`` itself). None: that folder of ``fmus/`` in the
        working directory if it holds FMUs of version `fmi` only (then all three), else
        the user cache (:func:`fmus.cache.cached_fmus`), built once on first use.
    fmi : {2, 3} or None
        FMI version. None: FMI 2.0 when searching; any version (even mixed) in `fmu_dir`.

    Raises
    ------
    ConfigurationError
        Naming every missing file and how to build it, an FMU of another FMI version, or
        one that is not safe to load (:func:`cosim.fmu_check.check_fmus`).
    """
    from fmus.build import version_folder

    models = STUDY_INSTANCES.values()
    if fmu_dir is None:
        wanted = 2 if fmi is None else fmi
        local = [version_folder("fmus", wanted) / f"{m}.fmu" for m in models]
        present = [p for p in local if p.is_file()]
        if not present or {_fmi_version(p) for p in present} != {wanted}:
            from fmus.cache import cached_fmus

            return check_fmus(cached_fmus(fmi=wanted))
        fmu_dir = Path("fmus")
        fmi = wanted
    root = folder = Path(fmu_dir)
    if fmi is not None:
        nested = version_folder(root, fmi)
        if any((nested / f"{m}.fmu").is_file() for m in models) or not any(
            (root / f"{m}.fmu").is_file() for m in models
        ):
            folder = nested
    found = {m: folder / f"{m}.fmu" for m in models}
    missing = [str(p) for p in found.values() if not p.is_file()]
    option = "" if fmi in (None, 2) else f" --fmi {fmi}"
    if missing:
        raise ConfigurationError(
            [f"FMU not found: {p}" for p in missing]
            + [f"build them with `hmcvt build-fmus{option} --out {root}`"]
        )
    check_fmus(found)
    if fmi is not None:
        other = [
            f"{p} is not an FMI {fmi}.0 FMU (FMI {v}.0)"
            for p in found.values()
            if (v := _fmi_version(p)) != fmi
        ]
        if other:
            raise ConfigurationError(
                [*other, f"build FMI {fmi}.0 FMUs with `hmcvt build-fmus{option} --out DIR`"]
            )
    return found


def _fmi_version(fmu: Path) -> int | None:
    """Return the FMI major version of an FMU file (None if it is not readable as one)."""
    from fmpy import read_model_description

    try:
        return int(read_model_description(str(fmu)).fmiVersion.split(".")[0])
    except Exception:  # not an FMU: reported by the master with the reason
        return None


def _check_pedal(pedal: object) -> float:
    if (
        isinstance(pedal, bool)
        or not isinstance(pedal, int | float)
        or not math.isfinite(pedal)
        or not 0.0 <= pedal <= 1.0
    ):
        raise ConfigurationError([f"pedal opening must be within [0, 1], got {pedal!r}"])
    return float(pedal)


def check_pedals(pedals: Sequence[float]) -> tuple[float, ...]:
    """Return the pedal openings as floats; the study's one check of them.

    Raises
    ------
    ConfigurationError
        If there is none or one is not a number within [0, 1].
    """
    if isinstance(pedals, str) or not isinstance(pedals, Sequence) or not pedals:
        raise ConfigurationError([f"give at least one pedal opening, got {pedals!r}"])
    return tuple(_check_pedal(p) for p in pedals)


def _changed(flat: Mapping[str, object], default: Mapping[str, object]) -> dict[str, object]:
    return {k: v for k, v in flat.items() if v != default[k]}


def _controller_period_s(controller_fmu: Path) -> float:
    from fmpy import read_model_description

    md = read_model_description(str(controller_fmu))
    for var in md.modelVariables:
        if var.name == CONTROLLER_PERIOD_PARAMETER:
            return float(var.start)
    raise ConfigurationError(
        [f"{controller_fmu} has no parameter {CONTROLLER_PERIOD_PARAMETER!r} (sample period)"]
    )


def _study_step(pedal: float) -> PedalParams:
    """Return the study's pedal: a step from 0 to `pedal` at :data:`PEDAL_STEP_TIME_S`."""
    from hmcvt_plant.driver import STEP, default_pedal_params

    return replace(
        default_pedal_params(),
        profile=STEP,
        initial_opening=0.0,
        step_opening=pedal,
        step_time=PEDAL_STEP_TIME_S,
    )


def _pedal_profile(
    base: PedalParams, changes: Mapping[str, object]
) -> tuple[str, dict[str, float | int | list[float]]]:
    """Return the name and the parameters of the profile `base` changed by flat `changes`."""
    from hmcvt_plant.driver import (
        PROFILE_NAMES,
        pedal_params_from_flat,
        pedal_params_to_flat,
        profile_parameters,
    )

    flat = pedal_params_to_flat(base)
    params = pedal_params_from_flat(flat | {k: v for k, v in changes.items() if k in flat})
    return PROFILE_NAMES[params.profile], profile_parameters(params)


def pedal_profile(system: System) -> tuple[str, dict[str, float | int | list[float]]]:
    """Return the name and the parameters of the pedal profile a study system plays.

    The name is one of ``hmcvt_plant.driver.PROFILE_NAMES`` (``step``, ``ramp``, ``pwl``,
    ``tipin``), the parameters those it uses (``hmcvt_plant.driver.profile_parameters``):
    the PedalSource defaults changed by the ``pedal`` component's start values.
    """
    from hmcvt_plant.driver import default_pedal_params

    return _pedal_profile(default_pedal_params(), system.component(PEDAL).parameters)


def profile_tag(pedal: float, profile: str, parameters: Mapping[str, object]) -> str:
    """Return how a run's pedal profile is named in tables and file names.

    "" for the study's step from 0 to `pedal` at t = 0 (or an unknown profile, "");
    otherwise the profile's name (``hmcvt_plant.driver.PROFILE_NAMES``) and the openings
    it passes through [%] joined by "to": ``ramp0to60`` for a ramp from 0 to 0.6,
    ``tipin0to80to50``, ``step0to60`` for a step of another opening or time than the
    study's.

    Parameters
    ----------
    pedal : float
        The run's pedal opening (``--pedal``) [1].
    profile : str
        The profile's name (:class:`cosim.metrics.StartMetrics` ``pedal_profile``).
    parameters : mapping
        Its parameters (``hmcvt_plant.driver.profile_parameters``).
    """
    from hmcvt_plant.driver import PROFILE_NAMES, STEP, profile_parameters

    if not profile or (
        profile == PROFILE_NAMES[STEP]
        and dict(parameters) == profile_parameters(_study_step(pedal))
    ):
        return ""
    openings = [v for k, v in parameters.items() if k.endswith("opening")]
    flat = [x for v in openings for x in (v if isinstance(v, list) else [v])]
    return profile + "to".join(f"{100 * x:.10g}" for x in flat)


def scenario_system(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings | None = None,
    *,
    overrides: Overrides | None = None,
) -> System:
    """Return the study's system for one pedal opening.

    The pedal steps to ``pedal`` at :data:`PEDAL_STEP_TIME_S`; the plant starts at the
    no-load governed speed of that pedal; the controller steps at its sample period,
    the plant and the pedal at the macro step.

    Parameters
    ----------
    fmus : mapping of str to Path
        FMU by model identifier (:func:`find_fmus` or ``fmus.build.build_all``).
    pedal : float within [0, 1]
        Pedal opening.
    settings : StudySettings or None
        Default: ``StudySettings()``.
    overrides : mapping or None
        FMU parameter values by ``"component.variable"`` (:func:`check_overrides`); they
        are set after the scenario's own values, so they win.

    Returns
    -------
    System
    """
    return _scenario_system(
        fmus, _check_pedal(pedal), settings or StudySettings(), check_overrides(overrides)
    )


def _scenario_system(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
) -> System:
    from hmcvt_plant.driver import default_pedal_params, pedal_params_to_flat
    from hmcvt_plant.params import InitialParams, default_params, params_to_flat

    pedal_default = default_pedal_params()
    pedal_params = _study_step(pedal)
    plant_default = default_params()
    plant_params = replace(plant_default, initial=InitialParams(pedal=pedal))
    parameters = {
        PEDAL: _changed(pedal_params_to_flat(pedal_params), pedal_params_to_flat(pedal_default)),
        PLANT: _changed(params_to_flat(plant_params), params_to_flat(plant_default)),
    }
    for instance, values in overrides.items():
        parameters[instance] = {**parameters.get(instance, {}), **values}
    period = overrides.get(CONTROLLER, {}).get(CONTROLLER_PERIOD_PARAMETER)
    controller_fmu = Path(fmus.get("FuzzyStartController", ""))
    if period is None and controller_fmu.is_file():
        period = _controller_period_s(controller_fmu)
    return hmcvt_system(
        fmus,
        Experiment(stop_time_s=settings.stop_time_s, step_size_s=settings.step_size_s),
        parameters=parameters,
        step_sizes_s={} if period is None else {CONTROLLER: period},
        name=f"hmcvt_start_pedal{round(100 * pedal)}",
    )


def run_start(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings | None = None,
    *,
    overrides: Overrides | None = None,
    label: str | None = None,
    pool: InstancePool | None = None,
) -> StudyResult:
    """Simulate one start and compute its metrics.

    Every output of the three FMUs is recorded.

    Parameters
    ----------
    fmus : mapping of str to Path
    pedal : float within [0, 1]
    settings : StudySettings or None
    overrides : mapping or None
        FMU parameter values by ``"component.variable"``, e.g.
        ``{"plant.vehicle_drawbar_force": 29150.0}`` (:func:`check_overrides`).
    label : str or None
        Name of the run in tables and plots; None: made from the pedal and the overrides.
    pool : InstancePool or None
        Run on the instances kept loaded by this pool (:class:`cosim.pool.InstancePool`,
        bit-identical results); None: load the FMUs for this run and free them after.

    Returns
    -------
    StudyResult
    """
    checked = check_overrides(overrides)
    settings = settings or StudySettings()
    return _run_start(fmus, _check_pedal(pedal), settings, checked, label, pool)


def _run_start(
    fmus: Mapping[str, Path],
    pedal: float,
    settings: StudySettings,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
    label: str | None,
    pool: InstancePool | None = None,
) -> StudyResult:
    from cosim.provenance import provenance

    system = _scenario_system(fmus, pedal, settings, overrides)
    run = simulate if pool is None else pool.simulate
    recording, stall = run_to_stall(run, system, settings.algorithm)
    flat = {f"{i}.{n}": v for i, values in overrides.items() for n, v in values.items()}
    profile, parameters = pedal_profile(system)
    metrics = start_metrics(
        recording,
        pedal,
        PEDAL_STEP_TIME_S,
        strategy_name(overrides),
        stall,
        pedal_profile=profile,
        pedal_profile_parameters=parameters,
    )
    return StudyResult(
        pedal,
        recording,
        metrics,
        label if label is not None else default_label(pedal, flat),
        flat,
        provenance(system),
    )


_STALL = "engine stalled"
"""What the plant FMU logs when its engine falls below the stall speed (hmcvt_plant.model)."""


def run_to_stall(
    run: Callable[..., np.ndarray], system: System, algorithm: str
) -> tuple[np.ndarray, float]:
    """Run the study's system; a stall of the plant's engine is an outcome, not an error.

    Parameters
    ----------
    run : callable
        :func:`cosim.master.simulate` or :meth:`cosim.pool.InstancePool.simulate`.
    system : System
    algorithm : str

    Returns
    -------
    recording : numpy.ndarray
        To the stop time, or after a stall to the last macro step before it.
    stall_time_s : float
        The instant of the step in which the engine stalled [s]; nan without a stall.

    Raises
    ------
    CosimStepError
        For every other failure of an FMU call.
    """
    try:
        return run(system, algorithm=algorithm), math.nan
    except CosimStepError as err:
        stalled = err.instance == PLANT and any(_STALL in line for line in err.log)
        if not stalled or err.recording is None:
            raise
        return err.recording, err.time_s


def default_label(pedal: float, overrides: Mapping[str, object]) -> str:
    """Return ``"pedal 60 %"`` followed by the overrides (``", plant.vehicle_mass=7200"``)."""
    changes = "".join(
        f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in overrides.items()
    )
    return f"pedal {100 * pedal:g} %{changes}"


def run_study(
    fmus: Mapping[str, Path],
    pedals: Sequence[float] = PAPER_PEDALS,
    settings: StudySettings | None = None,
    *,
    workers: int = 1,
    overrides: Overrides | None = None,
) -> list[StudyResult]:
    """Run :func:`run_start` for each pedal opening.

    By default the runs go one after the other in the calling process, so a plain
    script or a notebook can call this without an ``if __name__ == "__main__":`` guard.
    With ``workers`` > 1 they are spread over that many spawned worker processes; that
    script then needs the guard. It pays off only when the runs outweigh the start-up
    of a worker: BENCHMARKS.md, "Starts in process and on workers", gives the walls of 3
    and 12 runs both ways and the CPU they were measured on (``bench/bench_master.py``).

    Parameters
    ----------
    fmus : mapping of str to Path
    pedals : sequence of float within [0, 1]
        All are checked before any run starts.
    settings : StudySettings or None
    workers : int, >= 1
        Number of processes; 1 runs in this process.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).

    Returns
    -------
    list of StudyResult
        In the order of ``pedals``.
    """
    checked = check_pedals(pedals)
    return _run_study(
        fmus, checked, settings or StudySettings(), workers, check_overrides(overrides)
    )


def _run_study(
    fmus: Mapping[str, Path],
    pedals: tuple[float, ...],
    settings: StudySettings,
    workers: int,
    overrides: Mapping[str, Mapping[str, float | int | bool]],
) -> list[StudyResult]:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError([f"workers must be an integer >= 1, got {workers!r}"])
    if workers == 1 or len(pedals) == 1:
        return [_run_start(fmus, p, settings, overrides, None) for p in pedals]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(workers, len(pedals)), mp_context=context) as pool:
        futures = [
            pool.submit(_run_start, dict(fmus), p, settings, overrides, None) for p in pedals
        ]
        results = []
        for pedal, future in zip(pedals, futures, strict=True):
            try:
                results.append(future.result())
            except BrokenProcessPool as err:
                raise RunError(
                    f"the worker process of pedal {pedal} died (an FMU crashed the process); "
                    "run it alone with cosim.study.run_start to see the FMU's log"
                ) from err
    return results


def summary_rows(metrics: Sequence[StartMetrics]) -> list[dict[str, float | bool | None]]:
    """Return one JSON-ready dict per run, in display units, with the paper's values.

    The keys of :meth:`StartMetrics.display` plus ``paper_start_time_s`` and
    ``paper_engine_speed_drop_rpm`` (None where the paper has no value).
    """
    rows = []
    for m in metrics:
        paper = (None, None)
        if not profile_tag(m.pedal, m.pedal_profile, m.pedal_profile_parameters):
            paper = PAPER_RESULTS.get(round(m.pedal, 6), paper)  # the paper's starts: steps
        rows.append(
            m.display() | {"paper_start_time_s": paper[0], "paper_engine_speed_drop_rpm": paper[1]}
        )
    return rows


JSON_SCHEMA_VERSION = 1
"""Version of the rows of ``hmcvt simulate --json`` and ``metrics.json`` (their keys:
docs/cosim.md); raised when a key changes its meaning or is removed."""


def json_rows(
    metrics: Sequence[StartMetrics], provenances: Sequence[Mapping[str, object]]
) -> list[dict[str, object]]:
    """Return the rows of ``hmcvt simulate --json`` and ``metrics.json``, one per run.

    ``schema_version`` (:data:`JSON_SCHEMA_VERSION`), the keys of :func:`summary_rows` and
    ``provenance`` (the run's :func:`cosim.provenance.provenance`).
    """
    return [
        {"schema_version": JSON_SCHEMA_VERSION, **row, "provenance": dict(made)}
        for row, made in zip(summary_rows(metrics), provenances, strict=True)
    ]


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


_INCOMPLETE = "n/c"  # the start is not complete: no start time, no comparison with the paper


def _err(row: dict, sim: str, paper: str) -> str:
    if not row["start_complete"]:
        return _INCOMPLETE
    if row[sim] is None or row[paper] is None:
        return "-"
    return f"{100.0 * (row[sim] - row[paper]) / row[paper]:+.1f}%"


def _pedal_cell(row: Mapping[str, object]) -> str:
    tag = profile_tag(row["pedal"], row["pedal_profile"], row["pedal_profile_parameters"])
    return f"{100 * row['pedal']:g}" + (f" {tag}" if tag else "")


# (header, unit, width, cell from a summary row)
_COLUMNS = (
    ("pedal", "[%]", 5, _pedal_cell),
    ("start", "paper [s]", 9, lambda r: _fmt(r["paper_start_time_s"], ".1f")),
    ("start", "sim [s]", 8, lambda r: _start_cell(r)),
    ("start", "error", 7, lambda r: _err(r, "start_time_s", "paper_start_time_s")),
    ("drop", "paper [r/min]", 13, lambda r: _fmt(r["paper_engine_speed_drop_rpm"], ".0f")),
    ("drop", "sim [r/min]", 11, lambda r: _fmt(r["engine_speed_drop_rpm"], ".1f")),
    ("drop", "error", 7, lambda r: _err(r, "engine_speed_drop_rpm", "paper_engine_speed_drop_rpm")),
    ("peak jerk", "[m/s^3]", 9, lambda r: _fmt(r["max_jerk_mps3"], ".2f")),
    ("peak dp", "[MPa]", 7, lambda r: _fmt(r["max_pressure_difference_mpa"], ".2f")),
    ("HM0 end", "[s]", 7, lambda r: _fmt(r["hm0_end_time_s"], ".2f")),
    ("min engine", "[r/min]", 10, lambda r: _fmt(r["min_engine_speed_rpm"], ".0f")),
    ("E range", "[-5..5]", 12, lambda r: _span(r["deviation_min"], r["deviation_max"])),
    ("rules", "fired", 5, lambda r: str(len(r["rules_fired"]))),
)


def _start_cell(row: dict) -> str:
    if row["stalled"]:
        return _STALLED
    return _fmt(row["start_time_s"], ".2f") if row["start_complete"] else _INCOMPLETE


_STALLED = "stall"  # the engine stalled: the run ended there, the metrics are up to the stall


def _span(low: float | None, high: float | None) -> str:
    return "-" if low is None or high is None else f"{low:+.2f}..{high:+.2f}"


def comparison_table(metrics: Sequence[StartMetrics]) -> str:
    """Return the paper-vs-simulation table as aligned text.

    Columns: pedal [%] (with the :func:`profile_tag` of a profile other than the study's
    step, ``50 ramp0to60``: the paper's values are for its steps only); start time paper /
    simulation / error [s]; engine speed drop paper / simulation / error [r/min]; peak jerk
    [m/s^3]; peak dp [MPa]; time to the HM0 end (c0 release) [s]; minimum engine speed
    [r/min]; the range of the controller's deviation E; the number of Table 1 rules fired.
    A start that did not complete shows ``n/c``, one whose engine stalled ``stall`` and a
    line with the stall time.
    """
    rows = summary_rows(metrics)
    cells = [[cell(row) for *_, cell in _COLUMNS] for row in rows]
    widths = [max([w, *(len(c[k]) for c in cells)]) for k, (_, _, w, _) in enumerate(_COLUMNS)]
    lines = [
        "  ".join(h.rjust(w) for (h, *_), w in zip(_COLUMNS, widths, strict=True)),
        "  ".join(u.rjust(w) for (_, u, *_), w in zip(_COLUMNS, widths, strict=True)),
        *("  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in cells),
    ]
    if not all(r["start_complete"] or r["stalled"] for r in rows):
        lines.append(f"{_INCOMPLETE}: start not complete within the run (no start time to compare)")
    for row in rows:
        if row["stalled"]:
            lines.append(
                f"{_STALLED}: at pedal {100 * row['pedal']:g} % the engine stalled at "
                f"{row['stall_time_s']:.2f} s; the run ended there, its metrics are up to the stall"
            )
    return "\n".join(lines)


CLOSED_LOOP_PEDAL = 0.5
"""Pedal opening of the closed-loop reference result [1]."""


def closed_loop_reference_columns() -> list[str]:
    """Return the columns of the closed-loop reference: ``time`` and every connected output."""
    return [
        "time",
        *dict.fromkeys(f"{c.start_component}.{c.start_variable}" for c in STUDY_CONNECTIONS),
    ]


def write_closed_loop_reference(fmus: Mapping[str, Path], folder: str | Path) -> Path:
    """Write the closed-loop reference result: the 50 % start, every connected signal.

    ``<folder>/HmcvtStart_out.csv`` (FMPy CSV, SI units, every macro step of 5 ms over the
    study's 30 s): what a host that wires the three FMUs as the study does
    (docs/fmus.md, "Use the FMUs in your tool") must reproduce.

    Returns
    -------
    Path
        The CSV file.
    """
    from cosim.recorder import write_csv

    result = _run_start(fmus, CLOSED_LOOP_PEDAL, StudySettings(), {}, None)
    path = Path(folder) / "HmcvtStart_out.csv"
    write_csv(path, result.recording[closed_loop_reference_columns()])
    return path


def run_file_name(pedal: float, tag: str = "") -> str:
    """Return the CSV name of a run: ``start_pedal25.csv``, ``start_pedal33.1.csv``, ...

    A run whose pedal profile is not the study's step has its :func:`profile_tag` after
    the pedal: ``start_pedal50_ramp0to60.csv``.
    """
    return f"start_pedal{100 * pedal:.10g}{f'_{tag}' if tag else ''}.csv"


def simulate_study(
    pedals: Sequence[float] = PAPER_PEDALS,
    *,
    out_dir: str | Path = "results",
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    plots: bool = True,
    overrides: Overrides | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[StudyResult]:
    """Run the study and write its results.

    Writes into ``out_dir`` (a :class:`cosim.results.ResultsFolder`: each run's files
    replace the last run's as one set, once all are written): per pedal
    :func:`run_file_name` (FMPy CSV, every output in SI units; a pedal profile other than
    the study's step named by its :func:`profile_tag`) with its ``.units.json`` sidecar,
    ``metrics.json`` (:func:`json_rows`), ``provenance.json`` (their ``provenance``), and
    with ``plots`` the figures of :func:`cosim.plots.study_figures` as ``<stem>.png``.

    Parameters
    ----------
    pedals : sequence of float within [0, 1]
        Pedal openings, each once.
    out_dir : path
        Results folder (created with its parents).
    fmu_dir : path or None
        Folder holding the three FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
    plots : bool
        Also write the figures.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).
    progress : callable or None
        Called with one line after each start, e.g. ``"[2/3] pedal 50 %: 0.72 s"``.

    Returns
    -------
    list of StudyResult
    """
    checked, changes = check_pedals(pedals), check_overrides(overrides)
    profiles = [_pedal_profile(_study_step(p), changes.get(PEDAL, {})) for p in checked]
    names = [run_file_name(p, profile_tag(p, *f)) for p, f in zip(checked, profiles, strict=True)]
    doubles = sorted({n for n in names if names.count(n) > 1})
    if doubles:
        raise ConfigurationError([f"each pedal opening once: {', '.join(doubles)} twice"])
    settings = settings or StudySettings()
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    folder = ResultsFolder(out_dir)
    results = []
    for k, pedal in enumerate(checked, 1):
        began = time.perf_counter()
        results.append(_run_start(fmus, pedal, settings, changes, None))
        if progress is not None:
            took = time.perf_counter() - began
            progress(f"[{k}/{len(checked)}] {results[-1].label}: {took:.2f} s")
    instances = {instance: fmus[model] for instance, model in STUDY_INSTANCES.items()}
    units = column_units(instances, results[0].recording.dtype.names[1:])
    for name, res in zip(names, results, strict=True):
        folder.write_csv(name, res.recording, units)
    rows = json_rows([r.metrics for r in results], [r.provenance for r in results])
    folder.write_json("metrics.json", rows)
    folder.write_json("provenance.json", results[0].provenance)
    if plots:
        from cosim.plots import study_figures

        for stem, figure in study_figures(results).items():
            folder.save_figure(f"{stem}.png", figure)
    folder.commit()
    return results


def study_report(
    pedals: Sequence[float] | None = None,
    *,
    out_dir: str | Path = "results",
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    plots: bool = True,
    as_json: bool = False,
    overrides: Overrides | None = None,
    progress: Callable[[str], None] | None = None,
) -> str:
    """Run the study and return the ``hmcvt simulate`` report.

    Parameters
    ----------
    pedals : sequence of float within [0, 1] or None
        Pedal openings; None: the paper's 0.25, 0.5, 0.75.
    out_dir, fmu_dir : path
        See :func:`simulate_study`.
    settings : StudySettings or None
        Run length, macro step and algorithm.
    plots : bool
        Also write the figures.
    as_json : bool
        Return a JSON list (one object per pedal, :func:`json_rows`) instead of the
        paper-vs-simulation table.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).
    progress : callable or None
        See :func:`simulate_study`.

    Returns
    -------
    str
    """
    results = simulate_study(
        PAPER_PEDALS if pedals is None else pedals,
        out_dir=out_dir,
        fmu_dir=fmu_dir,
        settings=settings,
        plots=plots,
        overrides=overrides,
        progress=progress,
    )
    metrics = [r.metrics for r in results]
    if as_json:
        return json.dumps(json_rows(metrics, [r.provenance for r in results]), indent=2)
    written = "time series, metrics.json and figures" if plots else "time series and metrics.json"
    return f"{comparison_table(metrics)}\n({written} in {out_dir})"


def export_study_ssp(
    out_path: str | Path,
    *,
    pedal: float = EXPORT_PEDAL,
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    overrides: Overrides | None = None,
) -> Path:
    """Write the study's system for one pedal opening as an ``.ssp`` archive.

    Parameters
    ----------
    out_path : path
        The ``.ssp`` file.
    pedal : float within [0, 1]
    fmu_dir : path or None
        Folder holding the three FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
        Run length and macro step written to the DefaultExperiment.
    overrides : mapping or None
        FMU parameter values (see :func:`run_start`), written to the archive.

    Returns
    -------
    Path
    """
    from cosim.ssp import write_ssp

    pedal, changes = _check_pedal(pedal), check_overrides(overrides)
    settings = settings or StudySettings()
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    system = _scenario_system(fmus, pedal, settings, changes)
    return write_ssp(system, out_path)
