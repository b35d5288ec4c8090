"""System identification of the start-up from step tests (paper section 3.2).

The five steps of the paper, one module each: :mod:`~cosim.identify.data` (step tests,
CSV files), :mod:`~cosim.identify.pretreat` (offsets, trimming, resampling, low-pass),
:mod:`~cosim.identify.structures` (the candidates), :mod:`~cosim.identify.estimate` (ARX
start, output-error fit), :mod:`~cosim.identify.check` (fit, residuals),
:mod:`~cosim.identify.select` (all candidates, the selection) and
:mod:`~cosim.identify.plots` (the figure); :mod:`~cosim.identify.models` holds the
continuous-time model. :mod:`~cosim.identify.bench` runs step tests of the plant FMU on a
simulated test bench through the master, and :mod:`~cosim.identify.workflow` chains it all
(bench or a user's files -> report, data, model, parameter file, figure: ``hmcvt
identify``). docs/identify.md describes them.
"""

from cosim.identify.bench import (
    BenchConditions,
    BenchRun,
    BenchStep,
    bench_params,
    bench_plant_parameters,
    bench_system,
    run_bench,
)
from cosim.identify.check import (
    RESID_CONFIDENCE,
    ResidualCheck,
    fit_percent,
    pole_error,
    residual_check,
)
from cosim.identify.data import MIN_SAMPLES, StepTest, load_csv
from cosim.identify.estimate import FitReport, arx_initial_model, fit_structure
from cosim.identify.models import ContinuousModel, StepMetrics, step_metrics
from cosim.identify.plots import plot_identification
from cosim.identify.pretreat import lowpass, remove_offsets, resample, trim
from cosim.identify.select import BIC_FORMULA, CandidateFit, IdentificationResult, identify
from cosim.identify.structures import PAPER_STRUCTURE, Structure, candidate_structures
from cosim.identify.workflow import (
    EQ9_MODEL,
    DataSource,
    Identification,
    identify_bench,
    identify_files,
    identify_report,
)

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
