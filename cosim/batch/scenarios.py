"""A batch of scenarios: one row per run, the result table, execution on dask.distributed."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.errors import ConfigurationError, SweepInterrupted
from cosim.study.metrics import StartMetrics
from cosim.study.runs import run_start
from cosim.study.settings import StudySettings
from cosim.study.tables import summary_rows

if TYPE_CHECKING:
    import pandas as pd

    from cosim.engine.pool import InstancePool

__all__ = [
    "METRICS",
    "PEDAL",
    "PROVENANCE_COLUMNS",
    "SETTINGS_COLUMNS",
    "RunStats",
    "Scenario",
    "check_runs",
    "failed_row",
    "failure_lines",
    "read_table",
    "require_extra",
    "run_scenarios",
    "run_summary",
    "scenario_row",
    "table_columns",
]

PEDAL = "pedal"
"""Name of the pedal opening [1] among a scenario's parameters (``run_start``'s pedal)."""

ParameterValue = float | int | bool | str

SETTINGS_COLUMNS = ("stop_time_s", "step_size_s", "algorithm")
"""The run settings in each row (:class:`cosim.study.settings.StudySettings`): a row names its
run."""


def _metric_names() -> tuple[str, ...]:
    fields = dataclasses.fields(StartMetrics)
    missing = dataclasses.MISSING
    required = [f.name for f in fields if f.default is missing and f.default_factory is missing]
    row = summary_rows([StartMetrics(**dict.fromkeys(required, math.nan))])[0]
    return tuple(
        k
        for k, v in row.items()
        if k != PEDAL and not k.startswith("paper_") and not isinstance(v, str | list | dict)
    )


METRICS = _metric_names()
"""Metric columns: the numeric keys of ``hmcvt simulate --json``
(:func:`cosim.study.tables.summary_rows`) without the pedal and the paper's values (so not the
strategy's name, a parameter of the sweep, nor the list of rules fired); empty when the run
failed or, for the times, when the start did not complete within the stop time."""


def _provenance_columns() -> tuple[str, ...]:
    from cosim.engine.system import STUDY_INSTANCES
    from cosim.study.provenance import provenance_keys

    return tuple(k for k in provenance_keys(STUDY_INSTANCES) if k not in SETTINGS_COLUMNS)


PROVENANCE_COLUMNS = _provenance_columns()
"""What made each row (:func:`cosim.study.provenance.provenance` of its run, without the settings
columns): the project's version and commit, the CPU, the Python and numpy versions, the
FMUs' build key, each instance's step [s]; of the worker that ran it."""

_TAIL = ("wall_time_s", "error")


@dataclass(frozen=True)
class Scenario:
    """One run of a study: the pedal opening and the FMU parameter values.

    Parameters
    ----------
    index : int
        Position in the study (the ``scenario`` column); a resumed study skips by it.
    pedal : float within [0, 1]
    overrides : tuple of (str, value)
        ``("component.variable", value)`` in the dimensions' order, values typed as the
        FMU parameter (:func:`cosim.batch.sweep.check_scenarios`).
    """

    index: int
    pedal: float
    overrides: tuple[tuple[str, ParameterValue], ...] = ()

    def parameters(self) -> dict[str, ParameterValue]:
        """Return the scenario's columns: ``pedal`` then the overrides."""
        return {PEDAL: self.pedal, **dict(self.overrides)}


def require_extra(*modules: str, extra: str = "sweep") -> None:
    """Raise a clear error if an optional dependency of this project is not installed.

    Raises
    ------
    ConfigurationError
        Naming the missing modules and the extra that installs them.
    """
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise ConfigurationError(
            [
                f"this needs the {extra} extra (missing: {', '.join(missing)}): "
                f"pip install 'hmcvt-cosim[{extra}]'"
            ]
        )


