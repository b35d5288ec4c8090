"""The paper's start-up study: named scenarios, runs, the paper-vs-simulation table."""

from __future__ import annotations

import json
import math
import multiprocessing
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cosim.errors import ConfigurationError, CosimError
from cosim.master import ALGORITHMS, simulate
from cosim.metrics import StartMetrics, start_metrics
from cosim.recorder import write_csv
from cosim.system import STUDY_INSTANCES, Experiment, System, hmcvt_system

__all__ = [
    "CONTROLLER_PERIOD_PARAMETER",
    "PAPER_PEDALS",
    "PAPER_RESULTS",
    "PEDAL_STEP_TIME_S",
    "SCENARIOS",
    "STUDY_RECORD",
    "StudyResult",
    "StudySettings",
    "comparison_table",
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

SCENARIOS: dict[str, float] = {"paper-25": 0.25, "paper-50": 0.5, "paper-75": 0.75}
"""Named scenarios: name -> pedal opening [1]."""

PEDAL_STEP_TIME_S = 0.0
"""The pedal is applied at the start of the run; the plant starts at the no-load governed
engine speed of that pedal (``initial_pedal``), so that speed is "just before the start"."""

CONTROLLER_PERIOD_PARAMETER = "control_sample_period"
"""FuzzyStartController parameter holding its sample period [s]; the controller's step."""

STUDY_RECORD = (
    "pedal.pedal",
    "controller.sigma_cmd",
    "controller.sigma_rate",
    "controller.intention",
    "controller.speed_deviation",
    "controller.start_complete",
    "controller.c0_release",
    "controller.c1_engage",
    "controller.protection_active",
    "plant.engine_speed",
    "plant.engine_speed_target",
    "plant.output_speed",
    "plant.motor_speed",
    "plant.speed_ratio",
    "plant.sigma",
    "plant.pressure_difference",
    "plant.engine_torque",
    "plant.pump_torque",
    "plant.vehicle_speed",
    "plant.vehicle_acceleration",
    "plant.vehicle_jerk",
    "plant.hm0_end_speed_ratio",
)
"""Variables recorded by the study (``instance.variable``)."""


@dataclass(frozen=True)
class StudySettings:
    """Experiment settings of the study.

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


@dataclass(frozen=True)
class StudyResult:
    """One run of the study.

    Parameters
    ----------
    pedal : float
        Pedal opening [1].
    recording : numpy.ndarray
        Structured array, ``time`` first, columns :data:`STUDY_RECORD`.
    metrics : StartMetrics
    """

    pedal: float
    recording: np.ndarray
    metrics: StartMetrics


def find_fmus(fmu_dir: str | Path) -> dict[str, Path]:
    """Return the study's FMU files in ``fmu_dir`` by model identifier.

    Raises
    ------
    ConfigurationError
        Naming every missing file and how to build it.
    """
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
    fmus: Mapping[str, Path], pedal: float, settings: StudySettings | None = None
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

    Returns
    -------
    System
    """
    from hmcvt_plant.driver import STEP, default_pedal_params, pedal_params_to_flat
    from hmcvt_plant.params import InitialParams, default_params, params_to_flat

    settings = settings or StudySettings()
    pedal = _check_pedal(pedal)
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
    controller_fmu = Path(fmus.get("FuzzyStartController", ""))
    period = _controller_period_s(controller_fmu) if controller_fmu.is_file() else None
    return hmcvt_system(
        fmus,
        Experiment(stop_time_s=settings.stop_time_s, step_size_s=settings.step_size_s),
        parameters={
            "pedal": _changed(
                pedal_params_to_flat(pedal_params), pedal_params_to_flat(pedal_default)
            ),
            "plant": _changed(params_to_flat(plant_params), params_to_flat(plant_default)),
        },
        step_sizes_s={} if period is None else {"controller": period},
        name=f"hmcvt_start_pedal{round(100 * pedal)}",
    )


def run_start(
    fmus: Mapping[str, Path], pedal: float, settings: StudySettings | None = None
) -> StudyResult:
    """Simulate one start and compute its metrics.

    Parameters
    ----------
    fmus : mapping of str to Path
    pedal : float within [0, 1]
    settings : StudySettings or None

    Returns
    -------
    StudyResult
    """
    settings = settings or StudySettings()
    system = scenario_system(fmus, pedal, settings)
    recording = simulate(system, algorithm=settings.algorithm, record=list(STUDY_RECORD))
    return StudyResult(pedal, recording, start_metrics(recording, pedal, PEDAL_STEP_TIME_S))


def run_study(
    fmus: Mapping[str, Path],
    pedals: Sequence[float] = PAPER_PEDALS,
    settings: StudySettings | None = None,
    *,
    workers: int = 1,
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

    Returns
    -------
    list of StudyResult
        In the order of ``pedals``.
    """
    if not pedals:
        raise ConfigurationError(["give at least one pedal opening"])
    checked = [_check_pedal(p) for p in pedals]
    settings = settings or StudySettings()
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigurationError([f"workers must be an integer >= 1, got {workers!r}"])
    if workers == 1 or len(checked) == 1:
        return [run_start(fmus, p, settings) for p in checked]
    context = multiprocessing.get_context("spawn")
    count = min(workers, len(checked))
    with ProcessPoolExecutor(count, mp_context=context) as pool:
        futures = [pool.submit(run_start, dict(fmus), p, settings) for p in checked]
        results = []
        for pedal, future in zip(checked, futures, strict=True):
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
    fmu_dir: str | Path = "fmus",
    settings: StudySettings | None = None,
    plots: bool = True,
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
    fmu_dir : path
        Folder holding HmcvtPlant.fmu, FuzzyStartController.fmu, PedalSource.fmu.
    settings : StudySettings or None
    plots : bool
        Also write the figures.

    Returns
    -------
    list of StudyResult
    """
    checked = [_check_pedal(p) for p in pedals]
    fmus = find_fmus(fmu_dir)
    results = run_study(fmus, checked, settings)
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
    ssp: str | Path | None = None,
    out_dir: str | Path = "results",
    fmu_dir: str | Path = "fmus",
    stop_time_s: float = 30.0,
    step_size_s: float = 0.005,
    algorithm: str = "gauss-seidel",
    plots: bool = True,
    as_json: bool = False,
) -> str:
    """Run the study (or an SSP archive) and return the ``hmcvt simulate`` report.

    Parameters
    ----------
    pedals : sequence of float within [0, 1] or None
        Pedal openings; None: the paper's 0.25, 0.5, 0.75.
    ssp : path or None
        Instead of the study, run this ``.ssp``/``.ssd`` with our master and write
        ``<out_dir>/<name>.csv`` (its stop time and steps come from the file).
    out_dir, fmu_dir : path
        See :func:`simulate_study`.
    stop_time_s, step_size_s : float, > 0
        Run length and macro step [s] (:class:`StudySettings`).
    algorithm : {"gauss-seidel", "jacobi"}
    plots : bool
        Also write the figures.
    as_json : bool
        Return a JSON list (one object per pedal, :func:`summary_rows`) instead of the
        paper-vs-simulation table.

    Returns
    -------
    str
    """
    settings = StudySettings(stop_time_s, step_size_s, algorithm)
    if ssp is not None:
        if pedals is not None:
            raise ConfigurationError(
                ["--pedal and --ssp exclude each other (the archive fixes it)"]
            )
        from cosim.ssp import simulate_ssp

        recording = simulate_ssp(ssp, algorithm=settings.algorithm)
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        csv = out / f"{Path(ssp).stem}.csv"
        write_csv(csv, recording)
        info = {"csv": str(csv), "rows": len(recording), "columns": list(recording.dtype.names)}
        return json.dumps(info, indent=2) if as_json else f"{info['rows']} rows written to {csv}"
    results = simulate_study(
        PAPER_PEDALS if pedals is None else pedals,
        out_dir=out_dir,
        fmu_dir=fmu_dir,
        settings=settings,
        plots=plots,
    )
    metrics = [r.metrics for r in results]
    if as_json:
        return json.dumps(summary_rows(metrics), indent=2)
    return f"{comparison_table(metrics)}\n(time series, metrics.json and figures in {out_dir})"


def export_study_ssp(
    out_path: str | Path,
    *,
    pedal: float = 0.5,
    fmu_dir: str | Path = "fmus",
    stop_time_s: float = 30.0,
    step_size_s: float = 0.005,
) -> Path:
    """Write the study's system for one pedal opening as an ``.ssp`` archive.

    Parameters
    ----------
    out_path : path
        The ``.ssp`` file.
    pedal : float within [0, 1]
    fmu_dir : path
        Folder holding the three FMUs.
    stop_time_s, step_size_s : float, > 0
        Run length and macro step [s] written to the DefaultExperiment.

    Returns
    -------
    Path
    """
    from cosim.ssp import write_ssp

    settings = StudySettings(stop_time_s, step_size_s)
    pedal = _check_pedal(pedal)
    return write_ssp(scenario_system(find_fmus(fmu_dir), pedal, settings), out_path)
