"""Fixtures for the cosim tests: toy FMUs with analytic results."""

import pytest
from toy_fmus import build_toys


@pytest.fixture(scope="session")
def toys(tmp_path_factory):
    """Toy FMUs built once per session: {model identifier: path}."""
    return build_toys(tmp_path_factory.mktemp("toy_fmus"))
