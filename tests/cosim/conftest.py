"""Fixtures for the cosim tests: toy FMUs, the FMI 2.0 study, eq. 9 step tests."""

import numpy as np
import pytest
from scipy import signal
from toy_fmus import build_toys

from cosim.identify import StepTest, identify, remove_offsets
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN


@pytest.fixture(scope="session")
def dask_cluster():
    """A local Dask cluster of two worker processes, once per session; its address."""
    pytest.importorskip("distributed")
    from cosim.batch.cluster import local_cluster

    with local_cluster(2) as cluster:
        yield cluster.scheduler_address


@pytest.fixture(scope="session")
def toys(tmp_path_factory):
    """Toy FMUs built once per session: {model identifier: path}."""
    return build_toys(tmp_path_factory.mktemp("toy_fmus"))


@pytest.fixture(scope="session")
def fmi2_study(built_fmus):
    """The paper's study (``cosim.study.runs.run_study``) on the FMI 2.0 FMUs, once per session."""
    from cosim.study.runs import run_study

    return run_study(built_fmus)


# ------------------------------------------------ step tests simulated from paper eq. 9
EQ9_SAMPLE_S = 0.005
EQ9_STEPS = (("step 0.1 at 0.5 s", 0.1, 0.5), ("step 0.2 at 0.3 s", 0.2, 0.3))
EQ9_VALIDATION_STEP = ("step 0.15 at 0.4 s", 0.15, 0.4)
EQ9_SNR_DB = 30.0
EQ9_NOISE_SEED = 0


def eq9_step(amplitude: float, step_s: float, stop_s: float = 3.0):
    """(time, u, y) of eq. 9 for a step of sigma_cmd, by scipy.signal.lsim (ZOH input)."""
    t = np.arange(round(stop_s / EQ9_SAMPLE_S) + 1) * EQ9_SAMPLE_S
    u = np.where(t >= step_s - 1e-12, amplitude, 0.0)
    _, y, _ = signal.lsim(signal.TransferFunction([EQ9_GAIN], EQ9_DENOMINATOR), u, t, interp=False)
    return t, u, y


def _eq9_tests(snr_db):
    """Estimation and validation StepTests of eq. 9: offsets added, then removed.

    White Gaussian measurement noise with power mean(y^2) / 10^(snr_db / 10) per test
    (seeded) when snr_db is given.
    """
    rng = np.random.default_rng(EQ9_NOISE_SEED)
    tests = []
    for name, amplitude, step_s in (*EQ9_STEPS, EQ9_VALIDATION_STEP):
        t, u, y = eq9_step(amplitude, step_s)
        if snr_db is not None:
            y = y + rng.normal(0.0, np.sqrt(np.mean(y**2) / 10 ** (snr_db / 10)), y.size)
        tests.append(remove_offsets(StepTest(t, u + 0.3, y + 0.08, name)))
    return tests[:-1], tests[-1:]


@pytest.fixture(scope="session")
def eq9_tests():
    """Noise-free (estimation, validation) step tests of eq. 9."""
    return _eq9_tests(None)


@pytest.fixture(scope="session")
def eq9_noisy_tests():
    """(estimation, validation) step tests of eq. 9 at 30 dB SNR (seeded)."""
    return _eq9_tests(EQ9_SNR_DB)


@pytest.fixture(scope="session")
def eq9_identified(eq9_tests):
    """identify() on the noise-free eq. 9 tests, all 12 candidates."""
    return identify(*eq9_tests)


@pytest.fixture(scope="session")
def eq9_noisy_identified(eq9_noisy_tests):
    """identify() on the 30 dB eq. 9 tests, all 12 candidates."""
    return identify(*eq9_noisy_tests)
