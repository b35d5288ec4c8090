"""An FMU file checked before any of its code is loaded: archive, description, shared library.

A truncated shared library is mapped by the dynamic loader and kills the process with
``SIGBUS`` when a page past its end is touched; garbage or a library of another FMU makes
fmpy raise an unhelpful exception. :func:`check_fmu` refuses all of these with one sentence
before the library is loaded, once per FMU content (a SHA-256 of the file).
"""

from __future__ import annotations

import hashlib
import platform
import struct
import zipfile
from pathlib import Path

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from cosim.errors import ConfigurationError

__all__ = [
    "FMI_VERSIONS",
    "check_fmu",
    "check_fmus",
    "file_digest",
    "library_member",
    "library_problem",
]

FMI_VERSIONS = ("2.0", "3.0")
"""The FMI versions (``fmiVersion``) of the co-simulation FMUs the master runs."""

_REQUIRED = {
    "2.0": ("fmi2Instantiate", "fmi2DoStep"),
    "3.0": ("fmi3InstantiateCoSimulation", "fmi3DoStep"),
}
"""Functions the master calls that only a co-simulation library of that FMI version has."""

_ELF_MACHINES = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183}
_PT_LOAD, _SHT_NOBITS, _SHT_DYNSYM = 1, 8, 11

_CHECKED: dict[str, ModelDescription | str] = {}


def file_digest(path: Path) -> str:
    """Return the SHA-256 of a file's bytes (hex); the key of the FMU caches.

    Raises
    ------
    ConfigurationError
        If the file cannot be read.
    """
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError as err:
        raise ConfigurationError([f"cannot read the FMU {path}: {err.strerror}"]) from err


def check_fmu(path: str | Path, name: str | None = None) -> ModelDescription:
    """Return the modelDescription of a co-simulation FMU that is safe to load here.

    Refused: a file that is not a zip archive or has no readable modelDescription.xml, an
    FMI version other than 2.0 and 3.0, no CoSimulation, no shared library
    ``binaries/<platform>/<modelIdentifier>`` for this platform (or one named after
    another model), and on Linux a library that is not a complete ELF shared object for
    this CPU exporting the FMI functions the master calls (:func:`library_problem`).
    The verdict is kept per content of the file, so a study or a sweep checks each FMU
    once per process.

    Parameters
    ----------
    path : path
        The ``.fmu`` file.
    name : str or None
        Instance name, for the message.

    Raises
    ------
    ConfigurationError
        One sentence naming the component, the file and what is wrong with it.
    """
    path = Path(path)
    digest = file_digest(path)
    verdict = _CHECKED.get(digest)
    if verdict is None:
        verdict = _CHECKED[digest] = _verdict(path)
    if isinstance(verdict, str):
        who = f"component {name!r}: " if name else ""
        raise ConfigurationError([f"{who}{path}: {verdict}"])
    return verdict


def check_fmus(fmus: dict[str, Path]) -> dict[str, Path]:
    """Return ``fmus`` (model -> file) once :func:`check_fmu` accepts every file.

    Raises
    ------
    ConfigurationError
        Listing every refused file.
    """
    problems = []
    for path in fmus.values():
        try:
            check_fmu(path)
        except ConfigurationError as err:
            problems += err.problems
    if problems:
        raise ConfigurationError(problems)
    return fmus


def _verdict(path: Path) -> ModelDescription | str:
    """Return the modelDescription, or what is wrong with the FMU (after its path and ": ")."""
    try:
        md = read_model_description(str(path))
    except Exception as err:  # fmpy raises ValidationError, BadZipFile, KeyError, XML errors
        text = " ".join(str(err).split()) or type(err).__name__
        return f"not a valid FMI 2.0 or 3.0 FMU ({text})"
    if md.fmiVersion not in FMI_VERSIONS or md.coSimulation is None:
        kind = "with" if md.coSimulation is not None else "without"
        return f"not an FMI 2.0 or 3.0 co-simulation FMU: FMI {md.fmiVersion} {kind} CoSimulation"
    member = library_member(md)
    with zipfile.ZipFile(path) as archive:
        names = archive.namelist()
        if member not in names:
            folder = member.rpartition("/")[0] + "/"
            here = sorted(n[len(folder) :] for n in names if n.startswith(folder) and n != folder)
            found = f"; {folder} holds {', '.join(here)}" if here else ""
            mi = md.coSimulation.modelIdentifier
            return f"no {member} (the library of modelIdentifier {mi!r}) for this platform{found}"
        try:
            data = archive.read(member)
        except (zipfile.BadZipFile, OSError, EOFError) as err:
            return f"damaged: {member} cannot be read ({err})"
    if platform.system() != "Linux":  # the ELF check below is for Linux's loader
        return md
    problem = library_problem(data, _REQUIRED[md.fmiVersion])
    return md if problem is None else f"{member} {problem}; refused before loading it"


