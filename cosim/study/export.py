"""The study's system exported as an SSP archive."""

from __future__ import annotations

from pathlib import Path

from cosim.study.locate import find_fmus
from cosim.study.overrides import Overrides, check_overrides
from cosim.study.runs import _check_pedal, _scenario_system
from cosim.study.settings import EXPORT_PEDAL, StudySettings

__all__ = [
    "export_study_ssp",
]


def export_study_ssp(
    out_path: str | Path,
    *,
    pedal: float = EXPORT_PEDAL,
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    overrides: Overrides | None = None,
) -> Path:
    """Write the study's system for one pedal opening as an ``.ssp`` archive.

    Parameters
    ----------
    out_path : path
        The ``.ssp`` file.
    pedal : float within [0, 1]
    fmu_dir : path or None
        Folder holding the three FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
        Run length and macro step written to the DefaultExperiment.
    overrides : mapping or None
        FMU parameter values (see :func:`run_start`), written to the archive.

    Returns
    -------
    Path
    """
    from cosim.exchange.ssp import write_ssp

    pedal, changes = _check_pedal(pedal), check_overrides(overrides)
    settings = settings or StudySettings()
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    system = _scenario_system(fmus, pedal, settings, changes)
    return write_ssp(system, out_path)
