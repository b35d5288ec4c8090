"""The FMI 3.0 variants (pythonfmu3), exercised through fmpy only, against the FMI 2.0 ones."""

import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.util import read_csv, validate_result  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from test_fmus import CHANGES, input_signals, library_run  # noqa: E402

from fmus.models import MODELS  # noqa: E402
from fmus.references import REFERENCE_ARCDIR, reference_inputs  # noqa: E402

pytestmark = pytest.mark.integration

NAMES = list(MODELS)
H = 0.01  # communication step [s]
DISCARD = 2


def md_root(path: Path) -> ElementTree.Element:
    with zipfile.ZipFile(path) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_validate_reports_no_problem(built_fmus3, name):
    assert read_model_description(str(built_fmus3[name])).fmiVersion == "3.0"
    assert validate_fmu(str(built_fmus3[name])) == []


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_declares_the_fmi2_variables_units_and_value_references(built_fmus, built_fmus3, name):
    two = read_model_description(str(built_fmus[name]))
    three = read_model_description(str(built_fmus3[name]))
    fmi3_type = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    expected = [
        (v.name, v.valueReference, fmi3_type[v.type], v.causality, v.unit, v.displayUnit)
        for v in two.modelVariables
    ]
    variables = [v for v in three.modelVariables if v.causality != "independent"]
    got = [
        (v.name, v.valueReference, v.type, v.causality, v.unit, v.displayUnit) for v in variables
    ]
    assert got == expected
    for a, b in zip(two.modelVariables, variables, strict=True):
        assert (a.start, a.min, a.max, a.description) == (b.start, b.min, b.max, b.description)
    [time] = [v for v in three.modelVariables if v.causality == "independent"]
    assert (time.name, time.unit, time.valueReference) == ("time", "s", len(expected))

    def units(md):
        return {
            u.name: (u.baseUnit.s, u.baseUnit.rad, [(d.name, d.factor) for d in u.displayUnits])
            for u in md.unitDefinitions
        }

    assert units(three) == units(two) | {"s": (1, 0, [])}
    assert [o.variable.name for o in three.outputs] == [o.variable.name for o in two.outputs]
    assert all(o.dependencies == [] for o in three.outputs)
    cs = md_root(built_fmus3[name]).find("CoSimulation").attrib
    assert cs["needsExecutionTool"] == "false"
    assert cs["canGetAndSetFMUState"] == cs["canSerializeFMUState"] == "true"
    assert cs["canHandleVariableCommunicationStepSize"] == "true"


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_matches_embedded_reference_and_fmi2_bit_for_bit(
    built_fmus, built_fmus3, tmp_path, name
):
    with zipfile.ZipFile(built_fmus3[name]) as archive:
        archive.extractall(tmp_path, [m for m in archive.namelist() if m.startswith("extra/")])
    folder = tmp_path / REFERENCE_ARCDIR
    inputs = reference_inputs(name)
    outputs = [o.variable.name for o in read_model_description(str(built_fmus3[name])).outputs]
    three = simulate_fmu(str(built_fmus3[name]), input=inputs, output=outputs)
    two = simulate_fmu(str(built_fmus[name]), input=inputs, output=outputs)
    reference = read_csv(folder / f"{name}_out.csv")
    assert validate_result(three.astype([(n, float) for n in three.dtype.names]), reference) == 0
    assert three.dtype.names == two.dtype.names and len(three) == len(two)
    for column in two.dtype.names:
        assert np.array_equal(three[column], two[column]), column


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_runs_alone_with_its_default_experiment(built_fmus3, name):
    result = simulate_fmu(str(built_fmus3[name]))
    stop = float(md_root(built_fmus3[name]).find("DefaultExperiment").get("stopTime"))
    assert result["time"][-1] == pytest.approx(stop)
    for column in result.dtype.names:
        assert np.all(np.isfinite(result[column].astype(float))), column


