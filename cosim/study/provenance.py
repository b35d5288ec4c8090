"""What made a result: the project's version and commit, the FMUs, the machine, the steps."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy

from fmus.keys import build_key, project_version

if TYPE_CHECKING:
    from cosim.engine.system import System

__all__ = ["ENVIRONMENT_KEYS", "cpu_model", "environment", "provenance", "provenance_keys"]

ENVIRONMENT_KEYS = ("hmcvt_version", "commit", "cpu", "python", "numpy")
"""The keys of :func:`environment`: what a run of any system here shares."""


def provenance_keys(components: Iterable[str]) -> tuple[str, ...]:
    """Return the keys of :func:`provenance` for a system of these component names, in order."""
    steps = tuple(f"{name}_step_size_s" for name in components)
    return (*ENVIRONMENT_KEYS, "fmu_build_key", "step_size_s", *steps)


def provenance(system: System) -> dict[str, str | float | None]:
    """Return what made a run of `system`: the one record that every result writer uses.

    :func:`environment`, then

    - ``fmu_build_key``: the build key the system's FMUs carry (:func:`fmus.keys.build_key`;
      ``name=key`` joined by ``"; "`` where the components' keys differ; None if none has
      one),
    - ``step_size_s``: the macro step [s],
    - ``<component>_step_size_s``: each component's communication step [s].

    Returns
    -------
    dict
        :func:`provenance_keys` -> value.
    """
    keys = {c.name: _build_key(str(c.fmu)) for c in system.components}
    known = {k for k in keys.values() if k is not None}
    if len(known) > 1:
        build: str | None = "; ".join(f"{name}={key}" for name, key in keys.items())
    else:
        build = known.pop() if known else None
    macro = system.experiment.step_size_s
    steps = {
        f"{c.name}_step_size_s": float(macro if c.step_size_s is None else c.step_size_s)
        for c in system.components
    }
    return environment() | {"fmu_build_key": build, "step_size_s": float(macro), **steps}


def environment() -> dict[str, str | None]:
    """Return the project's version and commit, the CPU model, the Python and numpy versions.

    ``hmcvt_version``: :func:`fmus.keys.project_version` (``0+source`` if not installed);
    ``commit``: ``git describe --always --dirty --tags`` of the project's source folder when
    it is a git checkout, else None; ``cpu``: :func:`cpu_model`; ``python``, ``numpy``:
    their versions.
    """
    return dict(_environment())


@functools.cache
def _environment() -> dict[str, str | None]:
    return {
        "hmcvt_version": project_version(),
        "commit": _commit(Path(__file__).resolve().parents[1]),
        "cpu": cpu_model(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
    }


def cpu_model() -> str:
    """Return the CPU model (Linux: ``model name`` of /proc/cpuinfo), else the platform's."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _commit(root: Path) -> str | None:
    """Return ``git describe`` of `root` if it is a git checkout (or worktree), else None."""
    if not (root / ".git").exists():
        return None
    command = ["git", "-C", str(root), "describe", "--always", "--dirty", "--tags"]
    env = {**os.environ, "GIT_OPTIONAL_LOCKS": "0"}  # read only: never wait on a lock
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=10, env=env)
    except (OSError, subprocess.SubprocessError):  # no git, or it hangs
        return None
    return (done.stdout.strip() or None) if done.returncode == 0 else None


@functools.lru_cache(maxsize=64)
def _build_key_of(path: str, stamp: tuple[int, int]) -> str | None:
    return build_key(path)


def _build_key(path: str) -> str | None:
    """Return :func:`fmus.keys.build_key`, read once per file version."""
    try:
        stat = os.stat(path)
    except OSError:
        return None
    return _build_key_of(path, (stat.st_mtime_ns, stat.st_size))
