"""The study as a command: run it (or an SSP archive), write the results folder, report."""

from __future__ import annotations

import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

from cosim.engine.master import simulate
from cosim.engine.system import CONTROLLER, PEDAL, STUDY_INSTANCES
from cosim.errors import ConfigurationError
from cosim.exchange.ssp import open_system
from cosim.study.locate import find_fmus
from cosim.study.metrics import start_metrics
from cosim.study.overrides import Overrides, check_overrides
from cosim.study.plots import study_figures
from cosim.study.profiles import pedal_profile, profile_of, profile_tag, study_step
from cosim.study.provenance import provenance
from cosim.study.results import ResultsFolder, column_units
from cosim.study.runs import _run_start, archive_pedal, check_pedals, run_to_stall
from cosim.study.settings import PAPER_PEDALS, StudyResult, StudySettings
from cosim.study.strategies import strategy_name
from cosim.study.tables import JSON_SCHEMA_VERSION, comparison_table, json_rows

__all__ = [
    "report_archive",
    "run_file_name",
    "simulate_study",
    "study_report",
]


def run_file_name(pedal: float, tag: str = "") -> str:
    """Return the CSV name of a run: ``start_pedal25.csv``, ``start_pedal33.1.csv``, ...

    A run whose pedal profile is not the study's step has its :func:`profile_tag` after
    the pedal: ``start_pedal50_ramp0to60.csv``.
    """
    return f"start_pedal{100 * pedal:.10g}{f'_{tag}' if tag else ''}.csv"


