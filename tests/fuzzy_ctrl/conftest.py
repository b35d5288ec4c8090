"""Fixtures and reference implementations for the fuzzy_ctrl tests."""

import numpy as np
import pytest

from fuzzy_ctrl import intention_fis, rate_fis


@pytest.fixture(scope="session")
def rate():
    return rate_fis()


@pytest.fixture(scope="session")
def intention():
    return intention_fis()


@pytest.fixture(scope="session")
def table_points():
    i, e = np.meshgrid(np.arange(9.0), np.arange(-5.0, 6.0), indexing="ij")
    return i, e