def check_runs(
    scenarios: Sequence[Scenario], settings: StudySettings, fmus: Mapping[str, Path]
) -> None:
    """Refuse, before any run, scenarios whose system the master would refuse.

    The run length and the steps (the macro step, the controller's sample period, which
    a scenario may change) are checked as :meth:`cosim.engine.system.System.problems` checks
    them, once per distinct controller period.

    Raises
    ------
    ConfigurationError
        Naming each refused scenario and the problem.
    """
    from cosim.engine.system import CONTROLLER
    from cosim.study.runs import scenario_system
    from cosim.study.settings import CONTROLLER_PERIOD_PARAMETER

    period = f"{CONTROLLER}.{CONTROLLER_PERIOD_PARAMETER}"
    first: dict[object, Scenario] = {}
    for scenario in scenarios:
        first.setdefault(dict(scenario.overrides).get(period), scenario)
    problems = []
    for scenario in first.values():
        system = scenario_system(fmus, scenario.pedal, settings, overrides=dict(scenario.overrides))
        problems += [f"scenario {scenario.index}: {p}" for p in system.problems()]
    if problems:
        raise ConfigurationError(problems)


def table_columns(names: Sequence[str]) -> tuple[str, ...]:
    """Return the columns of a result table for the parameter columns ``names``.

    ``scenario``, the parameters, :data:`SETTINGS_COLUMNS`, :data:`METRICS`,
    :data:`PROVENANCE_COLUMNS`, ``wall_time_s`` (the run's wall time on its worker [s]) and
    ``error`` (empty on success).
    """
    return ("scenario", *names, *SETTINGS_COLUMNS, *METRICS, *PROVENANCE_COLUMNS, *_TAIL)


def _one_line(err: BaseException) -> str:
    text = " | ".join(line.strip() for line in str(err).splitlines() if line.strip())
    return f"{type(err).__name__}: {text}"


def scenario_row(
    scenario: Scenario,
    settings: StudySettings,
    fmus: Mapping[str, Path],
    pool: InstancePool | None = None,
) -> dict[str, Any]:
    """Run one scenario and return its row; a failing run gives a row with its error.

    Parameters
    ----------
    scenario : Scenario
    settings : StudySettings
    fmus : mapping of str to Path
        FMU by model identifier.
    pool : InstancePool or None
        Run on reused instances (:class:`cosim.engine.pool.InstancePool`).

    Returns
    -------
    dict
        :func:`table_columns` -> value; metrics None when the run failed.
    """
    start = time.perf_counter()
    try:
        result = run_start(
            fmus, scenario.pedal, settings, overrides=dict(scenario.overrides), pool=pool
        )
    except Exception as err:  # a failing scenario is a result: recorded, never raised
        from cosim.study.provenance import environment

        failed = failed_row(scenario, settings, _one_line(err), time.perf_counter() - start)
        return failed | environment()
    summary = summary_rows([result.metrics])[0]
    return {
        **failed_row(scenario, settings, "", time.perf_counter() - start),
        **{k: summary[k] for k in METRICS},
        **{k: result.provenance[k] for k in PROVENANCE_COLUMNS},
    }


def failed_row(
    scenario: Scenario, settings: StudySettings, error: str, wall_time_s: float | None = None
) -> dict[str, Any]:
    """Return the row of a scenario without metrics and provenance (``error`` says why)."""
    return {
        "scenario": scenario.index,
        **scenario.parameters(),
        **{k: getattr(settings, k) for k in SETTINGS_COLUMNS},
        **dict.fromkeys(METRICS),
        **dict.fromkeys(PROVENANCE_COLUMNS),
        "wall_time_s": wall_time_s,
        "error": error,
    }


@dataclass(frozen=True)
class RunStats:
    """What one execution of a study did.

    Parameters
    ----------
    scenarios : int
        Scenarios of the study.
    ran : int
        Scenarios run now.
    resumed : int
        Scenarios found in the output and skipped (``resume``).
    failed : int
        Rows with an error, of the whole table.
    wall_s : float
        Wall time of the execution, cluster start included [s].
    workers : int
        Workers of the cluster when the runs started.
    errors : tuple of (str, int)
        Each distinct error of the failed rows with the number of rows that have it,
        the most frequent first.
    """

    scenarios: int
    ran: int
    resumed: int
    failed: int
    wall_s: float
    workers: int
    errors: tuple[tuple[str, int], ...] = ()


