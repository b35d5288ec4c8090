"""What identifies a build: the hash of what goes into the FMUs, the key, the FMU's record.

:func:`build_digest` hashes everything a build puts into the FMUs; :func:`source_key` adds
the project, Python and builder versions (the user cache's folder name); every FMU built
by :func:`fmus.build.build_fmu` carries it in :data:`BUILD_INFO_ARCNAME` (:func:`build_key`
reads it back).
"""

import hashlib
import importlib.metadata
import json
import sys
import zipfile
from pathlib import Path

from fmus import wrapper_patch
from fmus.models import MODELS, check_fmi
from fmus.references import reference_files
from fmus.vendor import vendor_name, vendored_sources

__all__ = [
    "BUILD_INFO_ARCNAME",
    "build_digest",
    "build_info",
    "build_key",
    "project_version",
    "source_key",
]

BUILD_INFO_ARCNAME = "extra/hmcvt-cosim/build.json"
"""The FMU's build record: ``{"build_key": source_key(fmi), "fmi_version": fmi}``."""


def project_version() -> str:
    """Return the installed version of hmcvt-cosim (``0+source`` from a source tree)."""
    try:
        return importlib.metadata.version("hmcvt-cosim")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        return "0+source"


#: The package that builds the FMUs of each FMI version.
_BUILDER = {2: "pythonfmu", 3: "pythonfmu3"}


def build_digest(fmi: int = 2) -> str:
    """Return a hash of everything the builds of FMI version `fmi` put into the FMUs.

    It covers every vendored source file (through the models' vendor names), the
    reference files and the wrapper patch, so any change of them changes it.
    """
    fmi = check_fmi(fmi)
    digest = hashlib.sha256(Path(wrapper_patch.__file__).read_bytes())
    for name, spec in MODELS.items():
        digest.update(vendor_name(spec, vendored_sources(spec, fmi), fmi).encode() + b"\0")
        for arcname, path in sorted(reference_files(name).items()):
            digest.update(arcname.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def source_key(fmi: int = 2) -> str:
    """Return the cache key: project, Python and builder versions and the sources' hash.

    The hash (:func:`build_digest`) covers everything the build of FMI
    version `fmi` puts into the FMUs.
    """
    fmi = check_fmi(fmi)
    python = f"py{sys.version_info.major}{sys.version_info.minor}"
    builder = f"{_BUILDER[fmi]}{importlib.metadata.version(_BUILDER[fmi])}"
    return f"{project_version()}-{python}-{builder}-{build_digest(fmi)[:12]}"


def build_info(fmi: int) -> str:
    """Return the build record of FMI version `fmi` (:data:`BUILD_INFO_ARCNAME`), as JSON."""
    return json.dumps({"build_key": source_key(fmi), "fmi_version": fmi}, indent=1) + "\n"


def build_key(fmu: str | Path) -> str | None:
    """Return the build key an FMU of this project carries (:data:`BUILD_INFO_ARCNAME`).

    None for an FMU without one (not built by :func:`fmus.build.build_fmu`, or by an older version)
    or one that cannot be read.
    """
    try:
        with zipfile.ZipFile(fmu) as archive:
            key = json.loads(archive.read(BUILD_INFO_ARCNAME)).get("build_key")
    except (OSError, KeyError, ValueError, AttributeError, zipfile.BadZipFile):
        return None
    return key if isinstance(key, str) else None
