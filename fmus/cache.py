"""The FMUs on demand: built once per version and sources into the user cache, then reused."""

import importlib.metadata
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from fmus.build import MODELS, build_all, build_digest

__all__ = ["cache_dir", "cached_fmus", "source_key"]

_PREFIX = "fmus-"


def _version() -> str:
    try:
        return importlib.metadata.version("hmcvt-cosim")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        return "0+source"


def source_key() -> str:
    """Return the cache key: project, Python and pythonfmu versions and the sources' hash.

    The hash (:func:`fmus.build.build_digest`) covers everything the build puts into
    the FMUs.
    """
    python = f"py{sys.version_info.major}{sys.version_info.minor}"
    pythonfmu = importlib.metadata.version("pythonfmu")
    return f"{_version()}-{python}-pythonfmu{pythonfmu}-{build_digest()[:12]}"


def cache_dir() -> Path:
    """Return the user cache folder of this toolkit (platformdirs; ``XDG_CACHE_HOME`` on Linux)."""
    import platformdirs

    return platformdirs.user_cache_path("hmcvt-cosim")


def cached_fmus(notify: Callable[[str], None] | None = None) -> dict[str, Path]:
    """Return the three FMUs from the user cache, building them first if needed.

    The FMUs live in ``<cache_dir>/fmus-<source_key>/``: a build for another version or
    other sources has another folder, so a stale cache is never used; folders of other
    keys are removed after a build. The build goes into a temporary folder that is renamed
    into place, so concurrent processes never see a half-built cache.

    Parameters
    ----------
    notify : callable or None
        Called with one line when a build starts (default: print to stderr).

    Returns
    -------
    dict
        modelIdentifier -> path of the FMU.
    """
    root = cache_dir()
    folder = root / f"{_PREFIX}{source_key()}"
    fmus = {name: folder / f"{name}.fmu" for name in MODELS}
    if all(p.is_file() for p in fmus.values()):
        return fmus
    say = notify or (lambda line: print(line, file=sys.stderr, flush=True))
    say(f"building the FMUs once into {folder} (reused by later runs)")
    root.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    try:
        build_all(staging)
        try:
            staging.rename(folder)
        except OSError:  # another process finished the same build first
            if not all(p.is_file() for p in fmus.values()):
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    for old in root.glob(f"{_PREFIX}*"):
        if old != folder:
            shutil.rmtree(old, ignore_errors=True)
    return fmus