def run_scenarios(
    scenarios: Sequence[Scenario],
    settings: StudySettings,
    *,
    names: Sequence[str],
    fmu_dir: str | Path | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    overwrite: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
    reuse: bool = True,
) -> tuple[pd.DataFrame, RunStats]:
    """Run scenarios on dask.distributed, writing each row as it completes.

    The engine of :func:`run_sweep` and :func:`cosim.batch.sensitivity.run_sensitivity`.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Checked (:func:`check_scenarios`); indices unique.
    settings : StudySettings
    names : sequence of str
        Parameter columns (``pedal`` first).
    fmu_dir : path or None
        Folder with the three FMUs (:func:`cosim.study.locate.find_fmus`); they are shipped to
        every worker.
    out : path or None
        Result file, ``.csv`` or ``.parquet``; each row is appended to the CSV (for
        ``.parquet``, the ``.csv`` of the same name) when its run ends, so an interrupted
        study keeps its finished rows; a ``.parquet`` is written from it at the end.
        None: the table is kept in memory only.
    resume : bool
        Skip the scenarios already in ``out`` (which must be the output of this study).
    overwrite : bool
        Start ``out`` again if it exists (else an existing ``out`` is refused unless
        ``resume``).
    workers : int or None, >= 1
        Worker processes of a local cluster; None: one per CPU of this machine.
    scheduler : str or None
        Address of an existing Dask scheduler (``tcp://host:8786``) instead of a local
        cluster; its workers need this project installed (docs/sweep.md).
    progress : bool
        Show a progress bar (tqdm, on stderr) with runs done, failed and the time left.
    reuse : bool
        Each worker keeps its FMU instances loaded between runs (:class:`InstancePool`);
        False loads them for every run (the benchmark's reference).

    Returns
    -------
    table : pandas.DataFrame
        One row per scenario of ``scenarios`` that has a result, by scenario.
    stats : RunStats

    Raises
    ------
    ConfigurationError
        For a bad output, option or resume file, before anything runs.
    SweepInterrupted
        On Ctrl-C, after the cluster is shut down; the finished rows are in ``out``.
    """
    require_extra("distributed", "pandas", "tqdm")
    from cosim.batch.cluster import execute, worker_count
    from cosim.batch.journal import Journal, journal_path, write_parquet
    from cosim.study.locate import find_fmus

    begin = time.perf_counter()
    columns = table_columns(names)
    journal_file = journal_path(out) if out is not None else None
    if workers is not None and scheduler is not None:
        raise ConfigurationError(["give workers (a local cluster) or a scheduler, not both"])
    worker_count(workers)  # checks the value before anything starts
    if journal_file is None and (resume or overwrite):
        raise ConfigurationError(["resume and overwrite need an output file (out)"])
    fmus = find_fmus(fmu_dir)
    check_runs(scenarios, settings, fmus)
    rows: list[dict[str, Any]] = []
    journal = None
    if journal_file is not None:
        journal, done = Journal.open(journal_file, columns, resume=resume, overwrite=overwrite)
    ran = size = 0

    def record(row: dict[str, Any]) -> None:
        nonlocal ran
        rows.append(row)
        ran += 1
        if journal is not None:
            journal.write(row)

    try:
        if journal is not None:
            rows = _resumed_rows(done, scenarios, settings, names, journal_file)
        skip = {int(r["scenario"]) for r in rows}
        pending = [s for s in scenarios if s.index not in skip]
        if pending:
            size = execute(
                pending,
                settings,
                fmus,
                on_row=record,
                workers=workers,
                scheduler=scheduler,
                progress=progress,
                reuse=reuse,
            )
    except KeyboardInterrupt:
        raise SweepInterrupted(len(rows), len(scenarios), journal_file) from None
    finally:
        if journal is not None:
            journal.close()
            if Path(out).suffix == ".parquet":
                write_parquet(journal_file, Path(out))
    table = _table(rows, columns)
    errors = table.loc[table["error"] != "", "error"].value_counts(sort=True)
    stats = RunStats(
        scenarios=len(scenarios),
        ran=ran,
        resumed=len(skip),
        failed=int(errors.sum()),
        wall_s=time.perf_counter() - begin,
        workers=size,
        errors=tuple((str(e), int(n)) for e, n in errors.items()),
    )
    return table, stats


