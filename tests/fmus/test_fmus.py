"""The three built FMUs, exercised through fmpy only."""

import json
import subprocess
import sys
import textwrap
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.util import read_csv, validate_result  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from fmus.models import MODELS  # noqa: E402
from fmus.references import REFERENCE_ARCDIR, reference_inputs  # noqa: E402

pytestmark = pytest.mark.integration

NAMES = list(MODELS)
PROJECT = Path(__file__).resolve().parents[2]
H = 0.01  # communication step of the direct fmpy runs [s]
DISCARD = 2


def input_signals(model: str) -> Callable[[float], dict[str, float]] | None:
    """Return t -> inputs, interpolated from the model's reference inputs."""
    table = reference_inputs(model)
    if table is None:
        return None
    names = table.dtype.names[1:]
    return lambda t: {n: float(np.interp(t, table["time"], table[n])) for n in names}


def library_run(
    model: str, changes: Mapping[str, Any], t0: float, steps: int, h: float, outputs: list[str]
) -> np.ndarray:
    """Run the plain library object with the FMU's stepping; (step, output)."""
    if model == "PedalSource":
        from hmcvt_plant.driver import (
            PedalProfile,
            default_pedal_params,
            pedal_params_from_flat,
            pedal_params_to_flat,
        )

        flat = pedal_params_to_flat(default_pedal_params()) | dict(changes)
        sim = PedalProfile(pedal_params_from_flat(flat), start_time_s=t0)
    elif model == "HmcvtPlant":
        from hmcvt_plant import MODELS as PLANT_MODELS
        from hmcvt_plant import Plant, default_params, params_from_flat, params_to_flat

        extra = dict(changes)
        kind = PLANT_MODELS[extra.pop("plant_model", 0)]
        sim = Plant(params_from_flat(params_to_flat(default_params()) | extra), model=kind)
    else:
        from fuzzy_ctrl import (
            StartController,
            default_controller_params,
            params_from_flat,
            params_to_flat,
        )

        flat = params_to_flat(default_controller_params()) | dict(changes)
        sim = StartController(params_from_flat(flat))
    signals = input_signals(model)
    rows = []
    for k in range(steps):
        t = t0 + k * h
        sim.step(t, h, {} if signals is None else signals(t))
        out = sim.outputs()
        rows.append([float(out[n]) for n in outputs])
    return np.array(rows)


#: A non-default parameter value per model.
CHANGES = {
    "PedalSource": {"ramp_opening": 0.9},
    "HmcvtPlant": {"plant_model": 1},
    "FuzzyStartController": {"control_scale_factor": 0.002},
}


def md_root(path: Path) -> ElementTree.Element:
    with zipfile.ZipFile(path) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


