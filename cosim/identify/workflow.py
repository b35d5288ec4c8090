"""The five steps end to end: bench through the FMUs or a user's files, report, files.

:func:`identify_bench` acquires step tests of the plant FMU on the simulated bench
(:mod:`cosim.identify.bench`), :func:`identify_files` reads a user's CSV files; both
pre-treat, select, estimate and check (:func:`cosim.identify.identify`) and return an
:class:`Identification`, which compares the result with paper eq. 9, writes the data,
the model, a parameter file for the plant's identified mode and the figure, and
formats the ``hmcvt identify`` report (:func:`identify_report`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from cosim.engine.recorder import write_csv
from cosim.engine.system import PLANT
from cosim.errors import ConfigurationError, IdentificationError
from cosim.identify.bench import BenchConditions, BenchRun, bench_plant_parameters, run_bench
from cosim.identify.check import pole_error
from cosim.identify.data import UNIFORM_RTOL, StepTest, load_csv
from cosim.identify.models import ContinuousModel, json_complex
from cosim.identify.plots import plot_identification
from cosim.identify.pretreat import lowpass, remove_offsets, resample
from cosim.identify.select import IdentificationResult, identify
from cosim.identify.structures import Structure
from hmcvt_plant import ParameterError
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_plant.model import MODEL_PARAMETER, MODELS
from hmcvt_plant.params import IdentifiedParams
from hmcvt_ports.files import replace_atomically

__all__ = [
    "EQ9_MODEL",
    "FILES",
    "DataSource",
    "Identification",
    "identify_bench",
    "identify_files",
    "identify_report",
    "report_text",
]

EQ9_MODEL = ContinuousModel([EQ9_GAIN], EQ9_DENOMINATOR)
"""Paper eq. 9, the reference of every comparison and figure."""

FILES = {
    "model": "identified_model.json",
    "parameters": "identified_model.txt",
    "figure": "identify.png",
}
"""What ``--out DIR`` receives besides the data: the JSON report, the parameter file of
the plant's identified mode (``hmcvt simulate --set-file``) and the figure."""

_IDENTIFIED = "identified"  # the plant parameter group (hmcvt_plant.params.IdentifiedParams)


@dataclass(frozen=True)
class DataSource:
    """A user's step-test files and how they were pre-treated.

    Parameters
    ----------
    estimation, validation : tuple of str
        The CSV files.
    time, input, output : str
        Column names.
    resample_s : float or None
        The common grid interval the tests were resampled to [s]; None: not resampled.
    lowpass_hz : float or None
        Cutoff of the zero-phase low-pass [Hz]; None: not filtered.
    """

    estimation: tuple[str, ...]
    validation: tuple[str, ...]
    time: str
    input: str
    output: str
    resample_s: float | None = None
    lowpass_hz: float | None = None

    def as_dict(self) -> dict[str, object]:
        """Return the fields as JSON-ready values."""
        return {
            "estimation": list(self.estimation),
            "validation": list(self.validation),
            "time": self.time,
            "input": self.input,
            "output": self.output,
            "resample_s": self.resample_s,
            "lowpass_hz": self.lowpass_hz,
        }


