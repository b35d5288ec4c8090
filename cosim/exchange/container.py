"""A system as one FMI 2.0 co-simulation FMU (an FMU Container).

fmu-manipulation-toolbox's FMU Container embeds a system's FMUs and a C master in one FMU
that any FMI 2.0 host (Simulink, OpenModelica, Dymola, a plain C program) runs as one
block. The container's description is generated from a :class:`System`
(:func:`container_description`): the embedded FMUs in the master's step order, stepped
sequentially at the macro step (our Gauss-Seidel), the system's connections as links, and
the outputs and parameters of a :class:`ContainerInterface` exposed. The system's parameter
values are the embedded copies' own start values (:func:`embedded_start_values`), not the
container's: its C master would set those in ``fmi2SetupExperiment``, over what a host
set before. The study's container is :func:`cosim.study.export.export_study_fmu`'s. Needs
the optional extra ``hmcvt-cosim[export]`` (docs/fmus.md).
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import NamedTuple
from xml.etree import ElementTree as ET

from cosim.engine.instance import FmuInstance
from cosim.engine.master import Master
from cosim.engine.system import System
from cosim.errors import ConfigurationError, MissingExtraError
from fmus._core import START_VALUES_FILE
from fmus.wrapper_patch import patch_fmu
from hmcvt_ports.files import replace_atomically

__all__ = [
    "EXPORT_EXTRA",
    "ContainerInterface",
    "ContainerParameter",
    "check_toolbox",
    "container_description",
    "embedded_start_values",
    "write_container",
]

EXPORT_EXTRA = "hmcvt-cosim[export]"
"""The optional extra that installs fmu-manipulation-toolbox."""


class ContainerParameter(NamedTuple):
    """A parameter of the container: the embedded parameters it sets, and its meaning.

    Parameters
    ----------
    targets : tuple of (str, str)
        The embedded (instance, parameter) values it sets; it starts at the system's value
        of the first, which all of them then take.
    description : str
        Meaning, ending in the SI unit in brackets (the container's modelDescription).
    """

    targets: tuple[tuple[str, str], ...]
    description: str


@dataclass(frozen=True)
class ContainerInterface:
    """What a container exposes of its system: outputs and parameters.

    Parameters
    ----------
    outputs : tuple of (str, str)
        (instance, output) of each container output; it has the embedded output's name.
    parameters : mapping of str to ContainerParameter
        The container's parameters by name (fixed: set them before initialization).
    """

    outputs: tuple[tuple[str, str], ...]
    parameters: Mapping[str, ContainerParameter]


def container_description(system: System, interface: ContainerInterface, name: str) -> dict:
    """Return the FMU Container description (fmu-manipulation-toolbox's JSON) of `system`.

    Parameters
    ----------
    system : System
        A system of FMI 2.0 FMUs (e.g. :func:`cosim.study.runs.scenario_system`).
    interface : ContainerInterface
        The outputs and parameters the container exposes.
    name : str
        File name of the container (e.g. ``HmcvtStart.fmu``).

    Returns
    -------
    dict
        The JSON description: the embedded FMUs named by instance in the master's step
        order, ``sequential`` at the macro step, links, exposed parameters and outputs,
        and no start values (:func:`embedded_start_values`).

    Raises
    ------
    ConfigurationError
        If the system is inconsistent, has no component that an exposed parameter or
        output names, or holds an FMU that is not FMI 2.0.
    """
    order, _ = _plan(system, interface)
    return {
        "name": name,
        "step_size": system.experiment.step_size_s,
        "mt": False,
        "profiling": False,
        "sequential": True,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "auto_parameter": False,
        "auto_local": False,
        "fmu": list(order),
        "path": {c.name: Path(c.fmu).name for c in system.components},
        "link": [
            [c.start_component, c.start_variable, c.end_component, c.end_variable]
            for c in system.connections
        ],
        "input": [
            [exposed, instance, parameter]
            for exposed, (targets, _) in interface.parameters.items()
            for instance, parameter in targets
        ],
        "output": [[instance, output, output] for instance, output in interface.outputs],
    }


def embedded_start_values(
    system: System, interface: ContainerInterface
) -> dict[str, dict[str, float | int | bool]]:
    """Return the start values of each embedded FMU copy, by instance and variable.

    Every parameter value of the system, and each exposed parameter's targets at the
    system's value of its first target. :func:`write_container` makes them the copies'
    own start values (their modelDescription and ``resources/start_values.json``), so a
    value that a host sets on the container at any time before initialization stays.

    Raises
    ------
    ConfigurationError
        As :func:`container_description`.
    """
    _, start = _plan(system, interface)
    values: dict[str, dict[str, float | int | bool]] = {c.name: {} for c in system.components}
    for (instance, parameter), value in start.items():
        values[instance][parameter] = value
    return values


def _plan(
    system: System, interface: ContainerInterface
) -> tuple[tuple[str, ...], dict[tuple[str, str], float | int | bool]]:
    """Return the master's step order and the embedded start values, or raise."""
    order = Master(system, record=[f"{i}.{v}" for i, v in interface.outputs]).order
    instances = {c.name: FmuInstance.open(c.name, Path(c.fmu)) for c in system.components}
    problems = [
        f"component {name!r}: the FMU Container embeds FMI 2.0 FMUs, got FMI "
        f"{inst.fmi_version} ({inst.fmu_path}); build them with `hmcvt build-fmus`"
        for name, inst in instances.items()
        if inst.fmi_version != "2.0"
    ]
    values = {c.name: dict(c.parameters) for c in system.components}
    start = {}
    for exposed, (targets, _) in interface.parameters.items():
        known = [i in instances and p in instances[i].vars for i, p in targets]
        if not all(known):
            problems.append(f"container parameter {exposed}: {targets} are not all in the system")
            continue
        instance, parameter = targets[0]
        value = values[instance].get(parameter, _start_value(instances[instance], parameter))
        for target in targets:
            start[target] = value
    if problems:
        raise ConfigurationError(problems)
    for comp in system.components:
        for parameter, value in comp.parameters.items():
            start.setdefault((comp.name, parameter), value)
    return tuple(order), start


def _start_value(instance: FmuInstance, name: str) -> float | int | bool:
    """Return the start value of a variable from the modelDescription, typed."""
    var = instance.vars[name]
    text = next(v.start for v in instance.md.modelVariables if v.name == name)
    if var.type == "Boolean":
        return text in ("true", "1", True)
    return {"Real": float, "Integer": int}[var.type](text)


def _toolbox() -> tuple[type, tuple[type[Exception], ...]]:
    """Return the toolbox's Assembly and its errors; MissingExtraError without the extra."""
    try:
        # lazy: optional extra hmcvt-cosim[export] (fmu-manipulation-toolbox)
        from fmu_manipulation_toolbox.assembly import Assembly, AssemblyError

        # lazy: optional extra hmcvt-cosim[export] (fmu-manipulation-toolbox)
        from fmu_manipulation_toolbox.container import FMUContainerError
    except ImportError as err:
        raise MissingExtraError(
            f"exporting an FMU Container needs the optional extra {EXPORT_EXTRA} "
            f"(fmu-manipulation-toolbox): pip install '{EXPORT_EXTRA}' ({err})"
        ) from err
    return Assembly, (AssemblyError, FMUContainerError)


def check_toolbox() -> None:
    """Raise MissingExtraError unless fmu-manipulation-toolbox is installed."""
    _toolbox()


def write_container(system: System, out_path: str | Path, interface: ContainerInterface) -> Path:
    """Build the FMU Container of `system` into `out_path` (``.fmu``) and return it.

    The embedded FMUs are copies of the system's, their wrapper binaries patched
    (:func:`fmus.wrapper_patch.patch_fmu`) and :func:`embedded_start_values` made their
    own start values; the container's DefaultExperiment is the system's experiment.

    Raises
    ------
    MissingExtraError
        If fmu-manipulation-toolbox (``hmcvt-cosim[export]``) is not installed.
    ConfigurationError
        For a bad output path or system, or when the toolbox refuses the description.
    """
    out_path = Path(out_path)
    if out_path.suffix != ".fmu":
        raise ConfigurationError([f"an FMU must end in '.fmu', got {out_path.name!r}"])
    if not out_path.parent.is_dir():
        raise ConfigurationError([f"output folder does not exist: {out_path.parent}"])
    assembly, toolbox_errors = _toolbox()
    description = container_description(system, interface, out_path.name)
    start = embedded_start_values(system, interface)
    with tempfile.TemporaryDirectory(prefix="hmcvt_container_") as tmp:
        folder = Path(tmp)
        for comp in system.components:
            copy = folder / Path(comp.fmu).name
            shutil.copyfile(comp.fmu, copy)
            patch_fmu(copy)
            _rewrite(copy, partial(_embed_start, values=start[comp.name]))
        spec = folder / "container.json"
        spec.write_text(json.dumps(description, indent=1) + "\n")
        log = logging.getLogger("fmu_manipulation_toolbox")
        level = log.level
        log.setLevel(logging.ERROR)  # its notes on unexposed outputs are expected here
        try:
            assembly(spec.name, fmu_directory=folder).make_fmu()
        except toolbox_errors as err:
            raise ConfigurationError(
                [f"fmu-manipulation-toolbox refused the container: {err}"]
            ) from err
        finally:
            log.setLevel(level)
        built = folder / out_path.name
        _complete_model_description(built, system, interface)
        replace_atomically(out_path, lambda path: shutil.copyfile(built, path))
    return out_path


def _rewrite(fmu: Path, edit: Callable[[dict[str, bytes]], None]) -> None:
    """Rewrite the archive `fmu` with its members {name: data} as `edit` changed them."""
    with zipfile.ZipFile(fmu) as archive:
        items = {item.filename: archive.read(item) for item in archive.infolist()}
    edit(items)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in items.items():
            archive.writestr(name, data)


def _embed_start(items: dict[str, bytes], values: Mapping[str, float | int | bool]) -> None:
    """Make `values` an FMU's own start values: modelDescription and resources file."""
    root = ET.fromstring(items["modelDescription.xml"])
    for sv in root.iter("ScalarVariable"):
        if sv.get("name") in values:
            typed, value = sv[0], values[sv.get("name")]  # Real, Integer or Boolean
            if typed.tag == "Real":
                text = repr(float(value))
            elif typed.tag == "Integer":
                text = str(int(value))
            else:
                text = "true" if value else "false"
            typed.set("start", text)
    items["modelDescription.xml"] = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    items[f"resources/{START_VALUES_FILE}"] = (json.dumps(dict(values), indent=1) + "\n").encode()


def _complete_model_description(fmu: Path, system: System, interface: ContainerInterface) -> None:
    """Set the container's DefaultExperiment and its parameters' descriptions.

    The toolbox copies the first FMU's DefaultExperiment and the first target's
    description; the container's C master reads neither.
    """
    exp = system.experiment

    def edit(items: dict[str, bytes]) -> None:
        root = ET.fromstring(items["modelDescription.xml"])
        for sv in root.iter("ScalarVariable"):
            if sv.get("name") in interface.parameters:
                sv.set("description", interface.parameters[sv.get("name")].description)
        default = root.find("DefaultExperiment")
        if default is None:
            default = ET.SubElement(root, "DefaultExperiment")
        default.attrib = {
            "startTime": repr(float(exp.start_time_s)),
            "stopTime": repr(float(exp.stop_time_s)),
            "stepSize": repr(float(exp.step_size_s)),
        }
        items["modelDescription.xml"] = ET.tostring(root, encoding="utf-8", xml_declaration=True)

    _rewrite(fmu, edit)
