"""Figures of batch studies: a metric against one or two parameters, sensitivity bar charts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cosim.batch.scenarios import PEDAL
from cosim.batch.sensitivity import INDEX_LABELS, METRIC_LABELS, SHOWN, method_of
from cosim.engine.system import STUDY_INSTANCES
from cosim.errors import ConfigurationError
from fmus.models import adapter_class

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["column_label", "plot_sensitivity", "plot_sweep"]

_UNITS = {"_rpm": "r/min", "_mps3": "m/s^3", "_mpa": "MPa", "_s": "s"}
_MAX_LINES = 8  # a second parameter with more distinct values is shown as colour


def column_label(name: str) -> str:
    """Return an axis label with its unit for a column of a sweep table.

    A metric column carries its unit in its name (``engine_speed_drop_rpm`` ->
    ``engine speed drop [r/min]``); an FMU parameter ``component.variable`` takes the SI
    unit of its declaration (``plant.vehicle_drawbar_force [N]``).
    """
    if name == PEDAL:
        return "pedal opening [1]"
    component, dot, variable = name.partition(".")
    if dot:
        return f"{name} [{_parameter_unit(component, variable)}]"
    for suffix, unit in _UNITS.items():
        if name.endswith(suffix):
            return f"{METRIC_LABELS.get(name, name[: -len(suffix)].replace('_', ' '))} [{unit}]"
    return name.replace("_", " ")


def _parameter_unit(component: str, variable: str) -> str:
    if component not in STUDY_INSTANCES:
        return "?"
    slave = adapter_class(STUDY_INSTANCES[component])(instance_name=component)
    ports = {p.name: p for p in slave.variables}
    return ports[variable].unit if variable in ports else "?"


def plot_sweep(table: pd.DataFrame, metric: str, x: str, y: str | None = None) -> Figure:
    """Plot a metric of a sweep against one parameter, or two.

    Parameters
    ----------
    table : pandas.DataFrame
        A sweep's table (:func:`cosim.batch.sweep.run_sweep`,
        :func:`cosim.batch.table.read_table`).
    metric : str
        A metric column, e.g. ``engine_speed_drop_rpm``.
    x : str
        The parameter column on the horizontal axis.
    y : str or None
        A second parameter: one line per value when it has at most 8 distinct values,
        else the points coloured by the metric (a colour bar) over ``x`` and ``y``.

    Returns
    -------
    matplotlib.figure.Figure
        Failed runs (an ``error``) are left out and counted in the title.

    Raises
    ------
    ConfigurationError
        If a column is not in the table.
    """
    unknown = [c for c in (metric, x, y) if c is not None and c not in table.columns]
    if unknown:
        raise ConfigurationError(
            [f"no column {c!r} in the table; it has: {', '.join(table.columns)}" for c in unknown]
        )
    ok = table[table["error"] == ""] if "error" in table.columns else table
    fig = Figure(figsize=(7.0, 4.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    if y is not None and ok[y].nunique() > _MAX_LINES:
        points = ax.scatter(ok[x], ok[y], c=ok[metric], cmap="viridis", s=18)
        fig.colorbar(points, ax=ax, label=column_label(metric))
        ax.set_ylabel(column_label(y))
    else:
        groups = [(None, ok)] if y is None else list(ok.groupby(y, sort=True))
        for value, group in groups:
            group = group.sort_values(x)
            style = "o-" if group[x].is_unique else "o"
            label = None if value is None else f"{y} = {value:g}"
            ax.plot(group[x], group[metric], style, markersize=4, label=label)
        ax.set_ylabel(column_label(metric))
        if y is not None:
            ax.legend(fontsize=8)
    ax.set_xlabel(column_label(x))
    failed = len(table) - len(ok)
    title = f"{METRIC_LABELS.get(metric, metric)} over {len(ok)} runs"
    ax.set_title(title + (f" ({failed} failed, not shown)" if failed else ""))
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def plot_sensitivity(indices: Mapping[str, Mapping[str, Mapping[str, float | None]]]) -> Figure:
    """Plot sensitivity indices as bar charts, one panel per metric.

    Parameters
    ----------
    indices : mapping
        Metric -> parameter -> index -> value
        (:attr:`cosim.batch.sensitivity.SensitivityResult.indices`).

    Returns
    -------
    matplotlib.figure.Figure
        Sobol: S1 and ST per parameter with their 95 % confidence half-widths; Morris:
        mu* (with its half-width) and sigma, in the metric's unit.
    """
    metrics = list(indices)
    params = list(next(iter(indices.values()))) if metrics else []
    sobol = method_of(indices) == "sobol"
    bars = SHOWN[method_of(indices)]
    fig = Figure(figsize=(4.0 * max(1, len(metrics)), 0.5 * len(params) + 1.6))
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(1, max(1, len(metrics)), sharey=True))
    rows = np.arange(len(params))
    for ax, metric in zip(axes, metrics, strict=False):
        for k, (key, conf) in enumerate(bars):
            values = [indices[metric][p][key] for p in params]
            errors = [indices[metric][p][conf] for p in params] if conf else None
            ax.barh(
                rows + (0.2 if k else -0.2),
                [np.nan if v is None else v for v in values],
                height=0.4,
                xerr=None if errors is None else [np.nan if e is None else e for e in errors],
                label=INDEX_LABELS.get(key, key),
                capsize=2,
            )
        label = METRIC_LABELS.get(metric, metric)
        ax.set_title(label)
        ax.set_xlabel("index [1]" if sobol else column_label(metric).replace(label, "effect"))
        ax.grid(True, axis="x", alpha=0.3)
        if sobol:
            ax.set_xlim(left=min(0.0, ax.get_xlim()[0]))
    axes[0].set_yticks(rows, params, fontsize=8)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig
