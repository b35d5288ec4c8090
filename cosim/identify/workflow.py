"""The five steps end to end: bench through the FMUs or a user's files, report, files.

:func:`identify_bench` acquires step tests of the plant FMU on the simulated bench
(:mod:`cosim.identify.bench`), :func:`identify_files` reads a user's CSV files; both
pre-treat, select, estimate and check (:func:`cosim.identify.identify`) and return an
:class:`cosim.identify.identification.Identification`, which compares the result with
paper eq. 9 and writes the data, the model, a parameter file for the plant's identified
mode and the figure; :func:`identify_report` formats the ``hmcvt identify`` report.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from cosim.engine.system import PLANT
from cosim.errors import ConfigurationError, IdentificationError
from cosim.identify.bench import BenchConditions, bench_plant_parameters, run_bench
from cosim.identify.data import UNIFORM_RTOL, StepTest, load_csv
from cosim.identify.identification import DataSource, Identification
from cosim.identify.pretreat import lowpass, remove_offsets, resample
from cosim.identify.select import identify
from cosim.identify.structures import Structure
from cosim.study.locate import find_fmus
from cosim.study.overrides import check_overrides

__all__ = [
    "identify_bench",
    "identify_files",
    "identify_report",
    "report_text",
]


def _check_plant_overrides(overrides: Mapping[str, object] | None) -> dict[str, object]:
    checked = check_overrides(overrides)
    other = sorted(set(checked) - {PLANT})
    if other:
        raise ConfigurationError(
            [
                "the bench takes plant parameters only (it has no controller and sets its "
                f"two sources itself), got parameters of {', '.join(other)}"
            ]
        )
    return checked.get(PLANT, {})


def identify_bench(
    conditions: BenchConditions | None = None,
    *,
    fmu_dir: str | Path | None = None,
    overrides: Mapping[str, object] | None = None,
    structures: Sequence[Structure] | None = None,
) -> Identification:
    """Identify the plant FMU from bench step tests run through the master.

    Acquisition (:func:`cosim.identify.bench.run_bench`), offsets removed, then
    :func:`cosim.identify.identify` with the estimation steps and the held-out
    validation steps of ``conditions``.

    Parameters
    ----------
    conditions : BenchConditions or None
        Default: engine held, 50 % pedal, docs/identify.md.
    fmu_dir : path or None
        Folder holding the FMUs (``cosim.study.locate.find_fmus``).
    overrides : mapping or None
        Plant FMU parameters by ``"plant.variable"`` (the tractor put on the bench,
        e.g. ``plant.hydraulic_volume``; ``plant.plant_model`` 1 identifies the plant's
        identified mode); checked as ``--set`` is.
    structures : sequence of Structure or None
        Candidates; None: all 12.

    Returns
    -------
    Identification
    """
    cond = conditions or BenchConditions()
    plant = _check_plant_overrides(overrides)
    parameters = bench_plant_parameters(cond, plant)
    runs = run_bench(find_fmus(fmu_dir), cond, plant)
    tests = [remove_offsets(r.test) for r in runs]
    estimation = tuple(t for t, r in zip(tests, runs, strict=True) if r.role == "estimation")
    validation = tuple(t for t, r in zip(tests, runs, strict=True) if r.role == "validation")
    result = identify(estimation, validation, structures)
    changes = {f"{PLANT}.{k}": v for k, v in plant.items()}
    return Identification(result, estimation, validation, cond, runs, parameters, changes)


def _common_step(tests: Sequence[StepTest], step_s: float | None) -> float | None:
    """Return the grid interval to resample to, or None if the tests already share one."""
    if step_s is not None:
        return step_s
    h = max(t.sample_time_s for t in tests)
    if all(t.is_uniform and abs(t.sample_time_s - h) <= UNIFORM_RTOL * h for t in tests):
        return None
    return h


def identify_files(
    estimation: Sequence[str | Path],
    validation: Sequence[str | Path] = (),
    *,
    time_col: str,
    input_col: str,
    output_col: str,
    resample_s: float | None = None,
    lowpass_hz: float | None = None,
    structures: Sequence[Structure] | None = None,
) -> Identification:
    """Identify a model from step tests in CSV files (measured bench data).

    Which files validate: those given as ``validation``; without any, the last of
    the ``estimation`` files is held out (so at least two files are needed). Each file is
    read by :func:`cosim.identify.load_csv` (all checks and messages there). Pre-treatment:
    if the tests are not all on one uniform grid (or ``resample_s`` is given), every test is
    resampled (:func:`cosim.identify.resample`) to ``resample_s`` or else the largest mean
    sample interval among them; then the optional low-pass (:func:`cosim.identify.lowpass`);
    then the offsets are removed (:func:`cosim.identify.remove_offsets`).

    Parameters
    ----------
    estimation : sequence of path
        Estimation files (and the validation file, see above).
    validation : sequence of path
        Validation files.
    time_col, input_col, output_col : str
        Column names: time [s], input and output (any consistent units).
    resample_s : float or None, > 0
        Common grid interval [s].
    lowpass_hz : float or None, > 0
        Low-pass cutoff [Hz], below the Nyquist frequency.
    structures : sequence of Structure or None
        Candidates; None: all 12.

    Returns
    -------
    Identification

    Raises
    ------
    StepDataError
        For a bad file (cosim.identify.load_csv).
    IdentificationError
        For too few files or bad settings.
    """
    est, val = [str(f) for f in estimation], [str(f) for f in validation]
    if not val:
        if len(est) < 2:
            raise IdentificationError(
                f"give at least two data files (the last one is held out for validation) "
                f"or a validation file, got {len(est)} file(s) and no validation file"
            )
        est, val = est[:-1], est[-1:]
    if not est:
        raise IdentificationError("give at least one estimation data file, got none")
    if lowpass_hz is not None and not (math.isfinite(lowpass_hz) and lowpass_hz > 0.0):
        raise IdentificationError(f"low-pass cutoff must be a number > 0 Hz, got {lowpass_hz!r}")
    tests = [load_csv(f, time_col, input_col, output_col) for f in (*est, *val)]
    step = _common_step(tests, resample_s)
    if step is not None:
        tests = [resample(t, step) for t in tests]
    if lowpass_hz is not None:
        tests = [lowpass(t, lowpass_hz) for t in tests]
    tests = [remove_offsets(t) for t in tests]
    source = DataSource(tuple(est), tuple(val), time_col, input_col, output_col, step, lowpass_hz)
    n = len(est)
    result = identify(tests[:n], tests[n:], structures)
    return Identification(result, tuple(tests[:n]), tuple(tests[n:]), data=source)


def _poles_text(poles: Sequence[Sequence[float]]) -> str:
    """Return [re, im] pairs as ``-9.61, -4.53 +- 11.18j`` (one of each conjugate pair)."""
    return ", ".join(
        f"{re:.2f}" if im == 0 else f"{re:.2f} +- {abs(im):.2f}j" for re, im in poles if im >= 0
    )


def report_text(report: Mapping[str, object]) -> str:
    """Return the ``hmcvt identify`` table: the identified model next to eq. 9.

    Parameters
    ----------
    report : mapping
        :meth:`Identification.as_dict` (with ``files`` when written): the text is a view
        of the JSON report, so the two never disagree.

    Returns
    -------
    str
    """
    eq9 = report["eq9"]
    coefficients = ("K", "a3", "a2", "a1")
    formats = (".4f", ".4e", ".5f", ".5f")
    rows = [
        ("", "K", "a3 [s^3]", "a2 [s^2]", "a1 [s]", "poles [1/s]", "fit est. / val. [%]"),
        (
            "identified",
            *(format(report[k], f) for k, f in zip(coefficients, formats, strict=True)),
            _poles_text(report["poles"]),
            f"{report['fit_percent']:.2f} / {report['validation_fit_percent']:.2f}",
        ),
        (
            "eq. 9",
            *(format(eq9[k], f) for k, f in zip(coefficients, formats, strict=True)),
            _poles_text(eq9["poles"]),
            "",
        ),
        (
            "difference",
            *(f"{100 * (report[k] / eq9[k] - 1):+.1f} %" for k in coefficients),
            f"largest {100 * eq9['max_pole_error']:.1f} %",
            "",
        ),
    ]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = [f"{report['source']}: paper structure K / (a3 s^3 + a2 s^2 + a1 s + 1)"]
    lines += [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows
    ]
    sel = report["selected"]
    lines.append(
        f"selected structure: {sel['structure']} (validation fit "
        f"{sel['validation_fit_percent']:.2f} %; least BIC, parsimony rule)"
    )
    if report["parameters"] is None:
        lines.append(f"no parameter file: {report['parameters_problem']}")
    if report.get("files"):
        lines.append(
            f"(data, model, parameter file and figure in {Path(report['files']['model']).parent})"
        )
    return "\n".join(lines)


def identify_report(
    *,
    conditions: BenchConditions | None = None,
    fmu_dir: str | Path | None = None,
    overrides: Mapping[str, object] | None = None,
    data: Sequence[str | Path] = (),
    validation: Sequence[str | Path] = (),
    columns: tuple[str, str, str] | None = None,
    resample_s: float | None = None,
    lowpass_hz: float | None = None,
    out_dir: str | Path | None = None,
    as_json: bool = False,
) -> str:
    """Identify (bench or files), write the results, return the ``hmcvt identify`` report.

    With ``data`` files, :func:`identify_files` (``columns`` = (time, input, output));
    otherwise :func:`identify_bench` with ``conditions``, ``fmu_dir`` and ``overrides``.

    Parameters
    ----------
    conditions, fmu_dir, overrides
        See :func:`identify_bench`.
    data, validation, columns, resample_s, lowpass_hz
        See :func:`identify_files`.
    out_dir : path or None
        Write the files of :meth:`Identification.write` there; None: nothing written.
    as_json : bool
        Return :meth:`Identification.as_dict` as JSON instead of the table.

    Returns
    -------
    str
    """
    if data:
        if columns is None or None in columns:
            raise IdentificationError("data files need the time, input and output column names")
        ident = identify_files(
            data,
            validation,
            time_col=columns[0],
            input_col=columns[1],
            output_col=columns[2],
            resample_s=resample_s,
            lowpass_hz=lowpass_hz,
        )
    else:
        ident = identify_bench(conditions, fmu_dir=fmu_dir, overrides=overrides)
    report = ident.as_dict()
    if out_dir is not None:
        report["files"] = {k: str(v) for k, v in ident.write(out_dir).items()}
    return json.dumps(report, indent=2) if as_json else report_text(report)
