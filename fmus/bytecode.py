"""The bytecode of an FMU's modules, added to the FMU for the Python that builds it."""

import py_compile
import sys
import zipfile
from pathlib import Path

__all__ = ["add_bytecode"]


def add_bytecode(fmu: Path, work: Path) -> None:
    """Add to ``fmu`` the bytecode of its modules, for the Python that builds it.

    A host extracts an FMU into a new folder for each process, so Python would compile the
    FMU's modules at every load (about 0.05 s of a whole-process run per FMU here). Each
    ``resources/**/X.py`` gets ``__pycache__/X.<cache tag>.pyc``, checked against the hash of
    its source (PEP 552): Python uses it only while it matches the source; a Python of another
    version ignores it and compiles as before.

    Parameters
    ----------
    fmu : Path
        The FMU archive, changed in place.
    work : Path
        A folder for the compiled files (created).
    """
    tag = sys.implementation.cache_tag
    if tag is None:  # an implementation without bytecode files
        return
    with zipfile.ZipFile(fmu) as archive:
        sources = [
            n for n in archive.namelist() if n.startswith("resources/") and n.endswith(".py")
        ]
        archive.extractall(work, sources)
    with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        for name in sources:
            folder, _, file = name.rpartition("/")
            compiled = work / f"{name}c"
            py_compile.compile(
                str(work / name),
                cfile=str(compiled),
                dfile=name,
                doraise=True,
                invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH,
            )
            archive.write(compiled, f"{folder}/__pycache__/{file[:-3]}.{tag}.pyc")
