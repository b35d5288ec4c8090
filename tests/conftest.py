"""Shared pytest fixtures."""

import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fnmatch import fnmatch
from pathlib import Path

import pytest

__all__ = ["built_fmus", "built_fmus3", "project_wheel", "umask", "wheelhouse"]

# pyproject's pytest `pythonpath = ["."]` keeps the project root on sys.path, so the real
# (regular) packages win over the tests/<package>/ folders, which are namespace packages.


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build the three FMUs once per test session; name -> path of the .fmu."""
    pytest.importorskip("fmpy")
    from fmus.build import build_all

    return build_all(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def built_fmus3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build the three FMI 3.0 FMUs once per test session; name -> path of the .fmu."""
    pytest.importorskip("fmpy")
    from fmus.build import build_all

    return build_all(tmp_path_factory.mktemp("fmus3"), fmi=3)


@pytest.fixture
def umask() -> Iterator[Callable[[int], None]]:
    """Return a function that sets the process's umask; the previous one is restored after."""
    previous = os.umask(0o022)
    os.umask(previous)
    yield os.umask
    os.umask(previous)


ROOT = Path(__file__).resolve().parents[1]


def _checkout_files() -> list[str]:
    """Return the checkout's files as a clone plus local changes has them (POSIX, relative).

    ``git ls-files`` (tracked and untracked, not the ignored ones); outside a git checkout,
    every file that no line of ``.gitignore`` matches.
    """
    done = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT,
        capture_output=True,
    )
    if done.returncode == 0:
        return sorted(n for n in done.stdout.decode().split("\0") if n and (ROOT / n).is_file())
    lines = (ROOT / ".gitignore").read_text(encoding="utf-8").splitlines()
    patterns = [".git", *(line.rstrip("/") for line in lines if line and line[0] != "#")]

    def ignored(rel: str) -> bool:
        return any(fnmatch(rel, p) or fnmatch(rel.rpartition("/")[2], p) for p in patterns)

    names = []
    for folder, dirs, files in os.walk(ROOT):
        base = Path(folder).relative_to(ROOT)
        dirs[:] = [d for d in dirs if not ignored((base / d).as_posix())]
        names += [rel for f in files if not ignored(rel := (base / f).as_posix())]
    return sorted(names)


@pytest.fixture(scope="session")
def top_packages() -> tuple[str, ...]:
    """The checkout's top-level packages: its folders with an ``__init__.py``."""
    return tuple(sorted(p.parent.name for p in ROOT.glob("*/__init__.py")))


@pytest.fixture(scope="session")
def package_files(top_packages: tuple[str, ...]) -> list[str]:
    """The checkout's files under its top-level packages (POSIX paths relative to the root)."""
    return [n for n in _checkout_files() if n.split("/")[0] in top_packages]


@pytest.fixture(scope="session")
def wheelhouse(pytestconfig: pytest.Config) -> Path:
    """The local wheelhouse of this environment's versions (tasks.ensure_wheelhouse)."""
    import tasks

    in_venv = sys.prefix != sys.base_prefix
    folder = Path(sys.prefix) / "wheelhouse" if in_venv else pytestconfig.cache.mkdir("wheelhouse")
    return tasks.ensure_wheelhouse(Path(sys.executable), folder)


@dataclass(frozen=True)
class BuiltWheel:
    """The project's wheel, built from a copy of the checkout, and the build's stderr."""

    path: Path
    log: str


@pytest.fixture(scope="session")
def project_wheel(tmp_path_factory: pytest.TempPathFactory, wheelhouse: Path) -> BuiltWheel:
    """Build the wheel once per session, offline, from a clean copy of the checkout.

    The copy (:func:`_checkout_files`) is what a fresh clone builds from: no stale ``build/``.
    """
    source = tmp_path_factory.mktemp("source")
    for name in _checkout_files():
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, source / name)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "--no-index"]
    cmd += ["--disable-pip-version-check", "--find-links", str(wheelhouse), "-w", str(out)]
    done = subprocess.run([*cmd, str(source)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stderr[-3000:]}"
    (path,) = out.glob("hmcvt_cosim-*.whl")
    return BuiltWheel(path, done.stderr)
