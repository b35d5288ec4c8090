"""Scenarios of a batch: the rows they give, the checks before any run, what a run did."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.engine.system import CONTROLLER, STUDY_INSTANCES
from cosim.errors import ConfigurationError
from cosim.study.metrics import StartMetrics
from cosim.study.overrides import check_overrides
from cosim.study.provenance import environment, provenance_keys
from cosim.study.runs import check_pedals, run_start, scenario_system
from cosim.study.settings import CONTROLLER_PERIOD_PARAMETER, StudySettings
from cosim.study.tables import summary_rows

if TYPE_CHECKING:
    from cosim.engine.pool import InstancePool

__all__ = [
    "DEFAULT_PEDAL",
    "METRICS",
    "PEDAL",
    "PROVENANCE_COLUMNS",
    "SETTINGS_COLUMNS",
    "RunStats",
    "Scenario",
    "check_runs",
    "check_scenarios",
    "failed_row",
    "scenario_row",
    "table_columns",
]

PEDAL = "pedal"
"""Name of the pedal opening [1] among a scenario's parameters (``run_start``'s pedal)."""

DEFAULT_PEDAL = 0.5
"""Pedal opening of every scenario of a batch that does not vary the pedal [1]."""

ParameterValue = float | int | bool | str

SETTINGS_COLUMNS = ("stop_time_s", "step_size_s", "algorithm", "until")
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
        FMU parameter (:func:`check_scenarios`).
    """

    index: int
    pedal: float
    overrides: tuple[tuple[str, ParameterValue], ...] = ()

    def parameters(self) -> dict[str, ParameterValue]:
        """Return the scenario's columns: ``pedal`` then the overrides."""
        return {PEDAL: self.pedal, **dict(self.overrides)}


_MAX_LISTED = 10


def check_scenarios(points: Sequence[Mapping[str, Any]]) -> list[Scenario]:
    """Return the scenarios of parameter points, each checked as the FMUs check it.

    Parameters
    ----------
    points : sequence of mapping
        ``{"pedal": p, "component.variable": value, ...}``; the pedal is optional
        (:data:`DEFAULT_PEDAL`), values may be text as on the command line.

    Returns
    -------
    list of Scenario
        Indexed in order, values typed as the FMU parameters.

    Raises
    ------
    ConfigurationError
        Naming every refused value with its scenario, an error that many scenarios share
        once with their number (the first ten distinct errors).
    """
    scenarios, checked = [], {}
    refused: dict[str, list[tuple[int, Mapping[str, Any]]]] = {}
    for index, point in enumerate(points):
        values = dict(point)
        pedal = values.pop(PEDAL, DEFAULT_PEDAL)
        try:
            pedal = check_pedals([_number_or_text(pedal)])[0]
            key = tuple(sorted((k, repr(v)) for k, v in values.items()))
            if key not in checked:
                checked[key] = check_overrides(values)
        except (ConfigurationError, ValueError) as err:
            refused.setdefault(str(err), []).append((index, point))
            continue
        typed = {f"{i}.{n}": v for i, group in checked[key].items() for n, v in group.items()}
        scenarios.append(Scenario(index, pedal, tuple((k, typed[k]) for k in values)))
    if refused:
        problems = [
            f"scenario {where[0][0]} ({_describe(where[0][1])}): {error}"
            if len(where) == 1
            else f"{error} ({len(where)} scenarios: {_indices([i for i, _ in where])})"
            for error, where in refused.items()
        ]
        more = len(problems) - _MAX_LISTED
        tail = [f"... and {more} more errors"] if more > 0 else []
        raise ConfigurationError(problems[:_MAX_LISTED] + tail)
    return scenarios


def _indices(indices: Sequence[int], shown: int = 4) -> str:
    """Return scenario indices in ranges: ``0-9``, ``0-3, 7, 9-12, ...``."""
    runs: list[list[int]] = []
    for i in indices:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    text = [f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:shown]]
    return ", ".join(text + (["..."] if len(runs) > shown else []))


def _number_or_text(text: object) -> object:
    """Return a number written as text as a float (a pedal on the command line)."""
    try:
        return float(text) if isinstance(text, str) else text
    except ValueError:
        return text


def _describe(point: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.items())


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