@dataclass(frozen=True, eq=False)
class Identification:
    """An identification run: the data, the result and where the data came from.

    Parameters
    ----------
    result : IdentificationResult
    estimation, validation : tuple of StepTest
        The pre-treated tests the result was fitted to and checked on.
    bench : BenchConditions or None
        The bench, for :func:`identify_bench`.
    runs : tuple of BenchRun
        The bench's raw records (empty for user data).
    plant_parameters : mapping
        The plant FMU parameters of the bench (those that differ from the defaults).
    overrides : mapping
        The plant parameters the caller changed (``"plant.variable" -> value``).
    data : DataSource or None
        The files, for :func:`identify_files`.
    """

    result: IdentificationResult
    estimation: tuple[StepTest, ...]
    validation: tuple[StepTest, ...]
    bench: BenchConditions | None = None
    runs: tuple[BenchRun, ...] = ()
    plant_parameters: Mapping[str, float | int | bool] | None = None
    overrides: Mapping[str, float | int | bool] | None = None
    data: DataSource | None = None

    def eq9_errors(self) -> dict[str, float]:
        """Return the paper structure's errors against eq. 9 [1].

        ``max_pole_error`` (:func:`cosim.identify.check.pole_error`) and
        ``dc_gain_error`` = K / 0.253 - 1.
        """
        return {
            "max_pole_error": pole_error(self.result.poles, EQ9_MODEL.poles),
            "dc_gain_error": self.result.K / EQ9_GAIN - 1.0,
        }

    def parameter_overrides(self) -> dict[str, float | int]:
        """Return the plant parameters that run the identified model in the study.

        ``plant.plant_model`` = 1 (identified) and ``plant.identified_gain``, ``_a3``,
        ``_a2``, ``_a1`` from the paper's structure K / (a3 s^3 + a2 s^2 + a1 s + 1).

        Raises
        ------
        IdentificationError
            If the plant would refuse the coefficients (e.g. an unstable fit), with the
            plant's message.
        """
        r = self.result
        try:
            IdentifiedParams(gain=r.K, a3=r.a3, a2=r.a2, a1=r.a1)
        except ParameterError as err:
            raise IdentificationError(
                f"the fitted paper structure cannot run in the plant's identified mode: {err}"
            ) from err
        values = {"gain": r.K, "a3": r.a3, "a2": r.a2, "a1": r.a1}
        return {
            f"{PLANT}.{MODEL_PARAMETER.name}": MODELS.index(_IDENTIFIED),
            **{f"{PLANT}.{_IDENTIFIED}_{k}": float(v) for k, v in values.items()},
        }

    def as_dict(self) -> dict[str, object]:
        """Return the JSON report of ``hmcvt identify --json``.

        The keys of :meth:`IdentificationResult.as_dict` (``K``, ``a3``, ``a2``, ``a1``,
        ``poles``, ``fit_percent``, ``validation_fit_percent``, ``structure``,
        ``selected``, ``candidates``, ...), plus ``bench`` (the conditions and the plant
        parameters, or null), ``data`` (the files, or null), ``eq9`` (its coefficients,
        poles and the errors of :meth:`eq9_errors`) and ``parameters`` (the
        ``component.variable`` values of :meth:`parameter_overrides`, or null with
        ``parameters_problem`` saying why) and ``source`` (where the data came from).
        """
        out = self.result.as_dict()
        bench = None
        if self.bench is not None:
            bench = {
                **self.bench.as_dict(),
                "overrides": dict(self.overrides or {}),
                "plant_parameters": dict(self.plant_parameters or {}),
            }
        try:
            parameters, problem = self.parameter_overrides(), None
        except IdentificationError as err:
            parameters, problem = None, str(err)
        out.update(
            source=self.source_text(),
            bench=bench,
            data=None if self.data is None else self.data.as_dict(),
            eq9={
                "K": EQ9_GAIN,
                "a3": EQ9_DENOMINATOR[0],
                "a2": EQ9_DENOMINATOR[1],
                "a1": EQ9_DENOMINATOR[2],
                "poles": json_complex(EQ9_MODEL.poles),
                **self.eq9_errors(),
            },
            parameters=parameters,
            parameters_problem=problem,
        )
        return out

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the data, the model, the parameter file and the figure.

        Into ``out_dir`` (created): for the bench, each raw record as
        ``<role>_<k>.csv`` (FMPy CSV: ``time``, ``sigma_cmd`` held over [t, t + h),
        ``speed_ratio``, ``sigma``, ``engine_speed``, ``pressure_difference``; SI), which
        ``hmcvt identify --data`` reads back; then :data:`FILES`: the JSON report, the
        parameter file (only if the plant accepts the coefficients) and the figure
        (measured and model responses, poles with eq. 9's).

        Parameters
        ----------
        out_dir : path

        Returns
        -------
        dict of str to Path
            What was written, by kind (``estimation_1``, ..., ``model``, ...).
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written: dict[str, Path] = {}
        counts: dict[str, int] = {}
        for run in self.runs:
            counts[run.role] = counts.get(run.role, 0) + 1
            key = f"{run.role}_{counts[run.role]}"
            written[key] = out / f"{key}.csv"
            replace_atomically(written[key], lambda path, data=run.data: write_csv(path, data))
        report = self.as_dict()
        if report["parameters"] is not None:
            from cosim.study.overrides import write_overrides

            written["parameters"] = write_overrides(
                out / FILES["parameters"],
                report["parameters"],
                [
                    f"identified model ({self.source_text()}):",
                    f"K / (a3 s^3 + a2 s^2 + a1 s + 1), fit {self.result.fit_percent:.2f} % "
                    f"(estimation), {self.result.validation_fit_percent:.2f} % (validation)",
                    "run the start study on it: hmcvt simulate --set-file <this file>",
                ],
            )
        written["figure"] = out / FILES["figure"]
        replace_atomically(
            written["figure"],
            lambda path: plot_identification(
                self.result, self.estimation, self.validation, path, EQ9_MODEL, "eq. 9"
            ),
        )
        written["model"] = out / FILES["model"]
        report["files"] = {k: str(v) for k, v in written.items()}
        text = json.dumps(report, indent=1) + "\n"
        replace_atomically(written["model"], lambda path: path.write_text(text, encoding="utf-8"))
        return written

    def source_text(self) -> str:
        """Return where the data came from, e.g. ``bench, engine held, pedal 50 %``."""
        if self.bench is not None:
            changes = "".join(f", {k}={v:g}" for k, v in (self.overrides or {}).items())
            return f"bench, engine {self.bench.engine}, pedal {100 * self.bench.pedal:g} %{changes}"
        files = (*self.data.estimation, *self.data.validation) if self.data else ()
        return f"data {', '.join(Path(f).name for f in files)}"


def _check_plant_overrides(overrides: Mapping[str, object] | None) -> dict[str, object]:
    from cosim.study.overrides import check_overrides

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
    from cosim.study.locate import find_fmus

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
