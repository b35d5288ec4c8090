"""Shared pytest fixtures."""

import os
import sys
from pathlib import Path

import pytest

__all__ = ["built_fmus", "built_fmus3"]

_EXIT_STATUS = pytest.StashKey[int]()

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


def _pythonfmu_wrapper_loaded() -> bool:
    """Return whether this process has loaded an FMU binary of pythonfmu's wrapper."""
    with open("/proc/self/maps", encoding="utf-8") as maps:
        return any("/binaries/linux64/" in line for line in maps)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Keep the exit status for :func:`pytest_unconfigure`."""
    session.config.stash[_EXIT_STATUS] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """End the test process without C exit handlers once FMU binaries were loaded.

    pythonfmu 0.7.0's wrapper releases its interpreter state twice in C-level exit
    handlers, which now and then aborts the process after the tests have passed
    (docs/fmus.md, "Known problem"); the exit status stays pytest's.
    """
    if sys.platform.startswith("linux") and _pythonfmu_wrapper_loaded():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config.stash.get(_EXIT_STATUS, 0))
