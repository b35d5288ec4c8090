"""System identification of the start-up from step tests (paper section 3.2).

The five steps of the paper, one module each: :mod:`~cosim.identify.data` (step tests,
CSV files), :mod:`~cosim.identify.pretreat` (offsets, trimming, resampling, low-pass),
:mod:`~cosim.identify.structures` (the candidates), :mod:`~cosim.identify.estimate` (ARX
start, output-error fit), :mod:`~cosim.identify.check` (fit, residuals),
:mod:`~cosim.identify.select` (all candidates, the selection) and
:mod:`~cosim.identify.plots` (the figure); :mod:`~cosim.identify.models` holds the
continuous-time model. :mod:`~cosim.identify.bench` runs step tests of the plant FMU on a
simulated test bench through the master, :mod:`~cosim.identify.workflow` chains it all
(bench or a user's files -> an :mod:`~cosim.identify.identification`: report, data, model,
parameter file, figure: ``hmcvt identify``). docs/identify.md describes them.

Its modules import from :mod:`cosim.study` and the layers below it (the master, the plant
library), never from :mod:`cosim.batch` or the CLI; no function-local imports.
"""

import importlib
from typing import Any

_HOME = {
    "BIC_FORMULA": "select",
    "BenchConditions": "bench",
    "BenchRun": "bench",
    "BenchStep": "bench",
    "CandidateFit": "select",
    "ContinuousModel": "models",
    "DataSource": "identification",
    "EQ9_MODEL": "identification",
    "FitReport": "estimate",
    "Identification": "identification",
    "IdentificationResult": "select",
    "MIN_SAMPLES": "data",
    "PAPER_STRUCTURE": "structures",
    "RESID_CONFIDENCE": "check",
    "ResidualCheck": "check",
    "StepMetrics": "models",
    "StepTest": "data",
    "Structure": "structures",
    "arx_initial_model": "estimate",
    "bench_params": "bench",
    "bench_plant_parameters": "bench",
    "bench_system": "bench",
    "candidate_structures": "structures",
    "fit_percent": "check",
    "fit_structure": "estimate",
    "identify": "select",
    "identify_bench": "workflow",
    "identify_files": "workflow",
    "identify_report": "workflow",
    "load_csv": "data",
    "lowpass": "pretreat",
    "plot_identification": "plots",
    "pole_error": "check",
    "remove_offsets": "pretreat",
    "resample": "pretreat",
    "residual_check": "check",
    "run_bench": "bench",
    "step_metrics": "models",
    "trim": "pretreat",
}
"""Public name -> its module: imported on first use, so that ``import cosim.identify.bench``
(the CLI's help) does not load scipy.signal and matplotlib."""


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module 'cosim.identify' has no attribute {name!r}")
    return getattr(importlib.import_module(f"cosim.identify.{_HOME[name]}"), name)


__all__ = [
    "BIC_FORMULA",
    "EQ9_MODEL",
    "MIN_SAMPLES",
    "PAPER_STRUCTURE",
    "RESID_CONFIDENCE",
    "BenchConditions",
    "BenchRun",
    "BenchStep",
    "CandidateFit",
    "ContinuousModel",
    "DataSource",
    "FitReport",
    "Identification",
    "IdentificationResult",
    "ResidualCheck",
    "StepMetrics",
    "StepTest",
    "Structure",
    "arx_initial_model",
    "bench_params",
    "bench_plant_parameters",
    "bench_system",
    "candidate_structures",
    "fit_percent",
    "fit_structure",
    "identify",
    "identify_bench",
    "identify_files",
    "identify_report",
    "load_csv",
    "lowpass",
    "plot_identification",
    "pole_error",
    "remove_offsets",
    "resample",
    "residual_check",
    "run_bench",
    "step_metrics",
    "trim",
]
