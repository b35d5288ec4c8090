"""The batch engine: scenarios run on dask.distributed, each row kept as its run ends."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.batch.journal import Journal, cell_text
from cosim.batch.options import BatchOptions, require_extra
from cosim.batch.scenarios import SETTINGS_COLUMNS, RunStats, Scenario, check_runs, table_columns
from cosim.batch.table import result_table, write_parquet
from cosim.errors import ConfigurationError, SweepInterrupted
from cosim.study.locate import find_fmus
from cosim.study.settings import StudySettings

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["run_scenarios"]


def run_scenarios(
    scenarios: Sequence[Scenario],
    settings: StudySettings,
    *,
    names: Sequence[str],
    options: BatchOptions | None = None,
) -> tuple[pd.DataFrame, RunStats]:
    """Run scenarios on dask.distributed, writing each row as it completes.

    The engine of :func:`cosim.batch.sweep.run_sweep` and
    :func:`cosim.batch.sensitivity.run_sensitivity`.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Checked (:func:`cosim.batch.scenarios.check_scenarios`); indices unique.
    settings : StudySettings
    names : sequence of str
        Parameter columns (``pedal`` first).
    options : BatchOptions or None
        The FMUs, the output file, resume, the cluster, the progress bar; None: the
        defaults (a local cluster of one worker per CPU, the table in memory only).

    Returns
    -------
    table : pandas.DataFrame
        One row per scenario of ``scenarios`` that has a result, by scenario.
    stats : RunStats

    Raises
    ------
    ConfigurationError
        For a missing extra, a bad resume file or FMUs, or scenarios the master would
        refuse, before anything runs.
    SweepInterrupted
        On Ctrl-C, after the cluster is shut down; the finished rows are in ``options.out``.
    """
    require_extra("distributed", "pandas", "tqdm")
    # lazy: optional extra distributed (cluster.py subclasses its WorkerPlugin)
    from cosim.batch.cluster import execute

    options = options or BatchOptions()
    begin = time.perf_counter()
    columns = table_columns(names)
    fmus = find_fmus(options.fmu_dir)
    check_runs(scenarios, settings, fmus)
    rows: list[dict[str, Any]] = []
    journal = None
    journal_file = options.journal_file
    if journal_file is not None:
        journal, done = Journal.open(
            journal_file, columns, resume=options.resume, overwrite=options.overwrite
        )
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
            size = execute(pending, settings, fmus, on_row=record, options=options)
    except KeyboardInterrupt:
        raise SweepInterrupted(len(rows), len(scenarios), journal_file) from None
    finally:
        if journal is not None:
            journal.close()
            if options.out.suffix == ".parquet":
                write_parquet(journal_file, options.out)
    table = result_table(rows, columns)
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
