"""Multi-objective tuning of the start controller (``hmcvt tune``): optuna's NSGA-II on Dask.

Each trial is one parameter set of a strategy (what its :attr:`fuzzy_ctrl.strategies.Strategy.
tunable` declares, within the bounds kept there), run on every case of a scenario set
(pedal x drawbar pull x vehicle mass) through the batch engine of ``hmcvt sweep``
(:func:`cosim.batch.runner.run_scenarios`), one generation of trials as one batch. The
objectives (all minimised) are :data:`OBJECTIVES`; the constraint: every case completes
(HM1) without a stall. The study is kept in an optuna journal file in the output folder, so a
run resumes. docs/tune.md.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.batch.options import BatchOptions, read_toml, require_extra
from cosim.batch.runner import run_scenarios
from cosim.batch.scenarios import PEDAL, check_scenarios
from cosim.batch.tune_report import OBJECTIVES, TuneResult, write_outputs
from cosim.errors import ConfigurationError
from cosim.study.compare import load_overrides
from cosim.study.overrides import check_overrides
from cosim.study.settings import PAPER_RESULTS, StudySettings
from cosim.study.strategies import strategy_override
from fuzzy_ctrl.params import default_controller_params, params_to_flat
from fuzzy_ctrl.strategies import STRATEGIES, Strategy
from hmcvt_ports.files import held_lock

__all__ = [
    "OBJECTIVES",
    "TUNE_SETTINGS",
    "TuneCase",
    "TuneResult",
    "TuneSpec",
    "defaults",
    "load_cases",
    "objectives",
    "run_tuning",
    "target_start_s",
]

TUNE_SETTINGS = StudySettings.settled()
"""Each case communicates at the coupling step and ends when its start completes, within 60 s."""

PAPER_TARGET = tuple((pedal, time_s) for pedal, (time_s, _) in sorted(PAPER_RESULTS.items()))
"""The target start time [s] against the pedal: the paper's 21 / 11 / 7 s, interpolated."""


@dataclass(frozen=True)
class TuneCase:
    """One case of the scenario set: a pedal and the load as factors of the defaults."""

    pedal: float
    drawbar_factor: float = 1.0
    mass_factor: float = 1.0

    def __post_init__(self) -> None:
        problems = []
        if not (_number(self.pedal) and 0.0 <= self.pedal <= 1.0):
            problems.append(f"a case's pedal must be within [0, 1], got {self.pedal!r}")
        for name in ("drawbar_factor", "mass_factor"):
            value = getattr(self, name)
            if not (_number(value) and value > 0.0):
                problems.append(f"a case's {name} must be a number > 0, got {value!r}")
        if problems:
            raise ConfigurationError(problems)

    @property
    def nominal(self) -> bool:
        """Whether the load and the mass are the defaults (the target applies)."""
        return self.drawbar_factor == 1.0 and self.mass_factor == 1.0

    def overrides(self) -> dict[str, float]:
        """Return the plant's load and mass of this case (SI)."""
        return load_overrides(self.drawbar_factor, self.mass_factor)


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _grid(pedals: Sequence[float], drawbar: Sequence[float], mass: Sequence[float]) -> tuple:
    return tuple(TuneCase(p, d, m) for p in pedals for d in drawbar for m in mass)


DEFAULT_CASES = _grid((0.25, 0.5, 0.75), (0.9, 1.0, 1.1), (0.8, 1.0, 1.2))
"""The 27 cases: pedal 25 / 50 / 75 % x drawbar pull 0.9 / 1 / 1.1 x vehicle mass 0.8 / 1 / 1.2."""


