"""What ``hmcvt sweep`` and ``hmcvt sensitivity`` print: a summary line, failures, indices."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from cosim.batch.options import BatchOptions
from cosim.batch.plots import plot_sensitivity
from cosim.batch.runner import run_scenarios
from cosim.batch.scenarios import RunStats
from cosim.batch.sensitivity import run_sensitivity, sensitivity_table
from cosim.batch.sweep import Dimension, SweepSpec
from cosim.study.settings import StudySettings

__all__ = ["failure_lines", "run_summary", "sensitivity_report", "sweep_report"]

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


def sweep_report(spec: SweepSpec, options: BatchOptions | None = None) -> tuple[str, list[str]]:
    """Run a batch study; return the ``hmcvt sweep`` summary line and failures.

    Parameters as for :func:`cosim.batch.sweep.run_sweep`.

    Returns
    -------
    summary : str
        The line :func:`run_summary` (the count of failed scenarios in it).
    failures : list of str
        One line per distinct error of the failed scenarios, with their number (empty:
        none failed; :func:`failure_lines`).
    """
    options = options or BatchOptions()
    _, stats = run_scenarios(spec.scenarios(), spec.settings, names=spec.names, options=options)
    return run_summary(stats, options.out), failure_lines(stats)


def sensitivity_report(
    dimensions: Sequence[Dimension],
    *,
    samples: int,
    method: str = "sobol",
    seed: int = 0,
    settings: StudySettings | None = None,
    options: BatchOptions | None = None,
    as_json: bool = False,
    plot: str | Path | None = None,
) -> tuple[str, list[str]]:
    """Run a sensitivity analysis; return the ``hmcvt sensitivity`` output and notes.

    Parameters
    ----------
    dimensions, samples, method, seed, settings, options
        See :func:`cosim.batch.sensitivity.run_sensitivity`.
    as_json : bool
        Return the indices as JSON
        (:meth:`cosim.batch.sensitivity.SensitivityResult.to_json`) instead of the table
        and the run summary.
    plot : path or None
        Also write the bar chart (:func:`cosim.batch.plots.plot_sensitivity`) there.

    Returns
    -------
    text : str
    notes : list of str
        One per distinct error of the failed runs (:func:`failure_lines`), then one per
        metric that could not be analysed (empty when all were).
    """
    options = options or BatchOptions()
    result = run_sensitivity(
        dimensions, samples=samples, method=method, seed=seed, settings=settings, options=options
    )
    notes = failure_lines(result.stats) + [
        f"{metric} not analysed: {n} of {len(result.runs)} runs gave no value (failed, or no "
        "start within the stop time; the error column of --out says why)"
        for metric, n in result.missing.items()
    ]
    if plot is not None and result.indices:
        plot_sensitivity(result.indices).savefig(plot, dpi=110)
    if as_json:
        return result.to_json(), notes
    summary = run_summary(result.stats, options.out)
    runs = f"{result.design.method}, {len(result.runs)} runs"
    return f"{sensitivity_table(result.indices)}\n({runs}; {summary})", notes
