"""Global sensitivity of the start metrics to FMU parameters: Sobol indices, Morris screening.

SALib draws the runs (Saltelli's extension of the Sobol' sequence, or Morris trajectories)
over the dimensions given (:class:`cosim.batch.sweep.Dimension`: a range is a uniform
distribution, listed values a uniform choice among them, one value is held fixed), the
runs go through the batch engine of ``hmcvt sweep`` (:func:`cosim.batch.runner.run_scenarios`),
and SALib computes the indices of each metric. The command is ``hmcvt sensitivity``
(docs/sweep.md).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from cosim.batch.options import BatchOptions, require_extra
from cosim.batch.runner import run_scenarios
from cosim.batch.scenarios import PEDAL, RunStats, check_scenarios
from cosim.batch.sweep import Dimension
from cosim.errors import ConfigurationError
from cosim.study.settings import StudySettings

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "INDEX_LABELS",
    "INDICES",
    "METRIC_LABELS",
    "METRIC_UNITS",
    "MORRIS_LEVELS",
    "SENSITIVITY_METHODS",
    "SHOWN",
    "SensitivityDesign",
    "SensitivityResult",
    "method_of",
    "run_sensitivity",
    "sensitivity_design",
    "sensitivity_indices",
    "sensitivity_table",
]

SENSITIVITY_METHODS = ("sobol", "morris")
"""Sobol first- and total-order indices (variance-based), or Morris elementary effects
(a cheap screen: D + 1 runs per trajectory instead of D + 2 per Sobol sample)."""

METRIC_LABELS = {
    "start_time_s": "start time",
    "engine_speed_drop_rpm": "engine speed drop",
    "max_jerk_mps3": "peak jerk",
}
"""The metrics analysed (columns of the sweep table) and their names in tables and plots."""

METRIC_UNITS = {"start_time_s": "s", "engine_speed_drop_rpm": "r/min", "max_jerk_mps3": "m/s^3"}
"""Units of the metrics (of Morris' mu* and sigma)."""

INDICES = {
    "sobol": ("S1", "S1_conf", "ST", "ST_conf"),
    "morris": ("mu_star", "mu_star_conf", "sigma", "mu"),
}
"""Indices reported per method: Sobol first-order and total-order indices with their 95 %
confidence half-widths; Morris mean |elementary effect| (in the metric's unit) with its
confidence half-width, the effects' standard deviation and their mean."""

SHOWN = {
    "sobol": (("S1", "S1_conf"), ("ST", "ST_conf")),
    "morris": (("mu_star", "mu_star_conf"), ("sigma", None)),
}
"""The two indices tables and bar charts show per method, each with its confidence key."""

INDEX_LABELS = {"mu_star": "mu*"}
"""Names of indices in tables and plots where they differ from the keys."""

MORRIS_LEVELS = 4
"""Grid levels of the Morris trajectories (SALib's default)."""


@dataclass(frozen=True)
class SensitivityDesign:
    """The runs of a sensitivity analysis, as SALib drew them.

    Parameters
    ----------
    method : {"sobol", "morris"}
    dimensions : tuple of Dimension
        The analysed dimensions (a range, or two or more listed values), in order.
    fixed : dict
        Dimensions held at one value, name -> value.
    problem : dict
        SALib's problem (``num_vars``, ``names``, ``bounds``); a dimension of k listed
        values has bounds [0, k] and a draw x picks value ``floor(x)``.
    samples : numpy.ndarray
        SALib's sample matrix, one row per run, one column per analysed dimension.
    seed : int
        Seed of the draws and of the confidence intervals (bootstrap).
    """

    method: str
    dimensions: tuple[Dimension, ...]
    fixed: dict[str, Any]
    problem: dict[str, Any]
    samples: np.ndarray
    seed: int

    def points(self) -> list[dict[str, Any]]:
        """Return the parameter values of each run (analysed and fixed), by name."""
        points = []
        for row in self.samples:
            point = dict(self.fixed)
            for dim, x in zip(self.dimensions, row, strict=True):
                if dim.is_range:
                    point[dim.name] = float(x)
                else:
                    point[dim.name] = dim.values[min(int(x), len(dim.values) - 1)]
            points.append(point)
        return points


def sensitivity_design(
    dimensions: Sequence[Dimension], samples: int, method: str = "sobol", seed: int = 0
) -> SensitivityDesign:
    """Return the runs of a sensitivity analysis.

    Parameters
    ----------
    dimensions : sequence of Dimension
        Ranges and lists are analysed, single values held fixed.
    samples : int
        Sobol: base samples N, a power of 2, giving N (D + 2) runs for D analysed
        dimensions (first and total order, no second order). Morris: trajectories,
        >= 2, giving N (D + 1) runs.
    method : {"sobol", "morris"}
    seed : int

    Raises
    ------
    ConfigurationError
        For a bad method, sample count, dimension or a name given twice.
    """
    require_extra("SALib")
    problems = [p for d in dimensions for p in d.problems()]
    names = [d.name for d in dimensions]
    problems += [
        f"{n}: given more than once" for n in sorted({n for n in names if names.count(n) > 1})
    ]
    analysed = tuple(d for d in dimensions if d.is_range or len(d.values) > 1)
    if method not in SENSITIVITY_METHODS:
        problems.append(f"method must be one of {', '.join(SENSITIVITY_METHODS)}, got {method!r}")
    elif isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        problems.append(f"samples must be an integer >= 2, got {samples!r}")
    elif method == "sobol" and samples & (samples - 1):
        problems.append(
            f"sobol needs samples a power of 2, e.g. {2 ** round(math.log2(samples))}, "
            f"got {samples} (the balance of the Sobol' sequence)"
        )
    if not analysed:
        problems.append("give at least one dimension to analyse: NAME=LO:HI or NAME=A,B,...")
    if problems:
        raise ConfigurationError(problems)
    from SALib.sample import morris, sobol  # lazy: optional extra SALib

    problem = {
        "num_vars": len(analysed),
        "names": [d.name for d in analysed],
        "bounds": [[d.low, d.high] if d.is_range else [0.0, len(d.values)] for d in analysed],
    }
    if method == "sobol":
        matrix = sobol.sample(problem, samples, calc_second_order=False, seed=seed)
    else:
        matrix = morris.sample(problem, samples, num_levels=MORRIS_LEVELS, seed=seed)
    fixed = {d.name: d.values[0] for d in dimensions if d not in analysed}
    return SensitivityDesign(method, analysed, fixed, problem, matrix, seed)


def sensitivity_indices(
    design: SensitivityDesign, outputs: Sequence[float]
) -> dict[str, dict[str, float | None]]:
    """Return the indices of one output of the design's runs, by dimension name.

    Parameters
    ----------
    design : SensitivityDesign
    outputs : sequence of float
        One finite value per run, in the order of ``design.samples``.

    Returns
    -------
    dict
        Dimension name -> index name (:data:`INDICES`) -> value; None where SALib gives
        no number (an output that does not vary).
    """
    from SALib.analyze import morris, sobol  # lazy: optional extra SALib

    y = np.asarray(outputs, dtype=float)
    if y.shape != (len(design.samples),) or not np.all(np.isfinite(y)):
        raise ValueError(f"need {len(design.samples)} finite outputs, got shape {y.shape}")
    with warnings.catch_warnings(), np.errstate(divide="ignore", invalid="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # a constant output: 0 / 0
        if design.method == "sobol":
            found = sobol.analyze(design.problem, y, calc_second_order=False, seed=design.seed)
        else:
            found = morris.analyze(
                design.problem, design.samples, y, num_levels=MORRIS_LEVELS, seed=design.seed
            )
    return {
        name: {key: _number(found[key][i]) for key in INDICES[design.method]}
        for i, name in enumerate(design.problem["names"])
    }


def _number(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class SensitivityResult:
    """A sensitivity analysis of the start metrics.

    Parameters
    ----------
    design : SensitivityDesign
    indices : dict
        Metric -> dimension -> index -> value (:func:`sensitivity_indices`), for each
        metric of :data:`METRIC_LABELS` that every run gave.
    missing : dict
        Metric -> number of runs without a value (failed, or no start within the stop
        time), for the metrics left out of ``indices``.
    runs : pandas.DataFrame
        The runs' table (:func:`cosim.batch.scenarios.table_columns`), by scenario.
    stats : RunStats
    """

    design: SensitivityDesign
    indices: dict[str, dict[str, dict[str, float | None]]]
    missing: dict[str, int]
    runs: pd.DataFrame
    stats: RunStats

    def to_json(self) -> str:
        """Return ``{metric: {param: {"S1": .., "ST": .., ...}}}`` as JSON text."""
        return json.dumps(self.indices, indent=2)


def run_sensitivity(
    dimensions: Sequence[Dimension],
    *,
    samples: int,
    method: str = "sobol",
    seed: int = 0,
    settings: StudySettings | None = None,
    options: BatchOptions | None = None,
) -> SensitivityResult:
    """Run a global sensitivity analysis of the start metrics on dask.distributed.

    The pedal is one of the dimensions or :data:`cosim.batch.scenarios.DEFAULT_PEDAL`. Every
    run's parameters are checked before any run. A script that calls this needs
    ``if __name__ == "__main__":`` (spawned workers).

    Parameters
    ----------
    dimensions : sequence of Dimension
        See :func:`sensitivity_design`.
    samples, method, seed
        See :func:`sensitivity_design`.
    settings : StudySettings or None
        Run length, macro step, algorithm; None: ``StudySettings.coupled()`` (the coupling
        step).
    options : BatchOptions or None
        As for :func:`cosim.batch.runner.run_scenarios`; ``out`` keeps the runs' table.

    Returns
    -------
    SensitivityResult
    """
    design = sensitivity_design(dimensions, samples, method, seed)
    scenarios = check_scenarios(design.points())
    names = [d.name for d in dimensions]
    columns = (PEDAL, *(n for n in names if n != PEDAL))
    runs, stats = run_scenarios(
        scenarios, settings or StudySettings.coupled(), names=columns, options=options
    )
    indices, missing = {}, {}
    for metric in METRIC_LABELS:
        values = runs[metric].to_numpy(dtype=float)
        if np.all(np.isfinite(values)):
            indices[metric] = sensitivity_indices(design, values)
        else:
            missing[metric] = int(np.sum(~np.isfinite(values)))
    return SensitivityResult(design, indices, missing, runs, stats)


def method_of(indices: Mapping[str, Mapping[str, Mapping[str, float | None]]]) -> str:
    """Return the method ("sobol" or "morris") whose indices these are."""
    for by_param in indices.values():
        for values in by_param.values():
            return "sobol" if "S1" in values else "morris"
    return "sobol"


def sensitivity_table(indices: Mapping[str, Mapping[str, Mapping[str, float | None]]]) -> str:
    """Return the indices as a Markdown table: a row per parameter, two columns per metric.

    Sobol: S1 and ST with their 95 % confidence half-widths; Morris: mu* (with its
    half-width) and sigma, in the metric's unit. Two decimals, three digits from 10 up.
    """
    metrics = list(indices)
    params = list(next(iter(indices.values()))) if indices else []
    method = method_of(indices)
    keys = SHOWN[method]
    head = ["parameter"]
    for metric in metrics:
        label = METRIC_LABELS.get(metric, metric)
        unit = f" [{METRIC_UNITS.get(metric, '?')}]" if method == "morris" else ""
        head += [f"{label} {INDEX_LABELS.get(key, key)}{unit}" for key, _ in keys]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for param in params:
        cells = [f"`{param}`"]
        for metric in metrics:
            values = indices[metric][param]
            cells += [_cell(values[key], values.get(conf) if conf else None) for key, conf in keys]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _cell(value: float | None, conf: float | None) -> str:
    if value is None:
        return "-"
    return f"{_fmt(value)} ± {_fmt(conf)}" if conf is not None else _fmt(value)


def _fmt(value: float) -> str:
    text = f"{value:.3g}" if abs(value) >= 10 else f"{value:.2f}"
    return "0.00" if text == "-0.00" else text
