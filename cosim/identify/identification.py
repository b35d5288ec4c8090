"""An identification run and its outputs: eq. 9 comparison, JSON report, files.

:class:`Identification` holds what :func:`cosim.identify.workflow.identify_bench` and
:func:`cosim.identify.workflow.identify_files` found, compares it with paper eq. 9 and
writes the data, the model, a parameter file for the plant's identified mode and the figure.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from cosim.engine.recorder import write_csv
from cosim.engine.system import PLANT
from cosim.errors import IdentificationError
from cosim.identify.bench import BenchConditions, BenchRun
from cosim.identify.check import pole_error
from cosim.identify.data import StepTest
from cosim.identify.models import ContinuousModel, json_complex
from cosim.identify.plots import plot_identification
from cosim.identify.select import IdentificationResult
from cosim.study.overrides import write_overrides
from hmcvt_plant import ParameterError
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_plant.model import MODEL_PARAMETER, MODELS
from hmcvt_plant.params import IdentifiedParams
from hmcvt_ports.files import replace_atomically

__all__ = ["EQ9_MODEL", "FILES", "DataSource", "Identification"]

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
