"""The paper's start-up study: named scenarios, runs, the paper-vs-simulation table."""

from __future__ import annotations

import difflib
import json
import math
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cosim.errors import ConfigurationError, CosimError
from cosim.master import ALGORITHMS, simulate
from cosim.metrics import StartMetrics, start_metrics
from cosim.recorder import write_csv
from cosim.system import (
    CONTROLLER,
    PEDAL,
    PLANT,
    STUDY_INSTANCES,
    Experiment,
    System,
    hmcvt_system,
)

if TYPE_CHECKING:
    from cosim.pool import InstancePool

__all__ = [
    "CONTROLLER_PERIOD_PARAMETER",
    "EXPORT_PEDAL",
    "PAPER_PEDALS",
    "PAPER_RESULTS",
    "PEDAL_STEP_TIME_S",
    "StudyResult",
    "StudySettings",
    "check_overrides",
    "check_pedals",
    "comparison_table",
    "default_label",
    "export_study_ssp",
    "find_fmus",
    "run_start",
    "run_study",
    "scenario_system",
    "simulate_study",
    "study_report",
    "summary_rows",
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
    """

    stop_time_s: float = 30.0
    step_size_s: float = 0.005
    algorithm: str = "gauss-seidel"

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
    """

    pedal: float
    recording: np.ndarray
    metrics: StartMetrics
    label: str = ""
    overrides: Mapping[str, float | int | bool] = field(default_factory=dict)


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


def find_fmus(fmu_dir: str | Path | None = None) -> dict[str, Path]:
    """Return the study's FMU files by model identifier.

    Parameters
    ----------
    fmu_dir : path or None
        Folder holding ``HmcvtPlant.fmu``, ``FuzzyStartController.fmu`` and
        ``PedalSource.fmu``. None: ``fmus/`` in the working directory if it holds any of
        them (then all three), else the user cache (:func:`fmus.cache.cached_fmus`),
        built once on first use.

    Raises
    ------
    ConfigurationError
        Naming every missing file and how to build it.
    """
    if fmu_dir is None:
        local = {m: Path("fmus") / f"{m}.fmu" for m in STUDY_INSTANCES.values()}
        if not any(p.is_file() for p in local.values()):
            from fmus.cache import cached_fmus

            return cached_fmus()
        fmu_dir = Path("fmus")
    fmu_dir = Path(fmu_dir)
    found = {m: fmu_dir / f"{m}.fmu" for m in STUDY_INSTANCES.values()}
    missing = [str(p) for p in found.values() if not p.is_file()]
    if missing:
        raise ConfigurationError(
            [f"FMU not found: {p}" for p in missing]
            + [f"build them with `hmcvt build-fmus --out {fmu_dir}`"]
        )
    return found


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
    from hmcvt_plant.driver import STEP, default_pedal_params, pedal_params_to_flat
    from hmcvt_plant.params import InitialParams, default_params, params_to_flat

    pedal_default = default_pedal_params()
    pedal_params = replace(
        pedal_default,
        profile=STEP,
        initial_opening=0.0,
        step_opening=pedal,
        step_time=PEDAL_STEP_TIME_S,
    )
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
    system = _scenario_system(fmus, pedal, settings, overrides)
    run = simulate if pool is None else pool.simulate
    recording = run(system, algorithm=settings.algorithm)
    flat = {f"{i}.{n}": v for i, values in overrides.items() for n, v in values.items()}
    return StudyResult(
        pedal,
        recording,
        start_metrics(recording, pedal, PEDAL_STEP_TIME_S),
        label if label is not None else default_label(pedal, flat),
        flat,
    )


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
    of a worker (about 1 s). Measured on 2 CPUs (``bench/bench_master.py``): the paper's
    three 30 s runs take 2.1 s in process and 1.8 s on two workers, twelve runs 8.2 s
    and 4.4 s.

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
                raise CosimError(
                    f"the worker process of pedal {pedal} died (an FMU crashed the process); "
                    "run it alone with cosim.study.run_start to see the FMU's log"
                ) from err
    return results


def summary_rows(metrics: Sequence[StartMetrics]) -> list[dict[str, float | None]]:
    """Return one JSON-ready dict per run, in display units, with the paper's values.

    Keys: ``pedal``, ``start_time_s``, ``engine_speed_drop_rpm``, ``max_jerk_mps3``,
    ``engine_speed_before_rpm``, ``min_engine_speed_rpm``,
    ``max_pressure_difference_mpa``, ``sigma_full_time_s``, ``hm0_end_time_s``,
    ``paper_start_time_s``, ``paper_engine_speed_drop_rpm``. NaN becomes None.
    """
    from hmcvt_plant.units import pa_to_mpa, rad_s_to_rpm

    rows = []
    for m in metrics:
        paper = PAPER_RESULTS.get(round(m.pedal, 6), (math.nan, math.nan))
        row = {
            "pedal": m.pedal,
            "start_time_s": m.start_time_s,
            "engine_speed_drop_rpm": rad_s_to_rpm(m.engine_speed_drop_rad_s),
            "max_jerk_mps3": m.max_jerk_mps3,
            "engine_speed_before_rpm": rad_s_to_rpm(m.engine_speed_before_rad_s),
            "min_engine_speed_rpm": rad_s_to_rpm(m.min_engine_speed_rad_s),
            "max_pressure_difference_mpa": pa_to_mpa(m.max_pressure_difference_pa),
            "sigma_full_time_s": m.sigma_full_time_s,
            "hm0_end_time_s": m.hm0_end_time_s,
            "paper_start_time_s": paper[0],
            "paper_engine_speed_drop_rpm": paper[1],
        }
        rows.append(
            {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        )
    return rows


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _err(sim: float | None, paper: float | None) -> str:
    if sim is None or paper is None:
        return "-"
    return f"{100.0 * (sim - paper) / paper:+.1f}%"


# (header, unit, width, cell from a summary row)
_COLUMNS = (
    ("pedal", "[%]", 5, lambda r: f"{100 * r['pedal']:.0f}"),
    ("start", "paper [s]", 9, lambda r: _fmt(r["paper_start_time_s"], ".1f")),
    ("start", "sim [s]", 8, lambda r: _fmt(r["start_time_s"], ".2f")),
    ("start", "error", 7, lambda r: _err(r["start_time_s"], r["paper_start_time_s"])),
    ("drop", "paper [r/min]", 13, lambda r: _fmt(r["paper_engine_speed_drop_rpm"], ".0f")),
    ("drop", "sim [r/min]", 11, lambda r: _fmt(r["engine_speed_drop_rpm"], ".1f")),
    (
        "drop",
        "error",
        7,
        lambda r: _err(r["engine_speed_drop_rpm"], r["paper_engine_speed_drop_rpm"]),
    ),
    ("peak jerk", "[m/s^3]", 9, lambda r: _fmt(r["max_jerk_mps3"], ".2f")),
    ("peak dp", "[MPa]", 7, lambda r: _fmt(r["max_pressure_difference_mpa"], ".2f")),
    ("HM0 end", "[s]", 7, lambda r: _fmt(r["hm0_end_time_s"], ".2f")),
    ("min engine", "[r/min]", 10, lambda r: _fmt(r["min_engine_speed_rpm"], ".0f")),
)


def comparison_table(metrics: Sequence[StartMetrics]) -> str:
    """Return the paper-vs-simulation table as aligned text.

    Columns: pedal [%]; start time paper / simulation / error [s]; engine speed drop
    paper / simulation / error [r/min]; peak jerk [m/s^3]; peak dp [MPa]; time to the
    HM0 end (c0 release) [s]; minimum engine speed [r/min].
    """
    lines = [
        "  ".join(h.rjust(w) for h, _, w, _ in _COLUMNS),
        "  ".join(u.rjust(w) for _, u, w, _ in _COLUMNS),
    ]
    for row in summary_rows(metrics):
        lines.append("  ".join(cell(row).rjust(w) for _, _, w, cell in _COLUMNS))
    return "\n".join(lines)


def simulate_study(
    pedals: Sequence[float] = PAPER_PEDALS,
    *,
    out_dir: str | Path = "results",
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    plots: bool = True,
    overrides: Overrides | None = None,
) -> list[StudyResult]:
    """Run the study and write its results.

    Writes into ``out_dir``: ``start_pedal<NN>.csv`` per run (FMPy CSV convention),
    ``metrics.json`` (:func:`summary_rows`), and with ``plots`` the figures of
    :func:`cosim.plots.plot_study`.

    Parameters
    ----------
    pedals : sequence of float within [0, 1]
        Pedal openings.
    out_dir : path
        Results folder (created).
    fmu_dir : path or None
        Folder holding the three FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
    plots : bool
        Also write the figures.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).

    Returns
    -------
    list of StudyResult
    """
    checked, changes = check_pedals(pedals), check_overrides(overrides)
    settings = settings or StudySettings()
    results = _run_study(find_fmus(fmu_dir), checked, settings, 1, changes)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for res in results:
        write_csv(out / f"start_pedal{round(100 * res.pedal):02d}.csv", res.recording)
    rows = summary_rows([r.metrics for r in results])
    (out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    if plots:
        from cosim.plots import plot_study

        plot_study(results, out)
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
        Return a JSON list (one object per pedal, :func:`summary_rows`) instead of the
        paper-vs-simulation table.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).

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
    )
    metrics = [r.metrics for r in results]
    if as_json:
        return json.dumps(summary_rows(metrics), indent=2)
    return f"{comparison_table(metrics)}\n(time series, metrics.json and figures in {out_dir})"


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
    system = _scenario_system(find_fmus(fmu_dir), pedal, settings or StudySettings(), changes)
    return write_ssp(system, out_path)