def test_fmi3_start_time_is_taken_from_the_first_step(instantiate3):
    # pythonfmu3 0.3.4 does not forward fmi3EnterInitializationMode's startTime
    inst = instantiate3("PedalSource").initialize(start_time=2.0)
    assert inst.get("time") == 0.0  # before the first step the FMU assumes t0 = 0
    fmu = inst.run(2.0, 50, H)
    assert np.array_equal(fmu, library_run("PedalSource", {}, 2.0, 50, H, ["pedal"]))
    assert inst.get("time") == pytest.approx(2.5)


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_state_round_trip_is_bit_identical(instantiate3, name):
    signals = input_signals(name)
    inst = instantiate3(name).initialize()
    inst.run(0.0, 150, H, signals)
    state = inst.fmu.getFMUState()
    first = inst.run(1.5, 100, H, signals)
    inst.fmu.setFMUState(state)
    assert inst.get("time") == pytest.approx(1.5)
    again = inst.run(1.5, 100, H, signals)
    serialized = inst.fmu.serializeFMUState(state)
    inst.fmu.freeFMUState(state)
    assert np.array_equal(first, again)

    fresh = instantiate3(name, "fresh")
    restored = fresh.fmu.deserializeFMUState(serialized)
    fresh.fmu.setFMUState(restored)
    fresh.fmu.freeFMUState(restored)
    assert np.array_equal(fresh.run(1.5, 100, H, signals), first)
    assert inst.errors() == fresh.errors() == []


def _discarded(inst, t: float) -> bool:
    with pytest.raises(FMICallException) as info:
        inst.fmu.doStep(t, H)
    return info.value.status == DISCARD


@pytest.mark.parametrize("name", [n for n in NAMES if reference_inputs(n) is not None])
def test_fmi3_nan_input_is_rejected_and_logged(instantiate3, name):
    signals = input_signals(name)
    port = reference_inputs(name).dtype.names[1]
    reference = instantiate3(name, "reference").initialize().run(0.0, 40, H, signals)
    inst = instantiate3(name).initialize()
    inst.run(0.0, 20, H, signals)
    inst.set(**{port: float("nan")})
    assert any(port in m and "nan" in m for m in inst.errors())
    assert _discarded(inst, 20 * H)
    assert np.array_equal(inst.run(20 * H, 20, H, signals), reference[20:])


@pytest.mark.parametrize("name", NAMES)
def test_fmi3_out_of_range_and_fixed_parameters_are_refused(instantiate3, name):
    inst = instantiate3(name)
    param = next(
        v
        for v in inst.md.modelVariables
        if v.causality == "parameter" and v.type == "Float64" and v.max is not None
    )
    inst.initialize(**{param.name: float(param.max) + 1.0})
    [message] = inst.errors()
    assert param.name in message and f"{float(param.max):g}]" in message
    assert _discarded(inst, 0.0)
    inst.set(**{param.name: float(param.start)})
    assert any("fixed" in m for m in inst.errors()[1:])
    [(changed, value)] = CHANGES[name].items()
    assert inst.get(changed) != value


def test_fmi3_corrupt_state_time_and_unknown_references_are_refused(instantiate3):
    inst = instantiate3("PedalSource").initialize()
    before = inst.run(0.0, 10, H)
    state = inst.fmu.deserializeFMUState(b"\x00 not a state")
    inst.fmu.setFMUState(state)
    inst.fmu.freeFMUState(state)
    inst.fmu.setFloat64([inst.vars["time"].valueReference], [5.0])
    assert np.isnan(inst.fmu.getFloat64([10_000])[0])
    errors = inst.errors()
    assert "state refused" in errors[0] and "time" in errors[1] and "10000" in errors[2]
    assert inst.get("time") == pytest.approx(0.1)
    reference = instantiate3("PedalSource", "reference").initialize().run(0.0, 20, H)
    assert np.array_equal(np.vstack([before, inst.run(10 * H, 10, H)]), reference)


def test_fmi2_and_fmi3_variants_of_one_model_share_no_module(instantiate, instantiate3):
    for name in NAMES:
        instantiate(name, f"{name}2").initialize().run(0.0, 2, H, input_signals(name))
        instantiate3(name, f"{name}3").initialize().run(0.0, 2, H, input_signals(name))
    tops = {m.split(".")[0] for m in sys.modules if m.startswith("hmcvt_fmu_")}
    packages = {t for t in tops if not t.endswith("_slave")}
    assert len(packages) == 2 * len(NAMES)
    assert len([t for t in packages if t.endswith("_fmi3")]) == len(NAMES)
