"""Property-based FMI call-sequence fuzzing of the six FMUs (tests/fmus/fmi_fuzz.py).

CI runs :data:`CI_SEQUENCES` hypothesis programs per FMU and FMI version with a fixed seed,
in worker subprocesses (two at a time), so a crash or a hang is counted and named with its
program instead of ending the session; the soak (tests/fmus/soak_fmi.py, outside CI) runs
10,000 per FMU (docs/fmus.md, "Fuzzing"). The regression programs replay, in process, the
deviations the fuzzing found and that the adapters now handle.
"""

import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from fmi_fuzz import FmuInfo, FuzzSummary, Runner, fuzz, run_program

from fmus.models import MODELS

pytestmark = pytest.mark.integration

#: Programs per FMU in CI, by FMI version (issue 12: at least 500 per FMU); the soak runs
#: 10,000 of each.
CI_SEQUENCES = {2: 500, 3: 500}
CI_SEED = 12  # fixed: the programs and so any failure reproduce
NAMES = list(MODELS)


@pytest.fixture(scope="module")
def summaries(built_fmus, built_fmus3, tmp_path_factory) -> dict[tuple[str, int], FuzzSummary]:
    """Fuzz all six FMUs, two workers at a time; (model, FMI version) -> summary."""
    folder = tmp_path_factory.mktemp("fuzz")
    jobs = {(n, fmi): fmus[n] for fmi, fmus in ((2, built_fmus), (3, built_fmus3)) for n in NAMES}
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {
            key: pool.submit(fuzz, Path(path), CI_SEED, CI_SEQUENCES[key[1]], folder)
            for key, path in jobs.items()
        }
        return {key: future.result() for key, future in futures.items()}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_fuzzed_fmu_keeps_every_documented_promise(summaries, name, fmi):
    summary, n = summaries[name, fmi], CI_SEQUENCES[fmi]
    assert summary.sequences == n
    assert summary.crashes == [] and summary.hangs == [], (summary.crashes + summary.hangs)[0]
    first = json.dumps(summary.mismatches[:1])
    assert summary.mismatch_count == 0, f"{summary.mismatch_count} programs failed; first: {first}"
    # the programs reach what they are meant to test (a generator that degenerates fails here)
    stats = summary.stats
    assert stats["step OK"] > 4 * n and stats["step discarded"] > n
    assert stats["value accepted"] > n / 3 and stats["value refused"] > n / 10
    assert stats["replays"] > n / 2 and stats["calls replayed"] > n
    assert stats["solo reruns"] > n / 8 and stats["transfer"] > n / 20
    assert min(stats["corrupt"], stats["reset"], stats["new"], stats["terminate"]) > n / 10


def test_fuzz_counts_a_crash_and_a_hang_with_their_program(built_fmus, tmp_path):
    """The accounting itself: a worker that segfaults or hangs is counted, the rest run."""
    env = {"HMCVT_FUZZ_CRASH_AT": "2", "HMCVT_FUZZ_HANG_AT": "5"}
    summary = fuzz(built_fmus["PedalSource"], 3, 8, tmp_path, timeout_s=2.0, env=env)
    assert summary.sequences == 8 and summary.mismatch_count == 0
    [crash], [hang] = summary.crashes, summary.hangs
    assert crash["index"] == 2 and crash["status"] == -11 and crash["program"]
    assert hang["index"] == 5 and "Timeout (0:00:02)" in hang["stderr"] and hang["program"]


#: Programs that broke a documented promise before the adapters handled them (docs/fmus.md);
#: a variable is named here, its value reference is read from the modelDescription.
REGRESSIONS = {
    # an in-range but absurd parameter made the library overflow: the state save raised
    # OverflowError into the wrapper (fmi2Fatal, instance destroyed)
    "overflowing parameter": (
        "HmcvtPlant",
        [
            ["setup", 0, 0.0],
            ["enter", 0, 0.0],
            ["set", 0, "vehicle_wheel_radius", "float", 1.6e267],
            ["exit", 0],
            ["step", 0, "now", 0.01],
            ["save", 0, False],
            ["get", 0, "engine_speed", "float"],
        ],
    ),
    # initialization entered again in step mode restarted the run from its initial state
    "initialization twice": (
        "FuzzyStartController",
        [
            ["enter", 0, 0.0],
            ["exit", 0],
            ["run", 0, 10, 0.06],
            ["enter", 0, 0.0],
            ["exit", 0],
            ["step", 0, "now", 0.06],
        ],
    ),
    # an output could be set (the getter returned the host's value until the next step)
    "output set": ("PedalSource", [["setup", 0, 0.0], ["set", 0, "pedal", "float", 0.25]]),
    # a terminated instance went on stepping and taking values
    "after terminate": (
        "HmcvtPlant",
        [
            ["setup", 0, 0.0],
            ["enter", 0, 0.0],
            ["exit", 0],
            ["terminate", 0],
            ["set", 0, "pedal", "float", 0.5],
            ["step", 0, "now", 0.01],
            ["reset", 0],
        ],
    ),
    # a non-finite start time stayed a fault after a finite one was given
    "start time fixed": (
        "PedalSource",
        [
            ["setup", 0, float("nan")],
            ["setup", 0, 1.0],
            ["enter", 0, 0.0],
            ["exit", 0],
            ["step", 0, "now", 0.01],
        ],
    ),
}


@pytest.mark.parametrize("case", REGRESSIONS)
def test_fuzz_regression_program_keeps_the_promises(unzipped, case):
    model, program = REGRESSIONS[case]
    runner = Runner(FmuInfo.read(unzipped[model]))
    vr = {v.name: v.vr for v in runner.info.variables}
    program = [
        [op[0], op[1], vr[op[2]], *op[3:]] if op[0] in ("set", "get") else op for op in program
    ]
    try:
        assert run_program(runner, program) == []
    finally:
        for i in range(3):
            runner.drop(i)
