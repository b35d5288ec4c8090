"""SSP 1.0: write a System as SystemStructure.ssd / .ssp; read untrusted ones safely."""

from __future__ import annotations

import math
import os
import tempfile
import zipfile
from collections.abc import Sequence
from functools import reduce
from pathlib import Path, PurePosixPath
from urllib.parse import unquote, urlparse
from xml.etree import ElementTree as ET

import numpy as np
from fmpy import read_model_description

from cosim.engine.archive import MAX_UNPACKED_BYTES, safe_extract
from cosim.engine.fmu_check import check_fmu
from cosim.engine.instance import base_type
from cosim.engine.master import simulate
from cosim.engine.system import (
    TICKS_PER_SECOND,
    Component,
    Connection,
    Experiment,
    System,
    to_ticks,
)
from cosim.errors import ConfigurationError, SspError
from cosim.exchange.ssv import SSV_NAMESPACE, literal
from hmcvt_ports.files import replace_atomically

__all__ = [
    "NAMESPACES",
    "PARAMETER_SET",
    "open_system",
    "read_ssd",
    "read_ssp",
    "simulate_ssp",
    "ssd_xml",
    "write_ssp",
]

NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": SSV_NAMESPACE,
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
"""XML namespaces of the SSD; ``osp`` is the Open Simulation Platform annotation."""

OSP_ANNOTATION = "com.opensimulationplatform"
PARAMETER_SET = "parameters"
"""Name of every component's inline ParameterSet: tools that apply sets by name (ecos:
``init(parameter_set="parameters")``) apply the whole system's values with this one name."""

for _prefix, _uri in NAMESPACES.items():
    ET.register_namespace(_prefix, _uri)


def _q(tag: str) -> str:
    prefix, _, name = tag.partition(":")
    return f"{{{NAMESPACES[prefix]}}}{name}"


def _seconds(ticks: int) -> str:
    return repr(ticks / TICKS_PER_SECOND)


def _resource_names(system: System) -> dict[str, str]:
    """Archive path of each component's FMU: ``resources/<file>``, one per distinct file."""
    by_file: dict[Path, str] = {}
    used: set[str] = set()
    names = {}
    for comp in system.components:
        path = Path(comp.fmu).resolve()
        if path not in by_file:
            base = path.name if path.name not in used else f"{comp.name}_{path.name}"
            used.add(base)
            by_file[path] = f"resources/{base}"
        names[comp.name] = by_file[path]
    return names


