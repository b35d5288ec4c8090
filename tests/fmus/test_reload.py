"""Loading the built FMUs again and again in one process, through fmpy only.

pythonfmu 0.7.0's fmi2Instantiate steals one reference from the entry module's
globals each time (see ``fmus/entry.py``, ``_ENTRY_FMI2``). The repeated loads run in a
subprocess, so that a crash is reported as a failed test instead of killing pytest.
"""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

pytest.importorskip("fmpy")

from fmus.models import MODELS
from fmus.references import reference_inputs

pytestmark = pytest.mark.integration

NAMES = list(MODELS)
H = 0.01  # communication step [s]

RELOAD = textwrap.dedent(
    """
    import gc, json, sys
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Slave

    LOADS = int(sys.argv[1])
    paths = sys.argv[2:]

    def run_slave(unzipdir):
        md = read_model_description(unzipdir)
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        reals = [v.valueReference for v in outputs if v.type == "Real"]
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="again",
        )
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(20):
            fmu.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
        values = fmu.getReal(reals)
        fmu.terminate()
        fmu.freeInstance()
        return values

    def debt(d):
        # references to d that no object holds (0 for a healthy dict, compared below)
        held = sum(x is d for r in gc.get_referrers(d) for x in gc.get_referents(r))
        return sys.getrefcount(d) - held

    report = {"simulate": {}, "same_dir": {}, "fresh_dir": {}}
    for path in paths:
        report["simulate"][path] = [
            simulate_fmu(path, stop_time=0.2, output_interval=0.01).tolist()
            for _ in range(LOADS)
        ]
        gc.collect()
        unzipdir = extract(path)
        report["same_dir"][path] = [run_slave(unzipdir) for _ in range(LOADS)]
        report["fresh_dir"][path] = [run_slave(extract(path)) for _ in range(LOADS)]
        gc.collect()
    for _ in range(LOADS):  # all three in turn, again
        for path in paths:
            report["simulate"][path].append(
                simulate_fmu(path, stop_time=0.2, output_interval=0.01).tolist()
            )
    gc.collect()
    control = debt(json.__dict__)
    report["debt"] = {
        name: debt(module.__dict__) - control
        for name, module in sys.modules.items()
        if name.startswith("hmcvt_fmu_") and name.endswith("_slave")
    }
    print(json.dumps(report))
    """
)


@pytest.fixture(scope="module")
def reloaded(built_fmus):
    """Report of the subprocess that loads every built FMU many times."""
    paths = [str(built_fmus[n]) for n in NAMES]
    done = subprocess.run(
        [sys.executable, "-X", "dev", "-c", RELOAD, "3", *paths],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, f"exit status {done.returncode}\n{done.stderr[-3000:]}"
    return {"paths": dict(zip(NAMES, paths, strict=True))} | json.loads(
        done.stdout.strip().splitlines()[-1]
    )


@pytest.mark.parametrize("name", NAMES)
def test_fmu_simulate_six_times_in_one_process_gives_one_result(reloaded, name):
    runs = reloaded["simulate"][reloaded["paths"][name]]
    assert len(runs) == 6  # 3 in a row, then 3 more interleaved with the other FMUs
    assert all(run == runs[0] for run in runs[1:])


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("where", ["same_dir", "fresh_dir"])
def test_fmu_instantiate_and_free_three_times_in_one_process(reloaded, name, where):
    runs = reloaded[where][reloaded["paths"][name]]
    assert len(runs) == 3
    assert np.all(np.isfinite(runs))
    assert all(run == runs[0] for run in runs[1:])


def test_fmu_entry_module_keeps_exact_reference_count(reloaded):
    # an entry module that compensated with a list of references to its own globals
    # left the count one below the real references per instantiation (12 here)
    assert len(reloaded["debt"]) == len(NAMES)
    assert reloaded["debt"] == dict.fromkeys(reloaded["debt"], 0)


def _signals(model):
    table = reference_inputs(model)
    names = table.dtype.names[1:]
    return lambda t: {n: float(np.interp(t, table["time"], table[n])) for n in names}


def test_fmus_of_all_models_and_two_plants_coexist(instantiate):
    plant_in = _signals("HmcvtPlant")
    ctrl_in = _signals("FuzzyStartController")

    def other(t):  # a second plant with different inputs
        return {"pedal": 0.3, "sigma_cmd": min(1.0, 0.2 * t)}

    solo = {
        "a": instantiate("HmcvtPlant", "solo_a").initialize().run(0.0, 80, H, plant_in),
        "b": instantiate("HmcvtPlant", "solo_b").initialize().run(0.0, 80, H, other),
        "ctrl": instantiate("FuzzyStartController", "solo_c").initialize().run(0.0, 80, H, ctrl_in),
        "pedal": instantiate("PedalSource", "solo_p").initialize().run(0.0, 80, H),
    }
    insts = {
        "a": (instantiate("HmcvtPlant", "plant_a").initialize(), plant_in),
        "ctrl": (instantiate("FuzzyStartController", "ctrl").initialize(), ctrl_in),
        "b": (instantiate("HmcvtPlant", "plant_b").initialize(), other),
        "pedal": (instantiate("PedalSource", "pedal").initialize(), None),
    }
    rows = {key: [] for key in insts}
    for k in range(80):  # interleaved, step by step
        for key, (inst, inputs) in insts.items():
            rows[key].append(inst.run(k * H, 1, H, inputs)[0])
    for key, expected in solo.items():
        np.testing.assert_array_equal(np.array(rows[key]), expected, err_msg=key)
    assert not np.array_equal(solo["a"], solo["b"])