@dataclass(frozen=True)
class TuneSpec:
    """What a tuning searches and on what.

    Parameters
    ----------
    strategy : str
        ``fuzzy``, ``ramp`` or ``pi`` (:data:`fuzzy_ctrl.strategies.STRATEGIES`).
    cases : tuple of TuneCase
        Each pedal needs its nominal case (drawbar and mass factors 1).
    target : tuple of (pedal, start time [s])
        The target curve at nominal load and mass, interpolated linearly.
    settings : StudySettings
    population : int, >= 2
        NSGA-II's population: the trials run as one batch.
    seed : int
    overrides : tuple of (str, value)
        ``"component.variable"`` parameters every case runs with (e.g. a draft rise,
        ``plant.vehicle_draft_rise_force``), under the case's load and mass.
    max_start_error : float, >= 0
        The compromise is chosen among the front's trials whose start-time error is at most
        this (relative RMS), when there are any (:func:`cosim.batch.tune_report.compromise`).
    """

    strategy: str
    cases: tuple[TuneCase, ...] = DEFAULT_CASES
    target: tuple[tuple[float, float], ...] = PAPER_TARGET
    settings: StudySettings = TUNE_SETTINGS
    population: int = 16
    seed: int = 0
    overrides: tuple[tuple[str, Any], ...] = ()
    max_start_error: float = 0.05

    def __post_init__(self) -> None:
        problems = []
        names = [s.name for s in STRATEGIES]
        if self.strategy not in names:
            problems.append(f"strategy must be one of {', '.join(names)}, got {self.strategy!r}")
        pedals = {c.pedal for c in self.cases}
        missing = sorted(pedals - {c.pedal for c in self.cases if c.nominal})
        if not self.cases or missing:
            problems.append(f"every pedal needs its nominal case (factors 1), missing: {missing}")
        if isinstance(self.population, bool) or not (
            isinstance(self.population, int) and self.population >= 2
        ):
            problems.append(f"population must be an integer >= 2, got {self.population!r}")
        if not (_number(self.max_start_error) and self.max_start_error >= 0.0):
            problems.append(f"max_start_error must be a number >= 0, got {self.max_start_error!r}")
        if len(self.target) < 1 or any(t <= 0 for _, t in self.target):
            problems.append(f"target start times must be > 0 s, got {self.target!r}")
        if problems:
            raise ConfigurationError(problems)
        check_overrides(dict(self.overrides))

    @property
    def law(self) -> Strategy:
        """Return the strategy searched."""
        return next(s for s in STRATEGIES if s.name == self.strategy)

    def target_s(self, pedal: float) -> float:
        """Return the target start time at a pedal opening [s]."""
        return target_start_s(self.target, pedal)


def target_start_s(target: Sequence[tuple[float, float]], pedal: float) -> float:
    """Return a target curve's start time at a pedal opening [s], interpolated linearly."""
    pedals, times = zip(*sorted(target), strict=True)
    return float(np.interp(pedal, pedals, times))


def load_cases(path: str | Path) -> dict[str, Any]:
    """Return the :class:`TuneSpec` fields a TOML scenario file sets.

    Keys: ``pedal``, ``drawbar``, ``mass`` (lists; the load as factors of the defaults),
    ``target`` (list of [pedal, start time s]), ``stop_time`` [s], ``population``, ``seed``,
    ``max_start_error`` (the compromise's bound on the start-time error),
    ``set`` (a table of component tables of parameters every case runs with:
    ``set.plant.vehicle_draft_rise_force = 6000``).
    """
    path = Path(path)
    data = read_toml(path, "scenario file")
    known = (
        "pedal",
        "drawbar",
        "mass",
        "target",
        "stop_time",
        "population",
        "seed",
        "set",
        "max_start_error",
    )
    unknown = [k for k in data if k not in known]
    if unknown:
        raise ConfigurationError(
            [f"{path}: unknown key {unknown[0]!r}; allowed: {', '.join(known)}"]
        )
    fields: dict[str, Any] = {}
    for key in known[:3]:
        if key in data and not isinstance(data[key], list):
            raise ConfigurationError([f"{path}: {key} must be a list, got {data[key]!r}"])
    grid = [
        tuple(data.get(k, default))
        for k, default in zip(known[:3], ((0.25, 0.5, 0.75), (1.0,), (1.0,)), strict=True)
    ]
    fields["cases"] = _grid(*grid)
    if "target" in data:
        target = data["target"]
        if not (
            isinstance(target, list)
            and all(isinstance(x, list) and len(x) == 2 and all(map(_number, x)) for x in target)
        ):
            raise ConfigurationError(
                [f"{path}: target must be a list of [pedal, start time s] pairs, got {target!r}"]
            )
        fields["target"] = tuple((float(p), float(t)) for p, t in target)
    if "stop_time" in data:
        fields["settings"] = StudySettings.settled(stop_time_s=data["stop_time"])
    fields.update({k: data[k] for k in ("population", "seed", "max_start_error") if k in data})
    if "set" in data:
        fields["overrides"] = _set_table(path, data["set"])
    return fields


