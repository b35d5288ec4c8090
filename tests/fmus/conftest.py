"""Fixtures that open the built FMUs (FMI 2.0 and 3.0) through fmpy only."""

from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from fmpy import extract
from fmu_instance import Instance

__all__ = ["Instance"]


@pytest.fixture(scope="session")
def unzipped(built_fmus: dict[str, Path]) -> dict[str, Path]:
    """Extract each built FMU once per session."""
    return {name: Path(extract(str(path))) for name, path in built_fmus.items()}


@pytest.fixture(scope="session")
def unzipped3(built_fmus3: dict[str, Path]) -> dict[str, Path]:
    """Extract each built FMI 3.0 FMU once per session."""
    return {name: Path(extract(str(path))) for name, path in built_fmus3.items()}


def _factory(folders: dict[str, Path]) -> Iterator[Callable[..., Instance]]:
    created: list[Instance] = []

    def make(model: str, name: str = "inst") -> Instance:
        created.append(Instance(folders[model], name))
        return created[-1]

    yield make
    for inst in created:
        inst.fmu.freeInstance()


@pytest.fixture
def instantiate(unzipped: dict[str, Path]) -> Iterator[Callable[..., Instance]]:
    """Return a factory of FMI 2.0 FMU instances; frees them after the test."""
    yield from _factory(unzipped)


@pytest.fixture
def instantiate3(unzipped3: dict[str, Path]) -> Iterator[Callable[..., Instance]]:
    """Return a factory of FMI 3.0 FMU instances; frees them after the test."""
    yield from _factory(unzipped3)