# -- model description ------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmu_validate_reports_no_problem(built_fmus, name):
    assert validate_fmu(str(built_fmus[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_fmu_model_description_complete(built_fmus, name):
    root = md_root(built_fmus[name])
    cs = root.find("CoSimulation").attrib
    assert cs["needsExecutionTool"] == "false"
    assert cs["canGetAndSetFMUstate"] == cs["canSerializeFMUstate"] == "true"
    assert root.find("DefaultExperiment") is not None
    units = {u.get("name"): u for u in root.find("UnitDefinitions")}
    variables = list(root.find("ModelVariables"))
    for sv in variables:
        typed = sv[0]
        assert sv.get("description").endswith("]"), sv.get("name")
        if typed.tag == "Real":
            assert typed.get("unit") in units
        if sv.get("causality") == "output" and typed.tag != "Real":
            assert sv.get("variability") == "discrete"
    structure = root.find("ModelStructure")
    outputs = [i + 1 for i, sv in enumerate(variables) if sv.get("causality") == "output"]
    assert [int(u.get("index")) for u in structure.find("Outputs")] == outputs
    assert all(u.get("dependencies") == "" for u in structure.find("Outputs"))
    assert [int(u.get("index")) for u in structure.find("InitialUnknowns")] == outputs


def test_fmu_display_units_declared(built_fmus):
    root = md_root(built_fmus["HmcvtPlant"])
    display = {
        u.get("name"): {d.get("name"): float(d.get("factor")) for d in u.findall("DisplayUnit")}
        for u in root.find("UnitDefinitions")
    }
    assert display["rad/s"]["rpm"] == pytest.approx(60.0 / (2.0 * np.pi))
    assert display["Pa"]["MPa"] == 1e-6
    assert display["m/s"]["km/h"] == 3.6


# -- results ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmu_matches_embedded_reference(built_fmus, tmp_path, name):
    with zipfile.ZipFile(built_fmus[name]) as archive:
        archive.extractall(tmp_path, [m for m in archive.namelist() if m.startswith("extra/")])
    folder = tmp_path / REFERENCE_ARCDIR
    assert (folder / "fmi-ls-manifest.xml").is_file() and (folder / "readme.md").is_file()
    inputs = folder / f"{name}_in.csv"
    result = simulate_fmu(
        str(built_fmus[name]), input=read_csv(inputs) if inputs.exists() else None
    )
    assert validate_result(result, read_csv(folder / f"{name}_out.csv")) == 0


@pytest.mark.parametrize("name", NAMES)
def test_fmu_default_simulation_is_finite(built_fmus, name):
    result = simulate_fmu(str(built_fmus[name]))
    stop = float(md_root(built_fmus[name]).find("DefaultExperiment").get("stopTime"))
    assert result["time"][-1] == pytest.approx(stop)
    for column in result.dtype.names:
        assert np.all(np.isfinite(result[column].astype(float))), column


LIBRARY_CASES = [
    ("PedalSource", {"profile": 0}),
    ("PedalSource", {"profile": 1, "ramp_rise_time": 0.0}),
    ("PedalSource", {"profile": 1}),
    ("PedalSource", {"profile": 2}),
    ("PedalSource", {"profile": 3}),
    ("HmcvtPlant", {}),
    ("HmcvtPlant", {"plant_model": 1}),
    ("HmcvtPlant", {"plant_model": 1, "identified_gain": 0.3, "identified_a3": 0.002}),
    ("FuzzyStartController", {}),
    ("FuzzyStartController", {"control_lookup_mode": 1}),
    ("FuzzyStartController", {"control_lookup_mode": 2}),
]


@pytest.mark.parametrize(("name", "changes"), LIBRARY_CASES)
def test_fmu_matches_plain_library(instantiate, name, changes):
    inst = instantiate(name).initialize(start_time=0.0, **changes)
    fmu = inst.run(0.0, 400, H, input_signals(name))
    plain = library_run(name, changes, 0.0, 400, H, inst.outputs)
    assert np.max(np.abs(fmu - plain)) <= 1e-12
    assert inst.errors() == []


def test_pedal_fmu_honours_start_time(instantiate):
    inst = instantiate("PedalSource").initialize(start_time=2.0)
    assert inst.get("pedal") == pytest.approx(0.3)
    fmu = inst.run(2.0, 50, H)
    assert np.array_equal(fmu, library_run("PedalSource", {}, 2.0, 50, H, ["pedal"]))


# -- state, reset, instances ------------------------------------------------------------------
@pytest.mark.parametrize("name", NAMES)
def test_fmu_state_restore_is_bit_identical(instantiate, name):
    signals = input_signals(name)
    inst = instantiate(name).initialize()
    inst.run(0.0, 150, H, signals)
    state = inst.fmu.getFMUstate()
    first = inst.run(1.5, 100, H, signals)
    inst.fmu.setFMUstate(state)
    again = inst.run(1.5, 100, H, signals)
    serialized = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    assert np.array_equal(first, again)

    fresh = instantiate(name, "fresh")
    restored = fresh.fmu.deSerializeFMUstate(serialized)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    assert np.array_equal(fresh.run(1.5, 100, H, signals), first)
    assert inst.errors() == fresh.errors() == []


@pytest.mark.parametrize("name", NAMES)
def test_fmu_reset_returns_to_initial_state(instantiate, name):
    signals = input_signals(name)
    reference = instantiate(name, "reference").initialize().run(0.0, 100, H, signals)
    inst = instantiate(name)
    [(param, value)] = CHANGES[name].items()
    start = inst.get(param)
    inst.initialize(**CHANGES[name]).run(0.0, 60, H, signals)
    assert inst.get(param) == value
    inst.fmu.reset()
    assert inst.get(param) == start
    assert np.array_equal(inst.initialize().run(0.0, 100, H, signals), reference)


@pytest.mark.parametrize("name", NAMES)
def test_fmu_two_instances_do_not_share_state(instantiate, name):
    signals, changes = input_signals(name), CHANGES[name]
    solo_a = instantiate(name, "solo_a").initialize().run(0.0, 120, H, signals)
    solo_b = instantiate(name, "solo_b").initialize(**changes).run(0.0, 120, H, signals)
    a = instantiate(name, "a").initialize()
    b = instantiate(name, "b").initialize(**changes)
    rows_a, rows_b = [], []
    for k in range(120):
        rows_a.append(a.run(k * H, 1, H, signals)[0])
        rows_b.append(b.run(k * H, 1, H, signals)[0])
    assert np.array_equal(np.array(rows_a), solo_a)
    assert np.array_equal(np.array(rows_b), solo_b)
    assert not np.array_equal(solo_a, solo_b)


# -- bad input --------------------------------------------------------------------------------
def _discarded(inst, t: float, h: float = H) -> bool:
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    return info.value.status == DISCARD


@pytest.mark.parametrize(
    ("name", "port"),
    [
        (n, p)
        for n in NAMES
        for p in ([] if reference_inputs(n) is None else reference_inputs(n).dtype.names[1:])
    ],
)
def test_fmu_nan_input_is_rejected_and_logged(instantiate, name, port):
    signals = input_signals(name)
    reference = instantiate(name, "reference").initialize().run(0.0, 40, H, signals)
    inst = instantiate(name).initialize()
    inst.run(0.0, 20, H, signals)
    inst.set(**{port: float("nan")})
    assert any(port in m and "nan" in m for m in inst.errors())
    assert _discarded(inst, 20 * H)
    rest = inst.run(20 * H, 20, H, signals)  # valid inputs again: continues unchanged
    assert np.array_equal(rest, reference[20:])


@pytest.mark.parametrize("name", NAMES)
def test_fmu_out_of_range_parameter_is_rejected(instantiate, name):
    inst = instantiate(name)
    param = next(
        v
        for v in inst.md.modelVariables
        if v.causality == "parameter" and v.type == "Real" and v.max is not None
    )
    inst.initialize(**{param.name: float(param.max) + 1.0})
    [message] = inst.errors()
    assert param.name in message and f"{float(param.max):g}]" in message
    assert inst.get(param.name) == float(param.start)  # rejected, start value kept
    assert _discarded(inst, 0.0)


def test_fmu_inconsistent_parameters_are_reported(instantiate):
    inst = instantiate("PedalSource").initialize(profile=2, pwl_time_2=0.0)
    assert any("pwl_time_2" in m for m in inst.errors())
    assert _discarded(inst, 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_fmu_fixed_parameter_in_step_mode_is_refused(instantiate, name):
    signals = input_signals(name)
    inst = instantiate(name).initialize()
    [(param, value)] = CHANGES[name].items()
    start = inst.get(param)
    inst.set(**CHANGES[name])
    assert any(param in m and "fixed" in m for m in inst.errors())
    assert inst.get(param) == start != value
    inst.run(0.0, 5, H, signals)  # the instance keeps working


@pytest.mark.parametrize("name", NAMES)
def test_fmu_corrupt_serialized_state_is_refused(instantiate, name):
    signals = input_signals(name)
    inst = instantiate(name).initialize()
    before = inst.run(0.0, 10, H, signals)
    state = inst.fmu.deSerializeFMUstate(b"\x00 not a state")
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    assert any("state refused" in m for m in inst.errors())
    reference = instantiate(name, "reference").initialize().run(0.0, 20, H, signals)
    assert np.array_equal(np.vstack([before, inst.run(10 * H, 10, H, signals)]), reference)


def test_fmu_unknown_value_reference_is_logged(instantiate):
    inst = instantiate("PedalSource").initialize()
    assert np.isnan(inst.fmu.getReal([10_000])[0])
    inst.fmu.setReal([inst.vars["profile"].valueReference], [1.0])
    assert len(inst.errors()) == 2 and "10000" in inst.errors()[0]


# -- self-containment -------------------------------------------------------------------------
def test_fmus_run_their_own_vendored_copy(instantiate):
    for name in NAMES:
        instantiate(name, name).initialize()
    vendored = [
        m
        for m in list(sys.modules)
        if m.startswith("hmcvt_fmu_") and not m.split(".")[0].endswith("_fmi3")  # FMI 2.0 only
    ]
    assert len({m.split(".")[0] for m in vendored if "." in m}) == len(NAMES)
    for module in vendored:
        path = Path(sys.modules[module].__file__)
        assert "resources" in path.parts and not path.is_relative_to(PROJECT), path


SUBPROCESS = textwrap.dedent(
    """
    import importlib.abc, json, sys

    BLOCKED = {"hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim", "scipy", "matplotlib"}

    class Block(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path=None, target=None):
            if name.split(".")[0] in BLOCKED:
                raise ImportError(f"{name} is blocked in this host")

    sys.meta_path.insert(0, Block())
    from fmpy import simulate_fmu

    last = {}
    for path in sys.argv[1:]:
        result = simulate_fmu(path)
        last[path] = [float(result[n][-1]) for n in result.dtype.names]
    loaded = sorted({m.split(".")[0] for m in sys.modules})
    print(json.dumps({"last": last, "loaded": loaded}))
    """
)


def test_fmus_run_in_a_host_without_the_project(built_fmus, tmp_path):
    paths = [str(built_fmus[n]) for n in NAMES]
    done = subprocess.run(
        [sys.executable, "-I", "-c", SUBPROCESS, *paths],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    blocked = {"hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim", "scipy", "matplotlib"}
    assert not blocked & set(report["loaded"])
    vendored = [m for m in report["loaded"] if m.startswith("hmcvt_fmu_")]
    assert len([m for m in vendored if not m.endswith("_slave")]) == len(NAMES)
    for path in paths:
        assert np.all(np.isfinite(report["last"][path]))


def test_plant_fmu_stall_is_discarded_and_state_kept(instantiate):
    inst = instantiate("HmcvtPlant").initialize(initial_pedal=0.0)  # the engine at idle
    stall = {"pedal": 0.0, "sigma_cmd": 1.0}
    with pytest.raises(FMICallException) as info:
        for k in range(100):
            inst.run(k * H, 1, H, lambda t: stall)
    assert info.value.status == DISCARD
    assert any("stalled" in m for m in inst.errors())
    before = inst.record()
    state = inst.fmu.getFMUstate()
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    assert np.array_equal(inst.record(), before)  # left at the start of the failed step
    assert _discarded(inst, k * H)  # the same step fails the same way
    assert np.array_equal(inst.record(), before)


def test_controller_fmu_library_error_is_discarded(instantiate):
    signals = input_signals("FuzzyStartController")
    reference = instantiate("FuzzyStartController", "ref").initialize().run(0.0, 30, H, signals)
    inst = instantiate("FuzzyStartController").initialize()
    inst.run(0.0, 10, H, signals)
    inst.set(engine_speed_target=0.0)  # within the declared min, refused by the library
    assert _discarded(inst, 10 * H)
    assert any("engine_speed_target" in m and "> 0" in m for m in inst.errors())
    assert np.array_equal(inst.run(10 * H, 20, H, signals), reference[10:])


@pytest.mark.parametrize("model", ["HmcvtPlant", "FuzzyStartController", "PedalSource"])
def test_fmu_step_of_a_million_seconds_returns_at_once(instantiate, model):
    """Every doStep returns in bounded time: a step above the documented limit is refused."""
    inst = instantiate(model).initialize()
    if model == "PedalSource":  # no integration: any step is one evaluation
        inst.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e6)
        assert inst.get("pedal") == pytest.approx(0.6)
    else:
        assert _discarded(inst, 0.0, h=1e6)
        limit = "numerics_max_communication_step" if model == "HmcvtPlant" else "control_max_step"
        assert any(f"exceeds {limit} = 600.0 s" in m for m in inst.errors())
        inst.run(0.0, 1, 600.0, input_signals(model))  # the limit itself is accepted