def _set_table(path: Path, table: Any) -> tuple[tuple[str, Any], ...]:
    """Return a scenario file's ``set`` table as ("component.variable", value) pairs."""
    if not (isinstance(table, dict) and all(isinstance(v, dict) for v in table.values())):
        raise ConfigurationError(
            [f"{path}: set must hold a table per component (set.plant.NAME = value), got {table!r}"]
        )
    return tuple((f"{c}.{n}", v) for c, values in table.items() for n, v in values.items())


def suggest(trial: Any, law: Strategy) -> dict[str, float]:
    """Return a trial's controller parameters (flat FMU names) within the law's bounds."""
    values: dict[str, float] = {}
    for t in law.tunable:
        drawn = trial.suggest_float(t.name, t.low, t.high, log=t.log, step=t.step)
        values[t.name] = drawn + (values[t.above] if t.above else 0.0)
    return values


def defaults(law: Strategy) -> dict[str, float]:
    """Return the law's default parameters as a trial draws them (a gap for an ordered one)."""
    flat = params_to_flat(default_controller_params())
    return {t.name: flat[t.name] - (flat[t.above] if t.above else 0.0) for t in law.tunable}


def objectives(rows: Any, spec: TuneSpec) -> tuple[tuple[float, ...], int]:
    """Return a trial's objectives (:data:`OBJECTIVES`) and its count of failed cases.

    ``rows`` are the batch table's rows of its cases, in the order of ``spec.cases``. A
    case that did not complete counts as failed (the constraint) and as the stop time.
    """
    stop = float(spec.settings.stop_time_s)
    done = (rows["start_complete"] == 1.0) & (rows["stalled"] != 1.0) & (rows["error"] == "")
    start = np.where(done, rows["start_time_s"].to_numpy(dtype=float), stop)
    errors, spreads = [], []
    for pedal in sorted({c.pedal for c in spec.cases}):
        mine = np.array([c.pedal == pedal for c in spec.cases])
        nominal = start[mine & np.array([c.nominal for c in spec.cases])][0]
        target = spec.target_s(pedal)
        errors.append((nominal - target) / target)
        spreads.append((start[mine].max() - start[mine].min()) / nominal)
    drop = np.nan_to_num(rows["engine_speed_drop_rpm"].to_numpy(dtype=float), nan=1e4)
    jerk = np.nan_to_num(rows["max_jerk_mps3"].to_numpy(dtype=float), nan=1e4)
    values = (
        math.sqrt(float(np.mean(np.square(errors)))),
        float(max(spreads)),
        float(drop.max()),
        float(jerk.max()),
    )
    return values, int((~done).sum())