def _resumed_rows(
    done: Sequence[Mapping[str, str]],
    scenarios: Sequence[Scenario],
    settings: StudySettings,
    names: Sequence[str],
    path: Path,
) -> list[dict[str, Any]]:
    """Return the rows of a resumed output, refusing one that is not of this study."""
    from cosim.batch.journal import cell_text

    by_index = {s.index: s for s in scenarios}
    rows, problems = [], []
    for line, row in enumerate(done, 2):
        try:
            scenario = by_index[int(row["scenario"])]
        except (KeyError, ValueError):
            problems.append(f"line {line}: scenario {row['scenario']!r} is not in this study")
            continue
        expected = {
            **scenario.parameters(),
            **{k: getattr(settings, k) for k in SETTINGS_COLUMNS},
        }
        differ = [k for k in (*names, *SETTINGS_COLUMNS) if row[k] != cell_text(expected[k])]
        if differ:
            k = differ[0]
            problems.append(
                f"line {line}: scenario {scenario.index} has {k}={row[k]} there but "
                f"{cell_text(expected[k])} in this study"
            )
            continue
        rows.append({**row, **expected, "scenario": scenario.index})
    if problems:
        raise ConfigurationError(
            [
                f"{path} is not the output of this study, cannot resume it "
                f"({'; '.join(problems[:3])}); give another output file or overwrite it"
            ]
        )
    return rows


def _table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> pd.DataFrame:
    import pandas as pd

    table = pd.DataFrame(list(rows), columns=list(columns))
    return _typed(table).sort_values("scenario", ignore_index=True)


def _typed(table: pd.DataFrame) -> pd.DataFrame:
    """Return the table with the types of its columns, whether read from text or not."""
    from pandas.api.types import is_object_dtype, is_string_dtype

    steps = [k for k in PROVENANCE_COLUMNS if k.endswith("_s")]
    numeric = [*METRICS, *steps, "wall_time_s", "stop_time_s", "step_size_s"]
    words = [k for k in PROVENANCE_COLUMNS if k not in steps]  # a commit may be all digits
    text = {"": None, "True": 1.0, "False": 0.0}  # start_complete, a flag: 1.0 / 0.0
    table[numeric] = table[numeric].replace(text).astype(float)
    table["scenario"] = table["scenario"].astype(int)
    for name in ("error", *words):
        table[name] = table[name].fillna("").astype(str)
    table["algorithm"] = table["algorithm"].astype(str)
    for name in table.columns.difference([*numeric, *words, "scenario", "error", "algorithm"]):
        column = table[name]
        if is_object_dtype(column) or is_string_dtype(column):
            table[name] = _parsed(column)
    return table


def _parsed(column: pd.Series) -> pd.Series:
    """Return a parameter column of text as numbers or booleans where all values are."""
    import pandas as pd

    words = {"True": True, "False": False}
    if column.map(lambda v: isinstance(v, str) and v in words).all():
        return column.map(words).astype(bool)
    try:
        return pd.to_numeric(column)
    except (ValueError, TypeError):
        return column


def read_table(path: str | Path) -> pd.DataFrame:
    """Return the result table of a sweep's output file (``.csv`` or ``.parquet``).

    Rows by scenario; metrics as floats (NaN where empty), ``error`` as text.
    """
    import pandas as pd

    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    from cosim.batch.journal import read_journal

    columns, rows = read_journal(path)
    return _table(rows, columns)


_DISTINCT_ERRORS = 5


def failure_lines(stats: RunStats) -> list[str]:
    """Return one line per distinct error of the failed runs, with how many had it."""
    lines = [
        f"{n} scenario{'s' if n > 1 else ''} failed: {error}"
        for error, n in stats.errors[:_DISTINCT_ERRORS]
    ]
    more = stats.errors[_DISTINCT_ERRORS:]
    if more:
        runs = sum(n for _, n in more)
        lines.append(f"{runs} more failed with {len(more)} other errors (see the error column)")
    return lines


def run_summary(stats: RunStats, out: str | Path | None) -> str:
    """Return the one-line summary of an execution (``hmcvt sweep``, ``hmcvt sensitivity``)."""
    rate = ""
    if stats.ran:
        rate = f" in {stats.wall_s:.1f} s ({stats.ran / stats.wall_s:.2f} runs/s"
        rate += f" on {stats.workers} workers)" if stats.workers else ")"
    where = f"; rows in {out}" if out is not None else ""
    failed = f", {stats.failed} failed (see the error column)" if stats.failed else ""
    resumed = f", {stats.resumed} found in the output" if stats.resumed else ""
    return f"{stats.scenarios} scenarios: {stats.ran} run{rate}{resumed}{failed}{where}"