def library_member(md: ModelDescription) -> str:
    """Return the archive member of the shared library fmpy loads for this platform."""
    fmi3 = md.fmiVersion == "3.0"
    folder = fmpy.platform_tuple if fmi3 else fmpy.platform
    return f"binaries/{folder}/{md.coSimulation.modelIdentifier}{fmpy.sharedLibraryExtension}"


def library_problem(data: bytes, functions: tuple[str, ...] = ()) -> str | None:
    """Return why ``data`` is not a loadable 64-bit ELF shared library here, or None.

    Checked: the ELF identification, the type (a shared object) and the CPU; that the
    program headers, every loaded segment, the section headers and every section lie
    within the file (a truncated file fails here: the loader would map pages past its
    end and the process would die of SIGBUS); that the dynamic symbol table defines
    ``functions``.

    Parameters
    ----------
    data : bytes
        The file's content.
    functions : tuple of str
        Names the library must export.
    """
    size = len(data)
    if size < 64 or data[:4] != b"\x7fELF":
        return "is not an ELF shared library (no ELF header)"
    if data[4] != 2 or data[5] != 1:
        return "is not a 64-bit little-endian ELF file"
    head = struct.unpack_from("<HHIQQQIHHHHHH", data, 16)
    e_type, machine, phoff, shoff = head[0], head[1], head[4], head[5]
    phentsize, phnum, shentsize, shnum = head[8], head[9], head[10], head[11]
    if e_type != 3:
        return f"is not a shared library (ELF type {e_type})"
    cpu = platform.machine().lower()
    if _ELF_MACHINES.get(cpu, machine) != machine:
        return f"is built for another CPU (ELF machine {machine}, this one is {cpu})"
    if phentsize != 56 or (shnum and shentsize != 64):
        return "is damaged (unexpected ELF header sizes)"
    needed = max(phoff + phnum * phentsize, shoff + shnum * shentsize)
    for k in range(phnum if phoff + phnum * phentsize <= size else 0):
        p_type, _, offset, _, _, filesz = struct.unpack_from("<IIQQQQ", data, phoff + 56 * k)
        if p_type == _PT_LOAD:
            needed = max(needed, offset + filesz)
    sections = []
    if shoff + shnum * shentsize <= size:
        for k in range(shnum):
            fields = struct.unpack_from("<IIQQQQII", data, shoff + 64 * k)
            sections.append(fields)
            if fields[1] != _SHT_NOBITS:
                needed = max(needed, fields[4] + fields[5])
    if needed > size:
        return f"is truncated or damaged: {size} bytes, its ELF headers need {needed}"
    missing = [f for f in functions if f not in _exported(data, sections)]
    if missing and any(s[1] == _SHT_DYNSYM for s in sections):
        return f"does not export {', '.join(missing)}: it is not this FMU's library"
    return None


def _exported(data: bytes, sections: list[tuple[int, ...]]) -> set[str]:
    """Return the names the dynamic symbol table defines (empty without one)."""
    names: set[str] = set()
    for _, kind, _, _, offset, size, link, _ in sections:
        if kind != _SHT_DYNSYM or link >= len(sections):
            continue
        strings = sections[link][4]
        for at in range(offset, offset + size - 23, 24):
            name, _, _, shndx = struct.unpack_from("<IBBH", data, at)
            if shndx:  # 0: undefined here, imported from another library
                end = data.find(b"\0", strings + name)
                names.add(data[strings + name : end].decode("utf-8", "replace"))
    return names
