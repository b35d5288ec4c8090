"""The FMUs on demand: built once per version, FMI version and sources into the user cache."""

import os
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

import platformdirs

from fmus.build import build_all
from fmus.keys import source_key
from fmus.models import FMI_VERSIONS, MODELS, check_fmi
from hmcvt_ports.files import new_temporary

__all__ = ["cache_dir", "cached_fmus"]

_PREFIX = "fmus-"
#: A folder of other sources is removed after a build once unused this long [s]: another
#: checkout or version that runs at the same time keeps its FMUs (each use touches them).
STALE_AFTER_S = 86400.0


def _prefix(fmi: int) -> str:
    return f"{_PREFIX}fmi{fmi}-"


def cache_dir() -> Path:
    """Return the user cache folder of this toolkit (platformdirs; ``XDG_CACHE_HOME`` on Linux)."""
    return platformdirs.user_cache_path("hmcvt-cosim")


def cached_fmus(notify: Callable[[str], None] | None = None, *, fmi: int = 2) -> dict[str, Path]:
    """Return the three FMUs from the user cache, building them first if needed.

    The FMUs of FMI version `fmi` live in ``<cache_dir>/fmus-fmi<fmi>-<source_key>/``
    (:func:`fmus.keys.source_key`): a build for another version or other sources has another
    folder, so a stale cache is never used; folders of other keys of the same FMI version
    are removed after a build once unused for :data:`STALE_AFTER_S` (and folders of the
    layout before FMI 3.0 variants existed, ``fmus-<key>``), so that a process of another
    checkout or version running at the same time keeps its FMUs; every use touches the
    folder. The build goes into a temporary folder that is renamed into place, so concurrent
    processes never see a half-built cache.

    Parameters
    ----------
    notify : callable or None
        Called with one line when a build starts (default: print to stderr).

    Returns
    -------
    dict
        modelIdentifier -> path of the FMU.
    """
    fmi = check_fmi(fmi)
    root = cache_dir()
    folder = root / f"{_prefix(fmi)}{source_key(fmi)}"
    fmus = {name: folder / f"{name}.fmu" for name in MODELS}
    if all(p.is_file() for p in fmus.values()):
        os.utime(folder)  # in use: not stale for other sources' builds
        return fmus
    say = notify or (lambda line: print(line, file=sys.stderr, flush=True))
    say(f"building the FMI {fmi}.0 FMUs once into {folder} (reused by later runs)")
    root.mkdir(parents=True, exist_ok=True)
    staging = new_temporary(root, ".build-", directory=True)  # the umask's mode, not 0700
    try:
        build_all(staging, fmi=fmi)
        try:
            staging.rename(folder)
        except OSError:  # another process finished the same build first
            if not all(p.is_file() for p in fmus.values()):
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    others = {_prefix(v) for v in FMI_VERSIONS if v != fmi}
    now = time.time()
    for old in root.glob(f"{_PREFIX}*"):
        if old != folder and not old.name.startswith(tuple(others)):
            try:
                unused = now - old.stat().st_mtime > STALE_AFTER_S
            except OSError:  # removed meanwhile
                continue
            if unused:
                shutil.rmtree(old, ignore_errors=True)
    return fmus