def ssd_xml(system: System) -> bytes:
    """Return the SystemStructure.ssd of ``system`` (UTF-8 XML).

    The base step of the OSP ``FixedStepAlgorithm`` is the greatest common divisor of
    the macro step and the components' own steps; each component's own step is an
    ``osp:StepSizeHint``. Connectors list every output of each FMU, every input a
    connection drives and the parameters the system sets; the types come from the FMUs'
    modelDescription. An input no connection drives is left out, so that it keeps its
    FMU start value in a runner that writes every connector it lists: FMPy's SSP runner
    (fmpy 0.3) starts them all at 0.0 (the plant's clutch commands at 0.0 would release c0)
    and feeds an unconnected input connector from the source of the input before it
    (``fmpy.ssp.ssd.get_connections`` keeps the last connection it found), e.g. the
    controller's ``c1_slip_speed`` from ``plant.speed_ratio``.

    Parameters
    ----------
    system : System
        A consistent system (:meth:`System.check`) whose FMU files exist.

    Returns
    -------
    bytes
    """
    system.check()
    exp = system.experiment
    own = system.step_ticks()
    base = reduce(math.gcd, own.values(), to_ticks(exp.step_size_s))
    sources = _resource_names(system)

    root = ET.Element(_q("ssd:SystemStructureDescription"), name=system.name, version="1.0")
    sys_el = ET.SubElement(root, _q("ssd:System"), name=system.name)
    elements = ET.SubElement(sys_el, _q("ssd:Elements"))
    problems: list[str] = []
    for comp in system.components:
        md = read_model_description(str(comp.fmu))
        variables = {v.name: v for v in md.modelVariables}
        el = ET.SubElement(
            elements,
            _q("ssd:Component"),
            name=comp.name,
            type="application/x-fmu-sharedlibrary",
            source=sources[comp.name],
        )
        connectors = ET.SubElement(el, _q("ssd:Connectors"))
        driven = {c.end_variable for c in system.connections if c.end_component == comp.name}
        for var in md.modelVariables:
            if var.causality == "input" and var.name not in driven | set(comp.parameters):
                continue
            if var.causality in ("input", "output") or var.name in comp.parameters:
                kind = var.causality if var.causality in ("input", "output") else "parameter"
                con = ET.SubElement(connectors, _q("ssd:Connector"), name=var.name, kind=kind)
                ET.SubElement(con, _q(f"ssc:{base_type(var.type)}"))
        if comp.parameters:
            bindings = ET.SubElement(el, _q("ssd:ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd:ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd:ParameterValues"))
            pset = ET.SubElement(values, _q("ssv:ParameterSet"), version="1.0", name=PARAMETER_SET)
            params = ET.SubElement(pset, _q("ssv:Parameters"))
            for name, value in comp.parameters.items():
                if name not in variables:
                    problems.append(
                        f"component {comp.name!r}: {md.modelName} has no variable {name!r}"
                    )
                    continue
                typ = base_type(variables[name].type)
                par = ET.SubElement(params, _q("ssv:Parameter"), name=name)
                ET.SubElement(par, _q(f"ssv:{typ}"), value=literal(typ, value))
        annotations = ET.SubElement(el, _q("ssd:Annotations"))
        annotation = ET.SubElement(annotations, _q("ssc:Annotation"), type=OSP_ANNOTATION)
        ET.SubElement(annotation, _q("osp:StepSizeHint"), value=_seconds(own[comp.name]))
    if problems:
        raise ConfigurationError(problems)
    if system.connections:
        cons = ET.SubElement(sys_el, _q("ssd:Connections"))
        for c in system.connections:
            ET.SubElement(
                cons,
                _q("ssd:Connection"),
                startElement=c.start_component,
                startConnector=c.start_variable,
                endElement=c.end_component,
                endConnector=c.end_variable,
            )
    default = ET.SubElement(
        root,
        _q("ssd:DefaultExperiment"),
        startTime=repr(float(exp.start_time_s)),
        stopTime=repr(float(exp.stop_time_s)),
    )
    annotations = ET.SubElement(default, _q("ssd:Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc:Annotation"), type=OSP_ANNOTATION)
    algorithm = ET.SubElement(annotation, _q("osp:Algorithm"))
    ET.SubElement(algorithm, _q("osp:FixedStepAlgorithm"), baseStepSize=_seconds(base))
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def write_ssp(system: System, path: str | os.PathLike) -> Path:
    """Write ``system`` as a complete SSP archive.

    The archive holds ``SystemStructure.ssd`` and the FMUs under ``resources/``;
    libcosim (``CosimExecution.from_ssp_file``), FMPy and other SSP 1.0 tools open it.

    Parameters
    ----------
    system : System
    path : str or path-like
        The ``.ssp`` file to write (its folder is created with its parents).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if path.suffix != ".ssp":
        raise ConfigurationError([f"an SSP archive must end in '.ssp', got {path.name!r}"])
    if path.parent.exists() and not path.parent.is_dir():
        raise ConfigurationError([f"{path.parent} exists and is not a folder"])
    path.parent.mkdir(parents=True, exist_ok=True)
    xml = ssd_xml(system)

    def write(target: Path) -> None:
        with zipfile.ZipFile(target, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", xml)
            sources, written = _resource_names(system), set()
            for comp in system.components:
                arcname = sources[comp.name]
                if arcname not in written:
                    zf.write(comp.fmu, arcname, compress_type=zipfile.ZIP_STORED)
                    written.add(arcname)

    replace_atomically(path, write)
    return path


def read_ssp(
    path: str | os.PathLike, dest: str | os.PathLike, *, max_bytes: int = MAX_UNPACKED_BYTES
) -> System:
    """Extract an SSP archive safely and read its system.

    Parameters
    ----------
    path : str or path-like
        The ``.ssp`` archive (untrusted).
    dest : str or path-like
        Extraction folder; the returned components point at FMUs inside it.
    max_bytes : int
        Limit on the unpacked size [bytes] (see :func:`safe_extract`).

    Returns
    -------
    System

    Raises
    ------
    SspError
        For a bad archive or SystemStructure.ssd, or an FMU in it that is not safe to load
        (:func:`cosim.engine.fmu_check.check_fmu`), naming the archive and the member.
    """
    folder = safe_extract(path, dest, max_bytes=max_bytes)
    ssd = folder / "SystemStructure.ssd"
    if not ssd.is_file():
        raise SspError(f"{path} has no SystemStructure.ssd at its top level")
    try:
        system = read_ssd(ssd)
    except SspError as err:  # name the archive, not the temporary extraction
        raise SspError(str(err).replace(str(ssd), f"{path}: SystemStructure.ssd")) from err
    for comp in (c for c in system.components if Path(c.fmu).is_file()):  # else: not found
        try:
            check_fmu(comp.fmu, comp.name)
        except ConfigurationError as err:
            raise SspError(str(err).replace(f"{folder}{os.sep}", f"{path}: ")) from err
    return system


def read_ssd(path: str | os.PathLike) -> System:
    """Read a SystemStructure.ssd into a :class:`System`.

    Supported: components (FMUs) with inline parameter values and an optional
    ``osp:StepSizeHint``, component-to-component connections, and a default
    experiment whose macro step is the ``osp:FixedStepAlgorithm`` base step. FMU
    sources must be relative paths inside the SSD's folder.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    System

    Raises
    ------
    SspError
        For malformed or unsupported content, naming the element.
    """
    path = Path(path)
    folder = path.parent.resolve()
    data = path.read_bytes()
    if b"<!DOCTYPE" in data or b"<!ENTITY" in data:
        raise SspError(f"{path}: DTDs and entities are not allowed in an SSD")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as err:
        raise SspError(f"{path} is not well-formed XML: {err}") from err
    if root.tag != _q("ssd:SystemStructureDescription"):
        raise SspError(f"{path}: the root element must be ssd:SystemStructureDescription")
    sys_el = root.find("ssd:System", NAMESPACES)
    if sys_el is None:
        raise SspError(f"{path}: no ssd:System element")
    components = tuple(
        _read_component(path, folder, el) for el in sys_el.iterfind("ssd:Elements/*", NAMESPACES)
    )
    connections = []
    for el in sys_el.iterfind("ssd:Connections/ssd:Connection", NAMESPACES):
        attrs = [
            el.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector")
        ]
        if not attrs[0] or not attrs[2]:
            raise SspError(
                f"{path}: connection {attrs[1]} -> {attrs[3]}: only "
                "component-to-component connections are supported"
            )
        if el.find("ssc:LinearTransformation", NAMESPACES) is not None or len(el):
            raise SspError(
                f"{path}: connection {attrs[0]}.{attrs[1]} -> {attrs[2]}.{attrs[3]}: "
                "transformations are not supported"
            )
        connections.append(Connection(*attrs))
    experiment = _read_experiment(path, root)
    return System(
        sys_el.get("name") or root.get("name") or path.stem,
        components,
        tuple(connections),
        experiment,
    )


def _read_component(path: Path, folder: Path, el: ET.Element) -> Component:
    if el.tag != _q("ssd:Component"):
        raise SspError(f"{path}: element {el.tag!r}: only ssd:Component elements are supported")
    name = el.get("name")
    source = el.get("source")
    kind = el.get("type", "application/x-fmu-sharedlibrary")
    if not name or not source:
        raise SspError(f"{path}: every ssd:Component needs 'name' and 'source'")
    if kind != "application/x-fmu-sharedlibrary":
        raise SspError(f"{path}: component {name!r} has type {kind!r}; only FMUs are supported")
    fmu = _resolve_source(path, folder, name, source)
    parameters: dict[str, float | int | bool | str] = {}
    for binding in el.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES):
        if binding.get("source"):
            raise SspError(
                f"{path}: component {name!r}: external parameter files "
                "(ParameterBinding source=...) are not supported; use inline values"
            )
        for par in binding.iterfind(
            "ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NAMESPACES
        ):
            parameters[par.get("name")] = _parameter_value(path, name, par)
    step = None
    hint = el.find(
        f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:StepSizeHint", NAMESPACES
    )
    if hint is not None:
        step = _float(path, f"component {name!r} StepSizeHint", hint.get("value"))
    return Component(name, fmu, parameters, step)


def _resolve_source(path: Path, folder: Path, name: str, source: str) -> Path:
    url = urlparse(source)
    rel = unquote(url.path)
    pure = PurePosixPath(rel)
    if url.scheme or url.netloc or pure.is_absolute() or ".." in pure.parts:
        raise SspError(
            f"{path}: component {name!r}: source {source!r} must be a relative path inside the SSP"
        )
    target = (folder / rel).resolve()
    if not target.is_relative_to(folder):
        raise SspError(f"{path}: component {name!r}: source {source!r} leaves the SSP folder")
    return target


def _parameter_value(path: Path, comp: str, par: ET.Element) -> float | int | bool | str:
    for typ in ("Real", "Integer", "Boolean", "String"):
        el = par.find(f"ssv:{typ}", NAMESPACES)
        if el is None:
            continue
        text = el.get("value")
        where = f"component {comp!r} parameter {par.get('name')!r}"
        if text is None:
            raise SspError(f"{path}: {where} has no value")
        if typ == "Real":
            return _float(path, where, text)
        if typ == "Integer":
            try:
                return int(text)
            except ValueError as err:
                raise SspError(f"{path}: {where} must be an integer, got {text!r}") from err
        if typ == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise SspError(f"{path}: {where} must be true or false, got {text!r}")
            return text in ("true", "1")
        return text
    raise SspError(
        f"{path}: component {comp!r} parameter {par.get('name')!r}: supported "
        "types are Real, Integer, Boolean, String"
    )


def _float(path: Path, where: str, text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError) as err:
        raise SspError(f"{path}: {where} must be a number, got {text!r}") from err


def _read_experiment(path: Path, root: ET.Element) -> Experiment:
    default = root.find("ssd:DefaultExperiment", NAMESPACES)
    if default is None:
        raise SspError(f"{path}: no ssd:DefaultExperiment (start, stop time and base step)")
    start = _float(path, "DefaultExperiment startTime", default.get("startTime", "0"))
    if default.get("stopTime") is None:
        raise SspError(f"{path}: ssd:DefaultExperiment needs a stopTime")
    stop = _float(path, "DefaultExperiment stopTime", default.get("stopTime"))
    algo = default.find(
        f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/"
        "osp:Algorithm/osp:FixedStepAlgorithm",
        NAMESPACES,
    )
    if algo is None:
        raise SspError(f"{path}: no osp:FixedStepAlgorithm annotation giving the base step")
    step = _float(path, "FixedStepAlgorithm baseStepSize", algo.get("baseStepSize"))
    return Experiment(stop_time_s=stop, step_size_s=step, start_time_s=start)


def open_system(
    path: str | os.PathLike, dest: str | os.PathLike, *, max_bytes: int = MAX_UNPACKED_BYTES
) -> System:
    """Read the system of an ``.ssp`` archive (extracted safely into ``dest``) or an ``.ssd``.

    Raises
    ------
    ConfigurationError
        If ``path`` is missing, a folder, or neither an ``.ssp`` nor an ``.ssd`` file.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigurationError([f"{path} is a folder; give an .ssp archive or an .ssd file"])
    if not path.is_file():
        raise ConfigurationError([f"SSP file not found: {path}"])
    if path.suffix not in (".ssp", ".ssd"):
        raise ConfigurationError([f"expected an .ssp archive or an .ssd file, got {path.name!r}"])
    if path.suffix == ".ssp":
        return read_ssp(path, dest, max_bytes=max_bytes)
    return read_ssd(path)


def simulate_ssp(
    path: str | os.PathLike,
    *,
    algorithm: str = "gauss-seidel",
    record: Sequence[str] | None = None,
    max_bytes: int = MAX_UNPACKED_BYTES,
) -> np.ndarray:
    """Run an ``.ssp`` archive (or a SystemStructure.ssd) with our master.

    The archive is untrusted: it is extracted with :func:`safe_extract` into a
    temporary folder that is removed afterwards.

    Parameters
    ----------
    path : str or path-like
        ``.ssp`` archive or ``.ssd`` file.
    algorithm : {"gauss-seidel", "jacobi"}
    record : sequence of str or None
        Variables as ``instance.variable``; None records every output.
    max_bytes : int
        Limit on the unpacked size [bytes].

    Returns
    -------
    numpy.ndarray
        Structured array, ``time`` first.
    """
    with tempfile.TemporaryDirectory(prefix="hmcvt_ssp_") as tmp:
        system = open_system(path, tmp, max_bytes=max_bytes)
        return simulate(system, algorithm=algorithm, record=record)
