"""Batch studies of the start: grids and Monte Carlo samples over the pedal and FMU parameters.

A study is a list of :class:`Dimension` (the pedal or an FMU parameter ``component.variable``
with its values or its range) and, for Monte Carlo, a number of samples; every scenario is a
full co-simulation of the three FMUs (:func:`cosim.study.runs.run_start`), run on
dask.distributed (:func:`cosim.batch.runner.run_scenarios`), and gives one row of the result
table (:func:`run_sweep`). The command is ``hmcvt sweep`` (docs/sweep.md).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cosim.batch.options import BatchOptions, read_toml
from cosim.batch.runner import run_scenarios
from cosim.batch.scenarios import (
    DEFAULT_PEDAL,
    PEDAL,
    ParameterValue,
    Scenario,
    check_scenarios,
)
from cosim.errors import ConfigurationError
from cosim.study.settings import StudySettings
from cosim.study.strategies import STRATEGY_PARAMETER, strategies, strategy_override

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "METHODS",
    "STRATEGY",
    "Dimension",
    "SweepSpec",
    "load_study",
    "parse_param",
    "run_sweep",
    "strategy_dimension",
]

METHODS = ("random", "lhs")
"""Monte Carlo sampling: independent uniform samples, or a Latin hypercube (scipy.stats.qmc)."""


@dataclass(frozen=True)
class Dimension:
    """One quantity a study varies: the pedal or an FMU parameter.

    Parameters
    ----------
    name : str
        ``"pedal"`` (:data:`PEDAL`) or ``"component.variable"`` (an FMU parameter,
        :func:`cosim.study.overrides.check_overrides`), values in the parameter's SI unit.
    values : tuple
        The values a grid runs (each one, crossed with the other dimensions) or Monte Carlo
        and sensitivity draw from (uniformly); one value: fixed. Empty for a range.
    low, high : float or None
        A range, low < high: sampled uniformly (``samples``); None for listed values.
    """

    name: str
    values: tuple[ParameterValue, ...] = ()
    low: float | None = None
    high: float | None = None

    @property
    def is_range(self) -> bool:
        """Whether the dimension is a range to sample (else listed values)."""
        return not self.values

    def problems(self) -> list[str]:
        """Return what is wrong with the dimension (empty if nothing)."""
        found = []
        name, dot, variable = self.name.partition(".")
        if self.name != PEDAL and not (name and dot and variable):
            found.append(
                f"{self.name!r}: a dimension is named {PEDAL} or component.variable "
                "(e.g. plant.vehicle_drawbar_force)"
            )
        if self.values and (self.low is not None or self.high is not None):
            found.append(f"{self.name}: give values or a range, not both")
        elif self.is_range:
            bounds = (self.low, self.high)
            if not all(_is_number(b) and math.isfinite(b) for b in bounds):
                found.append(f"{self.name}: a range needs finite numbers, got {bounds}")
            elif not self.low < self.high:
                found.append(f"{self.name}: a range needs low < high, got {self.low}:{self.high}")
        return found


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def parse_param(text: str) -> Dimension:
    """Return the dimension of a ``--param`` value.

    ``NAME=LO:HI:N`` is a grid of N >= 2 equally spaced values from LO to HI;
    ``NAME=LO:HI`` a range to sample (Monte Carlo, sensitivity); ``NAME=A,B,C`` a list of
    values (numbers or words, parsed as the FMU parameter's type); ``NAME=V`` one fixed value.

    Raises
    ------
    ConfigurationError
        Naming the text and the forms allowed.
    """
    name, eq, spec = (part.strip() for part in str(text).partition("="))
    forms = "NAME=LO:HI:N (grid), NAME=LO:HI (range to sample), NAME=A,B,... or NAME=V"
    if not (eq and name and spec):
        raise ConfigurationError([f"--param takes {forms}, got {text!r}"])
    if ":" in spec:
        parts = [p.strip() for p in spec.split(":")]
        try:
            low, high = float(parts[0]), float(parts[1])
            points = int(parts[2]) if len(parts) == 3 else None
            if len(parts) > 3:
                raise ValueError
        except (ValueError, IndexError):
            raise ConfigurationError(
                [f"--param {text!r}: LO and HI must be numbers and N an integer; {forms}"]
            ) from None
        if points is None:
            dim = Dimension(name, low=low, high=high)
        elif points < 2 or not low < high:
            raise ConfigurationError([f"--param {text!r}: a grid LO:HI:N needs LO < HI and N >= 2"])
        else:
            dim = Dimension(name, tuple(float(v) for v in np.linspace(low, high, points)))
    else:
        values = tuple(v.strip() for v in spec.split(","))
        if not all(values):
            raise ConfigurationError([f"--param {text!r}: an empty value in the list; {forms}"])
        dim = Dimension(name, values)
    if dim.problems():
        raise ConfigurationError(dim.problems())
    return dim


STRATEGY = "strategy"
"""The study-file key (and option) of the controller strategies, swept by name."""

_TOML_KEYS = {
    PEDAL: "list of pedal openings within [0, 1]",
    STRATEGY: f"list of controller strategies ({', '.join(strategies())})",
    "parameters": "table of component.variable = values",
    "samples": "number of Monte Carlo samples",
    "method": f"one of {', '.join(METHODS)}",
    "seed": "integer seed of the samples",
    "stop_time": 'run length [s] (the limit with until = "complete")',
    "step": 'macro step [s] or "coupling"',
    "until": 'how each run ends: "time" or "complete"',
}


@dataclass(frozen=True)
class SweepSpec:
    """A batch study: the dimensions, the samples, the run settings.

    The scenarios are every combination of the listed values of the dimensions (the pedal
    first, then the parameters in order; :data:`cosim.batch.scenarios.DEFAULT_PEDAL` if the
    pedal is not one of them), each crossed with ``samples`` draws of the ranges when there
    are ranges.

    Parameters
    ----------
    dimensions : tuple of Dimension
        Each name once.
    samples : int or None, >= 1
        Monte Carlo draws of the ranges; required with ranges, refused without.
    method : {"random", "lhs"}
        How the ranges are drawn (:data:`METHODS`).
    seed : int
        Seed of the draws: the same study gives the same scenarios (``--resume`` needs it).
    settings : StudySettings
        Run length, macro step, algorithm of every run.

    Raises
    ------
    ConfigurationError
        Listing every problem.
    """

    dimensions: tuple[Dimension, ...]
    samples: int | None = None
    method: str = "lhs"
    seed: int = 0
    settings: StudySettings = field(default_factory=StudySettings.coupled)

    def __post_init__(self) -> None:
        object.__setattr__(self, "dimensions", tuple(self.dimensions))
        found = [p for d in self.dimensions for p in d.problems()]
        names = [d.name for d in self.dimensions]
        twice = sorted({n for n in names if names.count(n) > 1})
        found += [f"{n}: given more than once" for n in twice]
        ranges = [d.name for d in self.dimensions if d.is_range]
        samples = self.samples
        if samples is not None and (
            isinstance(samples, bool) or not isinstance(samples, int) or samples < 1
        ):
            found.append(f"samples must be an integer >= 1, got {self.samples!r}")
        elif ranges and self.samples is None:
            found.append(
                f"{', '.join(ranges)}: a range LO:HI is sampled: give the number of samples "
                "(--samples N), or a grid LO:HI:N"
            )
        elif self.samples is not None and not ranges:
            found.append("samples need at least one range to draw (NAME=LO:HI)")
        if self.method not in METHODS:
            found.append(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            found.append(f"seed must be an integer, got {self.seed!r}")
        if found:
            raise ConfigurationError(found)

    @classmethod
    def from_options(
        cls,
        study: str | Path | None = None,
        *,
        pedals: Sequence[float] | None = None,
        strategies: Sequence[str] | None = None,
        params: Sequence[str] = (),
        samples: int | None = None,
        method: str | None = None,
        seed: int | None = None,
        stop_time_s: float | None = None,
        step_size_s: float | str | None = None,
        until: str | None = None,
    ) -> SweepSpec:
        """Return the study of a study file and command-line options.

        The options win over the file: ``pedals`` replaces its pedal openings,
        ``strategies`` its controller strategies (:func:`strategy_dimension`), each
        ``params`` item (:func:`parse_param`) replaces or adds a dimension, the others
        replace the file's value; None keeps it (or the default).
        """
        base = load_study(study) if study is not None else cls(())
        dims = {d.name: d for d in base.dimensions}
        if pedals is not None:
            dims[PEDAL] = Dimension(PEDAL, tuple(pedals))
        if strategies is not None:
            dims[STRATEGY_PARAMETER] = strategy_dimension(strategies)
        for item in params:
            dim = parse_param(item)
            if dim.name == PEDAL and pedals is not None:
                raise ConfigurationError(["give the pedal once: --pedal or --param pedal=..."])
            if dim.name == STRATEGY_PARAMETER and strategies is not None:
                raise ConfigurationError(
                    [f"give the strategy once: --strategy or --param {STRATEGY_PARAMETER}=..."]
                )
            dims[dim.name] = dim
        given = {"stop_time_s": stop_time_s, "step_size_s": step_size_s, "until": until}
        settings = dataclasses.replace(
            base.settings, **{k: v for k, v in given.items() if v is not None}
        )
        return cls(
            tuple(dims.values()),
            samples=base.samples if samples is None else samples,
            method=base.method if method is None else method,
            seed=base.seed if seed is None else seed,
            settings=settings,
        )

    @property
    def names(self) -> tuple[str, ...]:
        """Return the parameter columns of the rows: ``pedal`` first, then the others."""
        return (PEDAL, *(d.name for d in self.dimensions if d.name != PEDAL))

    def scenarios(self) -> list[Scenario]:
        """Return the study's scenarios, their parameters checked as the FMUs check them.

        Raises
        ------
        ConfigurationError
            Naming each refused value and its scenario
            (:func:`cosim.batch.scenarios.check_scenarios`).
        """
        dims = {d.name: d for d in self.dimensions}
        pedal = dims.pop(PEDAL, Dimension(PEDAL, (DEFAULT_PEDAL,)))
        ordered = [pedal, *dims.values()]
        listed = [d for d in ordered if not d.is_range]
        ranges = [d for d in ordered if d.is_range]
        draws: list[dict[str, float]] = [{}]
        if ranges:
            unit = _unit_samples(self.samples, len(ranges), self.method, self.seed)
            lows = np.array([d.low for d in ranges])
            values = lows + unit * (np.array([d.high for d in ranges]) - lows)
            draws = [{d.name: float(v) for d, v in zip(ranges, row, strict=True)} for row in values]
        raw = []
        for combo in itertools.product(*(d.values for d in listed)):
            fixed = dict(zip((d.name for d in listed), combo, strict=True))
            for draw in draws:
                point = {**fixed, **draw}
                raw.append({name: point[name] for name in self.names})
        return check_scenarios(raw)


def _unit_samples(n: int, d: int, method: str, seed: int) -> np.ndarray:
    """Return ``n`` draws in the unit cube [0, 1)^d: uniform or a Latin hypercube."""
    rng = np.random.default_rng(seed)
    if method == "random":
        return rng.random((n, d))
    # lazy: start-up time (`hmcvt --help` imports this module; scipy.stats is slow to load)
    from scipy.stats import qmc

    return qmc.LatinHypercube(d, rng=rng).random(n)


def load_study(path: str | Path) -> SweepSpec:
    """Return the study of a TOML study file.

    Top-level keys: ``pedal`` (list), ``strategy`` (list of names), ``samples``,
    ``method``, ``seed``, ``stop_time`` [s], ``step`` [s] and the table ``[parameters]``,
    whose entries are
    ``"component.variable" = V`` (fixed), ``[A, B, ...]`` (listed values),
    ``{low = LO, high = HI, points = N}`` (grid) or ``{low = LO, high = HI}`` (range).
    docs/sweep.md has an example.

    Raises
    ------
    ConfigurationError
        For a missing or unreadable file, bad TOML, an unknown key or a bad value, naming
        the file and the key.
    """
    path = Path(path)
    data = read_toml(path, "study file")
    problems = [
        f"{path}: unknown key {key!r}; allowed: {', '.join(_TOML_KEYS)}"
        for key in data
        if key not in _TOML_KEYS
    ]
    dims = []
    if PEDAL in data:
        pedal = data[PEDAL]
        dims.append(Dimension(PEDAL, tuple(pedal) if isinstance(pedal, list) else (pedal,)))
    if STRATEGY in data:
        names = data[STRATEGY]
        try:
            dims.append(strategy_dimension(names if isinstance(names, list) else [names]))
        except ConfigurationError as err:
            problems += [f"{path}: {STRATEGY}: {p}" for p in err.problems]
    parameters = data.get("parameters", {})
    if not isinstance(parameters, dict):
        problems.append(f"{path}: [parameters] must be a table, got {parameters!r}")
        parameters = {}
    if STRATEGY in data and STRATEGY_PARAMETER in parameters:
        problems.append(f"{path}: give the strategy once: {STRATEGY} or {STRATEGY_PARAMETER}")
    for name, value in parameters.items():
        try:
            dims.append(_toml_dimension(name, value))
        except ConfigurationError as err:
            problems += [f"{path}: {p}" for p in err.problems]
    settings = {
        "stop_time_s": data.get("stop_time"),
        "step_size_s": data.get("step"),
        "until": data.get("until"),
    }
    options = {k: data[k] for k in ("samples", "method", "seed") if k in data}
    if problems:
        raise ConfigurationError(problems)
    try:
        return SweepSpec(tuple(dims), settings=StudySettings.coupled(**settings), **options)
    except ConfigurationError as err:
        raise ConfigurationError([f"{path}: {p}" for p in err.problems]) from err


def strategy_dimension(names: Sequence[str]) -> Dimension:
    """Return the controller strategies ``names`` as the dimension of their FMU parameter.

    The rows hold the parameter's codes (``controller.control_strategy``, those of
    :data:`fuzzy_ctrl.strategies.STRATEGIES`), as they hold every FMU parameter.

    Raises
    ------
    ConfigurationError
        For an empty list or an unknown name (the known ones are named).
    """
    if not names:
        raise ConfigurationError(["give at least one strategy"])
    codes = [strategy_override(str(name))[STRATEGY_PARAMETER] for name in names]
    return Dimension(STRATEGY_PARAMETER, tuple(dict.fromkeys(codes)))


def _toml_dimension(name: str, value: object) -> Dimension:
    if isinstance(value, list):
        dim = Dimension(name, tuple(value))
        if not value:
            raise ConfigurationError([f"{name}: an empty list of values"])
    elif isinstance(value, dict):
        extra = sorted(set(value) - {"low", "high", "points"})
        if extra or not {"low", "high"} <= set(value):
            raise ConfigurationError(
                [f"{name}: a table takes low, high and optionally points, got {value!r}"]
            )
        points = value.get("points")
        low, high = value["low"], value["high"]
        if points is None:
            dim = Dimension(name, low=low, high=high)
        elif isinstance(points, int) and points >= 2 and _is_number(low) and _is_number(high):
            dim = Dimension(name, tuple(float(v) for v in np.linspace(low, high, points)))
            if not low < high:
                raise ConfigurationError([f"{name}: a grid needs low < high, got {value!r}"])
        else:
            raise ConfigurationError(
                [f"{name}: a grid needs numbers low < high and points >= 2, got {value!r}"]
            )
    else:
        dim = Dimension(name, (value,))
    if dim.problems():
        raise ConfigurationError(dim.problems())
    return dim


def run_sweep(spec: SweepSpec, options: BatchOptions | None = None) -> pd.DataFrame:
    """Run a batch study on dask.distributed and return its table.

    Every scenario's parameters are checked before any run (a bad value raises
    :class:`ConfigurationError`); a failing run (an engine stall, an FMU error) gives a row
    with its ``error`` and the others go on; the scenarios of a lost worker are run again
    by Dask. A script that calls this needs ``if __name__ == "__main__":`` (the local
    cluster's workers are spawned processes).

    Parameters
    ----------
    spec : SweepSpec
    options : BatchOptions or None
        The FMUs, the output file, resume, the cluster, the progress bar
        (:func:`cosim.batch.runner.run_scenarios`).

    Returns
    -------
    pandas.DataFrame
        One row per scenario (:func:`cosim.batch.scenarios.table_columns`), by scenario.

    Raises
    ------
    ConfigurationError
        For a bad study, before anything runs.
    SweepInterrupted
        On Ctrl-C; the finished rows are in ``options.out`` (run again with ``resume``).
    """
    table, _ = run_scenarios(spec.scenarios(), spec.settings, names=spec.names, options=options)
    return table
