"""The study's system exported: an SSP archive, its closed loop as one FMU, a trace's pedal FMU."""

from __future__ import annotations

from pathlib import Path

from cosim.engine.system import CONTROLLER, PEDAL, PLANT, STUDY_INSTANCES
from cosim.errors import ConfigurationError
from cosim.exchange.container import (
    ContainerInterface,
    ContainerParameter,
    check_toolbox,
    write_container,
)
from cosim.exchange.ssp import write_ssp
from cosim.study.locate import find_fmus
from cosim.study.overrides import Overrides, check_overrides
from cosim.study.runs import _check_pedal, _scenario_system, scenario_system
from cosim.study.settings import EXPORT_PEDAL, StudySettings
from fmus.trace_copy import write_pedal_trace_fmu
from fuzzy_ctrl import StartController
from hmcvt_plant import Plant
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.plant_ports import METRIC_OUTPUTS
from hmcvt_plant.trace import read_pedal_trace

__all__ = [
    "CONTAINER_OUTPUTS",
    "CONTAINER_PARAMETERS",
    "STUDY_CONTAINER",
    "export_pedal_fmu",
    "export_study_fmu",
    "export_study_ssp",
]


_P, _C = Plant.ports, StartController.ports
_RUN_METRICS = frozenset(METRIC_OUTPUTS) | {_P.slip_energy_c0.name, _P.slip_energy_c1.name}

CONTAINER_OUTPUTS = (
    (PLANT, _P.engine_speed.name),
    (PLANT, _P.output_speed.name),
    (PLANT, _P.speed_ratio.name),
    (CONTROLLER, _C.sigma_cmd.name),
    (PLANT, _P.sigma.name),
    (PLANT, _P.pressure_difference.name),
    (PLANT, _P.vehicle_speed.name),
    (PLANT, _P.vehicle_jerk.name),
    (CONTROLLER, _C.start_complete.name),
    *((CONTROLLER, q.name) for q in _C.outputs if q.unit == "s"),
    (CONTROLLER, _C.shift_phase.name),
    (PLANT, _P.transmission_range.name),
    *((PLANT, q.name) for q in _P.outputs if q.name in _RUN_METRICS),
)
"""The container's outputs: (instance, output) of the study's signals, the controller's event
instants and the plant's running metrics (what the study's metrics read, so a host stepping
the container at any divisor of the controller period gets them exactly); the container
output has the embedded output's name."""


CONTAINER_PARAMETERS: dict[str, ContainerParameter] = {
    "pedal_opening": ContainerParameter(
        ((PEDAL, "step_opening"), (PEDAL, "ramp_opening"), (PLANT, "initial_pedal")),
        "Pedal opening after the step or at the end of the ramp; the plant starts at the "
        "governed engine speed of this opening [1]",
    ),
    "pedal_profile": ContainerParameter(
        ((PEDAL, "profile"),), "Pedal profile: 0 step, 1 ramp from 0, 2 PedalSource's table [1]"
    ),
    "pedal_time": ContainerParameter(
        ((PEDAL, "step_time"), (PEDAL, "ramp_start_time")),
        "Instant of the pedal step or start of the ramp [s]",
    ),
    "pedal_rise_time": ContainerParameter(
        ((PEDAL, "ramp_rise_time"),), "Rise time of the pedal ramp [s]"
    ),
    "drawbar_force": ContainerParameter(
        ((PLANT, "vehicle_drawbar_force"),), "Drawbar pull resisting motion [N]"
    ),
    "vehicle_mass": ContainerParameter(((PLANT, "vehicle_mass"),), "Tractor mass [kg]"),
}
"""The container's parameters by name (fixed: set them before initialization)."""

STUDY_CONTAINER = ContainerInterface(CONTAINER_OUTPUTS, CONTAINER_PARAMETERS)
"""What the study's FMU Container exposes (``hmcvt export-fmu``)."""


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
        Run length and macro step written to the DefaultExperiment; None:
        ``StudySettings.coupled()`` (the coupling step, the controller period).
    overrides : mapping or None
        FMU parameter values (see :func:`run_start`), written to the archive.

    Returns
    -------
    Path
    """
    pedal, changes = _check_pedal(pedal), check_overrides(overrides)
    settings = settings or StudySettings.coupled()
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    system = _scenario_system(fmus, pedal, settings, changes)
    return write_ssp(system, out_path)


def export_study_fmu(
    out_path: str | Path,
    *,
    pedal: float | None = None,
    fmu_dir: str | Path | None = None,
    settings: StudySettings | None = None,
    overrides: Overrides | None = None,
) -> Path:
    """Write the study's closed loop for one pedal opening as one FMU Container.

    The container (:func:`cosim.exchange.container.write_container`) exposes
    :data:`STUDY_CONTAINER`; needs the optional extra ``hmcvt-cosim[export]``.

    Parameters
    ----------
    out_path : path
        The ``.fmu`` file (e.g. ``HmcvtStart.fmu``).
    pedal : float within [0, 1] or None
        Start value of the container parameter ``pedal_opening``; None:
        :data:`EXPORT_PEDAL`.
    fmu_dir : path or None
        Folder holding the three FMI 2.0 FMUs; None: see :func:`find_fmus`.
    settings : StudySettings or None
        Stop time and macro step (the container's step and DefaultExperiment); None:
        ``StudySettings.coupled()`` (the coupling step, the controller period).
    overrides : mapping or None
        FMU parameter values by ``"component.variable"``
        (:func:`check_overrides`).

    Returns
    -------
    Path
    """
    check_toolbox()  # fail early, before any FMU is built
    settings = settings or StudySettings.coupled()
    if settings.fmi_version not in (None, 2):
        raise ConfigurationError(
            ["the FMU Container embeds FMI 2.0 FMUs (its boolean outputs are FMI 2.0 ones)"]
        )
    check_overrides(overrides)  # bad values are refused before any FMU is looked for
    fmus = find_fmus(fmu_dir, 2)
    system = scenario_system(
        fmus, EXPORT_PEDAL if pedal is None else pedal, settings, overrides=overrides
    )
    return write_container(system, out_path, STUDY_CONTAINER)


def export_pedal_fmu(
    trace: str | Path,
    out_path: str | Path,
    *,
    fmu_dir: str | Path | None = None,
    fmi: int | None = None,
) -> Path:
    """Write a PedalSource FMU that plays a recorded pedal trace, for any FMI host.

    The copy of the study's PedalSource (:func:`fmus.trace_copy.write_pedal_trace_fmu`)
    carries the trace as ``resources/pedal_trace.csv`` and starts with ``profile = 4``.

    Parameters
    ----------
    trace : path
        The trace's CSV file (:func:`hmcvt_plant.trace.read_pedal_trace`).
    out_path : path
        The ``.fmu`` to write.
    fmu_dir : path or None
        Folder holding the study's FMUs; None: see :func:`find_fmus`.
    fmi : {2, 3} or None
        FMI version; None: that of `fmu_dir`'s FMUs, else 2.

    Returns
    -------
    Path

    Raises
    ------
    ConfigurationError
        For a bad trace (naming the file, line and value) or missing FMUs.
    """
    try:
        played = read_pedal_trace(trace)
    except ParameterError as err:
        raise ConfigurationError([str(err)]) from err
    settings = StudySettings.from_options(fmi_version=fmi)  # checks the version
    fmus = find_fmus(fmu_dir, settings.fmi_version)
    return write_pedal_trace_fmu(fmus[STUDY_INSTANCES[PEDAL]], played, out_path)