def run_tuning(
    spec: TuneSpec,
    trials: int,
    out_dir: str | Path,
    options: BatchOptions | None = None,
    progress: Callable[[str], None] | None = None,
) -> TuneResult:
    """Tune ``spec.strategy`` to ``trials`` trials in all (a journal in ``out_dir`` resumes).

    Parameters
    ----------
    spec : TuneSpec
    trials : int, >= 1
        Trials in the study when this returns (those already in the journal count).
    out_dir : path
        Gets ``study.journal``, ``trials.csv``, ``pareto.csv``, ``pareto.png``,
        ``chosen.txt`` (``--set-file``) and ``chosen.ssv`` (an SSP parameter set).
    options : BatchOptions or None
        The FMUs and the cluster (``workers`` or ``scheduler``), as for a sweep.
    progress : callable or None
        Gets one line per generation.
    """
    require_extra("optuna", extra="tune")
    require_extra("distributed", "pandas")
    if isinstance(trials, bool) or not (isinstance(trials, int) and trials >= 1):
        raise ConfigurationError([f"trials must be an integer >= 1, got {trials!r}"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with held_lock(out / "study.lock") as mine:
        if not mine:
            raise ConfigurationError(
                [
                    f"{out} is being tuned by another process (it holds {out / 'study.lock'}); "
                    "wait for it or tune into another --out folder"
                ]
            )
        return _tune(spec, trials, out, options, progress)


def _tune(
    spec: TuneSpec,
    trials: int,
    out: Path,
    options: BatchOptions | None,
    progress: Callable[[str], None] | None,
) -> TuneResult:
    """:func:`run_tuning` in its folder, which this process holds."""
    import optuna  # lazy: optional extra tune
    from optuna.storages import JournalStorage  # lazy: optional extra tune
    from optuna.storages.journal import JournalFileBackend  # lazy: optional extra tune

    from cosim.batch.cluster import local_cluster  # lazy: optional extra sweep (distributed)

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(str(out / "study.journal")))
    sampler = optuna.samplers.NSGAIISampler(population_size=spec.population, seed=spec.seed)
    study = optuna.create_study(
        study_name=f"hmcvt-tune-{spec.strategy}",
        storage=storage,
        directions=["minimize"] * len(OBJECTIVES),
        sampler=sampler,
        load_if_exists=True,
    )
    _check_resumed(study, spec, out / "study.journal")
    state = optuna.trial.TrialState
    for stale in study.get_trials(deepcopy=False, states=(state.RUNNING,)):
        study.tell(stale.number, state=state.FAIL)  # asked by a run that was interrupted
    if not study.get_trials(deepcopy=False, states=(state.COMPLETE, state.WAITING)):
        # the hand calibration first: the front starts there
        study.enqueue_trial(defaults(spec.law))
    options = options or BatchOptions()
    began = time.perf_counter()
    cluster = None
    if options.scheduler is None:
        cluster = local_cluster(options.workers)
        options = dataclasses.replace(options, workers=None, scheduler=cluster.scheduler_address)
    try:
        while (left := trials - _finished(study)) > 0:
            batch = [study.ask() for _ in range(min(spec.population, left))]
            _evaluate(study, batch, spec, options)
            if progress is not None:
                front = [t for t in study.best_trials if t.user_attrs.get("failed") == 0]
                progress(f"{_finished(study)}/{trials} trials, {len(front)} on the feasible front")
    finally:
        if cluster is not None:
            cluster.close()
    return write_outputs(study, spec.law, out, time.perf_counter() - began, spec.max_start_error)


def _check_resumed(study: Any, spec: TuneSpec, journal: Path) -> None:
    """Record what the study's trials are scored on; refuse to resume on something else."""
    scored_on = {
        "cases": [list(dataclasses.astuple(c)) for c in spec.cases],
        "target": [list(t) for t in spec.target],
        "overrides": [list(o) for o in spec.overrides],
        "stop_time_s": spec.settings.stop_time_s,
    }
    before = study.user_attrs.get("scored_on")
    if before is None:
        study.set_user_attr("scored_on", scored_on)
    elif before != scored_on:
        changed = [k for k in scored_on if before.get(k) != scored_on[k]]
        raise ConfigurationError(
            [
                f"{journal} holds trials scored on other {', '.join(changed)} "
                f"({before}); tune into a new --out folder to change them"
            ]
        )


def _finished(study: Any) -> int:
    import optuna  # lazy: optional extra tune

    complete = (optuna.trial.TrialState.COMPLETE,)
    return len(study.get_trials(deepcopy=False, states=complete))


def _evaluate(study: Any, batch: Sequence[Any], spec: TuneSpec, options: BatchOptions) -> None:
    """Run every case of every trial of ``batch`` as one batch; tell the study the results."""
    law, strategy = spec.law, strategy_override(spec.strategy)
    points, params = [], []
    for trial in batch:
        values = suggest(trial, law)
        params.append(values)
        controller = {**strategy, **{f"controller.{k}": v for k, v in values.items()}}
        for case in spec.cases:
            points.append(
                {PEDAL: case.pedal, **case.overrides(), **dict(spec.overrides), **controller}
            )
    scenarios = check_scenarios(points)
    names = list(points[0])
    table, _ = run_scenarios(scenarios, spec.settings, names=names, options=options)
    n = len(spec.cases)
    for i, (trial, values) in enumerate(zip(batch, params, strict=True)):
        rows = table.iloc[i * n : (i + 1) * n].reset_index(drop=True)
        scores, failed = objectives(rows, spec)
        trial.set_constraint("failed_cases", float(failed))  # feasible at 0
        trial.set_user_attr("failed", failed)
        trial.set_user_attr("errors", sorted(set(rows["error"]) - {""})[:5])
        trial.set_user_attr("parameters", values)
        study.tell(trial, list(scores))
