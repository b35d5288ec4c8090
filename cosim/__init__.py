"""hmcvt-cosim's Python face: what a script needs, importable as ``from cosim import ...``.

The master engine (``cosim.engine``), the exchange formats (``cosim.exchange``), the study
(``cosim.study``), batch runs (``cosim.batch``), identification (``cosim.identify``) and the
command line (``cosim.cli``) are the packages behind it (docs/architecture.md). A name is
imported from its module on first use (module ``__getattr__``), so ``import cosim`` loads
nothing heavy: ``hmcvt --help`` and a Ctrl-C while it starts stay as fast as before.
"""

import importlib

#: public name -> the module that defines it (the one place a script's names are looked up)
_HOME = {
    # a start, the paper's study, their tables, figures and files
    "PAPER_PEDALS": "cosim.study.settings",
    "StudySettings": "cosim.study.settings",
    "StudyResult": "cosim.study.settings",
    "find_fmus": "cosim.study.locate",
    "scenario_system": "cosim.study.runs",
    "run_start": "cosim.study.runs",
    "run_study": "cosim.study.runs",
    "simulate_study": "cosim.study.report",
    "comparison_table": "cosim.study.tables",
    "StartMetrics": "cosim.study.metrics",
    "start_metrics": "cosim.study.metrics",
    "study_figures": "cosim.study.plots",
    "strategies": "cosim.study.strategies",
    "compare_strategies": "cosim.study.compare",
    "export_study_ssp": "cosim.study.export",
    "export_study_fmu": "cosim.study.export",
    "export_pedal_fmu": "cosim.study.export",
    # a system of FMUs and the master
    "Component": "cosim.engine.system",
    "Connection": "cosim.engine.system",
    "Experiment": "cosim.engine.system",
    "System": "cosim.engine.system",
    "hmcvt_system": "cosim.engine.system",
    "Master": "cosim.engine.master",
    "simulate": "cosim.engine.master",
    "write_csv": "cosim.engine.recorder",
    "InstancePool": "cosim.engine.pool",
    # SSP
    "PARAMETER_SET": "cosim.exchange.ssp",
    "read_ssp": "cosim.exchange.ssp",
    "simulate_ssp": "cosim.exchange.ssp",
    "write_ssp": "cosim.exchange.ssp",
    # batch runs: sweeps and sensitivity
    "BatchOptions": "cosim.batch.options",
    "Dimension": "cosim.batch.sweep",
    "SweepSpec": "cosim.batch.sweep",
    "load_study": "cosim.batch.sweep",
    "run_sweep": "cosim.batch.sweep",
    "run_sensitivity": "cosim.batch.sensitivity",
    "read_table": "cosim.batch.table",
    "plot_sweep": "cosim.batch.plots",
    "plot_sensitivity": "cosim.batch.plots",
    # identification from step tests (cosim.identify's own names)
    "BenchConditions": "cosim.identify",
    "StepTest": "cosim.identify",
    "identify_model": "cosim.identify",
    "identify_bench": "cosim.identify",
    "load_csv": "cosim.identify",
    "plot_identification": "cosim.identify",
    "remove_offsets": "cosim.identify",
    "resample": "cosim.identify",
    # the FMUs
    "build_fmus": "fmus.build",
}
#: the face's name -> the name in its module (``identify`` would shadow the package cosim.identify)
_RENAMED = {"build_fmus": "build_all", "identify_model": "identify"}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> object:
    if name not in _HOME:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = getattr(importlib.import_module(_HOME[name]), _RENAMED.get(name, name))
    globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOME})
