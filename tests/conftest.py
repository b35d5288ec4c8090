"""Shared pytest fixtures."""

import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

__all__ = ["built_fmus", "built_fmus3", "umask"]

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