def simulate_study(
    pedals: Sequence[float] = PAPER_PEDALS,
    *,
    out_dir: str | Path = "results",
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    plots: bool = True,
    overrides: Overrides | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[StudyResult]:
    """Run the study and write its results.

    Writes into ``out_dir`` (a :class:`cosim.study.results.ResultsFolder`: each run's files
    replace the last run's as one set, once all are written): per pedal
    :func:`run_file_name` (FMPy CSV, every output in SI units; a pedal profile other than
    the study's step named by its :func:`profile_tag`) with its ``.units.json`` sidecar,
    ``metrics.json`` (:func:`json_rows`), ``provenance.json`` (their ``provenance``), and
    with ``plots`` the figures of :func:`cosim.study.plots.study_figures` as ``<stem>.png``.

    Parameters
    ----------
    pedals : sequence of float within [0, 1]
        Pedal openings, each once.
    out_dir : path
        Results folder (created with its parents).
    fmu_dir : path or None
        Folder holding the three FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
    plots : bool
        Also write the figures.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).
    progress : callable or None
        Called with one line after each start, e.g. ``"[2/3] pedal 50 %: 0.72 s"``.

    Returns
    -------
    list of StudyResult
    """
    checked, changes = check_pedals(pedals), check_overrides(overrides)
    settings = settings or StudySettings()
    trace = settings.pedal_trace
    profiles = [profile_of(study_step(p), changes.get(PEDAL, {}), trace) for p in checked]
    names = [run_file_name(p, profile_tag(p, *f)) for p, f in zip(checked, profiles, strict=True)]
    doubles = sorted({n for n in names if names.count(n) > 1})
    if doubles:
        raise ConfigurationError([f"each pedal opening once: {', '.join(doubles)} twice"])
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    folder = ResultsFolder(out_dir)
    results = []
    for k, pedal in enumerate(checked, 1):
        began = time.perf_counter()
        results.append(_run_start(fmus, pedal, settings, changes, None))
        if progress is not None:
            took = time.perf_counter() - began
            progress(f"[{k}/{len(checked)}] {results[-1].label}: {took:.2f} s")
    instances = {instance: fmus[model] for instance, model in STUDY_INSTANCES.items()}
    units = column_units(instances, results[0].recording.dtype.names[1:])
    for name, res in zip(names, results, strict=True):
        folder.write_csv(name, res.recording, units)
    rows = json_rows(*_columns(results))
    folder.write_json("metrics.json", rows)
    folder.write_json("provenance.json", results[0].provenance)
    if plots:
        for stem, figure in study_figures(results).items():
            folder.save_figure(f"{stem}.png", figure)
    folder.commit()
    return results


def _columns(results: Sequence[StudyResult]) -> tuple[list, list, list]:
    """Return the metrics, provenances and recordings of `results` (:func:`json_rows`)."""
    return (
        [r.metrics for r in results],
        [r.provenance for r in results],
        [r.recording for r in results],
    )


def study_report(
    pedals: Sequence[float] | None = None,
    *,
    out_dir: str | Path = "results",
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    plots: bool = True,
    as_json: bool = False,
    overrides: Overrides | None = None,
    progress: Callable[[str], None] | None = None,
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
        Return a JSON list (one object per pedal, :func:`json_rows`) instead of the
        paper-vs-simulation table.
    overrides : mapping or None
        FMU parameter values for every run (see :func:`run_start`).
    progress : callable or None
        See :func:`simulate_study`.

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
        progress=progress,
    )
    metrics = [r.metrics for r in results]
    if as_json:
        return json.dumps(json_rows(*_columns(results)), indent=2)
    written = "time series, metrics.json and figures" if plots else "time series and metrics.json"
    return f"{comparison_table(metrics)}\n({written} in {out_dir})"


def report_archive(
    path: str | os.PathLike,
    out_dir: str | os.PathLike = "results",
    *,
    stop_time_s: float | None = None,
    step_size_s: float | None = None,
    algorithm: str | None = None,
    plots: bool = True,
    as_json: bool = False,
) -> str:
    """Run an ``.ssp`` / ``.ssd`` with our master, write its results, return the report.

    Writes ``<archive stem>.csv`` (every output) with its units sidecar. When the archive
    is the study's (``hmcvt export-ssp``: the instances ``pedal``, ``controller``, ``plant``
    of our three FMUs and a step profile of the pedal), also ``metrics.json`` and the
    figures, and the report is the paper-vs-simulation table (or its JSON rows), as for
    ``hmcvt simulate``. A stall of the plant's engine ends the run there: an outcome
    (:func:`cosim.study.runs.run_to_stall`).

    Parameters
    ----------
    path : path
        The archive (untrusted: extracted safely into a temporary folder).
    out_dir : path
        Results folder (:class:`cosim.study.results.ResultsFolder`).
    stop_time_s, step_size_s : float or None
        Replace the archive's stop time and macro step [s]; None keeps them.
    algorithm : {"gauss-seidel", "jacobi"} or None
        None: the study's default (:class:`cosim.study.settings.StudySettings`).
    plots : bool
        Write the figures of a study archive.
    as_json : bool
        Return JSON instead of text.

    Returns
    -------
    str
    """
    algorithm = StudySettings.from_options(algorithm=algorithm).algorithm
    with tempfile.TemporaryDirectory(prefix="hmcvt_ssp_") as tmp:
        system = open_system(path, tmp)
        changes = {"stop_time_s": stop_time_s, "step_size_s": step_size_s}
        experiment = replace(
            system.experiment, **{k: v for k, v in changes.items() if v is not None}
        )
        system = replace(system, experiment=experiment)
        recording, stall = run_to_stall(simulate, system, algorithm)
        fmus = {c.name: Path(c.fmu) for c in system.components}
        units = column_units(fmus, recording.dtype.names[1:])
        made = provenance(system)  # the FMUs' build keys: read while they are extracted
        study = archive_pedal(system)
        if study is not None:
            controller = system.component(CONTROLLER).parameters
            strategy = strategy_name(
                check_overrides({f"{CONTROLLER}.{k}": v for k, v in controller.items()})
            )
    folder = ResultsFolder(out_dir)
    csv = folder.write_csv(f"{Path(path).stem}.csv", recording, units)
    folder.write_json("provenance.json", made)
    info = {"schema_version": JSON_SCHEMA_VERSION, "csv": str(csv), "rows": len(recording)}
    info |= {"columns": list(recording.dtype.names), "provenance": made}
    if study is None:
        folder.commit()
        stalled = math.isfinite(stall)
        info |= {"stalled": stalled, "stall_time_s": stall if stalled else None}
        if as_json:
            return json.dumps(info, indent=2)
        note = f"; the plant's engine stalled at {stall:.2f} s" if stalled else ""
        return f"{info['rows']} rows written to {csv}{note}"
    profile, parameters = pedal_profile(system)
    metrics = [
        start_metrics(
            recording,
            *study,
            strategy,
            stall,
            pedal_profile=profile,
            pedal_profile_parameters=parameters,
        )
    ]
    rows = json_rows(metrics, [made], [recording])
    folder.write_json("metrics.json", rows)
    if plots:
        label = f"pedal {100 * study[0]:g} %"
        for stem, figure in study_figures([(label, recording)]).items():
            folder.save_figure(f"{stem}.png", figure)
    folder.commit()
    if as_json:
        return json.dumps(rows, indent=2)
    written = "time series, metrics.json and figures" if plots else "time series and metrics.json"
    return f"{comparison_table(metrics)}\n({written} in {out_dir})"
