"""PedalSource copies that play a recorded pedal trace: the trace in their resources folder.

FMI 2.0 has no array parameters, so a trace of any length travels as a file: the copy carries
``resources/pedal_trace.csv`` (:data:`fmus.pedal_source.PEDAL_TRACE_FILE`) and starts with
``profile = 4`` (its modelDescription's start value and ``resources/start_values.json``), so
any host (fmusim, FMPy, libcosim, ...) plays the trace without setting a parameter.
"""

import hashlib
import json
import zipfile
from os import PathLike
from pathlib import Path
from xml.etree import ElementTree as ET

from fmus._core import START_VALUES_FILE
from fmus.errors import FmuBuildError
from fmus.pedal_source import PEDAL_TRACE_FILE
from hmcvt_plant.driver import TRACE
from hmcvt_plant.trace import PedalTrace, read_pedal_trace
from hmcvt_ports.files import replace_atomically

__all__ = ["pedal_trace_copy", "write_pedal_trace_fmu"]

_MODEL = "PedalSource"
_PROFILE = "profile"


def _members(fmu: Path) -> dict[str, bytes]:
    """Return a PedalSource FMU's members {name: data}; FmuBuildError for any other file."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            items = {item.filename: archive.read(item) for item in archive.infolist()}
        root = ET.fromstring(items["modelDescription.xml"])
    except (OSError, zipfile.BadZipFile, KeyError, ET.ParseError) as err:
        raise FmuBuildError(f"{fmu}: not a readable FMU ({err})") from err
    found = {e.get("modelIdentifier") for e in root.iter("CoSimulation")}
    if found != {_MODEL}:
        raise FmuBuildError(
            f"{fmu}: a pedal trace needs the {_MODEL} FMU, got modelIdentifier "
            f"{', '.join(sorted(str(f) for f in found)) or 'none'}"
        )
    return items


def _with_trace(items: dict[str, bytes], trace: PedalTrace) -> None:
    """Add the trace and make ``profile = 4`` the start value (FMI 2.0 or 3.0 layout)."""
    root = ET.fromstring(items["modelDescription.xml"])
    for variable in root.iter():
        if variable.get("name") != _PROFILE:
            continue
        typed = variable[0] if variable.tag == "ScalarVariable" else variable  # 2.0: <Integer>
        typed.set("start", str(TRACE.value))
    items["modelDescription.xml"] = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    starts_name = f"resources/{START_VALUES_FILE}"
    starts = json.loads(items[starts_name]) if starts_name in items else {}
    starts[_PROFILE] = TRACE.value
    items[starts_name] = (json.dumps(starts, indent=1) + "\n").encode()
    items[f"resources/{PEDAL_TRACE_FILE}"] = trace.csv_text().encode()


def _trace(trace: PedalTrace | str | PathLike) -> PedalTrace:
    return trace if isinstance(trace, PedalTrace) else read_pedal_trace(trace)


def write_pedal_trace_fmu(
    fmu: str | PathLike, trace: PedalTrace | str | PathLike, out: str | PathLike
) -> Path:
    """Write a copy of a PedalSource FMU that plays a recorded pedal trace.

    Parameters
    ----------
    fmu : path
        A PedalSource FMU (FMI 2.0 or 3.0), e.g. from ``hmcvt build-fmus``.
    trace : PedalTrace or path
        The trace, or its CSV file (:func:`hmcvt_plant.trace.read_pedal_trace`).
    out : path
        The ``.fmu`` to write (atomically; not `fmu` itself).

    Returns
    -------
    Path
        `out`.

    Raises
    ------
    FmuBuildError
        If `fmu` is not a readable PedalSource FMU.
    ParameterError
        For a bad trace (naming the line and the value).
    """
    played, source, target = _trace(trace), Path(fmu), Path(out)
    items = _members(source)
    if target.exists() and target.resolve() == source.resolve():
        raise FmuBuildError(f"{target}: write the copy to another file than the FMU it copies")
    _with_trace(items, played)

    def write(path: Path) -> None:
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
            for name, data in items.items():
                archive.writestr(name, data)

    target.parent.mkdir(parents=True, exist_ok=True)
    replace_atomically(target, write)
    return target


def pedal_trace_copy(
    fmu: str | PathLike, trace: PedalTrace | str | PathLike, folder: str | PathLike
) -> Path:
    """Return the copy of `fmu` playing `trace` in `folder`, written on first use.

    The copy is ``folder/<key>/PedalSource.fmu``, the key a digest of the FMU's bytes and
    the trace, so a changed FMU or trace has its own copy and concurrent processes may
    share `folder` (each copy is written atomically).
    """
    played, source = _trace(trace), Path(fmu)
    digest = hashlib.sha256(source.read_bytes())
    digest.update(played.digest.encode())
    copy = Path(folder) / digest.hexdigest()[:24] / f"{_MODEL}.fmu"
    if not copy.is_file():
        write_pedal_trace_fmu(source, played, copy)
    return copy
