"""fmus.trace_copy: a PedalSource copy that plays a recorded trace, in fmpy and in process."""

import zipfile
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_instance import Instance

from fmus.errors import FmuBuildError
from fmus.models import adapter_class
from fmus.pedal_source import PEDAL_TRACE_FILE
from fmus.trace_copy import pedal_trace_copy, write_pedal_trace_fmu
from hmcvt_plant.driver import TRACE, PedalParams, PedalProfile
from hmcvt_plant.trace import PedalTrace

pytestmark = pytest.mark.integration

TRACE_CSV = "time [s],pedal [1]\n0,0\n0.5,0.1\n1.25,0.55\n2,0.55\n2.4,0.9\n3.1,0.2\n"


@pytest.fixture
def trace_file(tmp_path):
    path = tmp_path / "drive.csv"
    path.write_text(TRACE_CSV)
    return path


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def pedal_fmu(request, built_fmus, built_fmus3):
    return (built_fmus if request.param == 2 else built_fmus3)["PedalSource"]


def test_fmpy_plays_the_copy_as_the_library_does(tmp_path, trace_file, pedal_fmu):
    copy = write_pedal_trace_fmu(pedal_fmu, trace_file, tmp_path / "PedalTrace.fmu")
    assert validate_fmu(str(copy)) == []
    result = fmpy.simulate_fmu(str(copy), stop_time=4.0, step_size=0.01, output_interval=0.01)
    with zipfile.ZipFile(copy) as archive:
        carried = archive.read(f"resources/{PEDAL_TRACE_FILE}").decode()
    trace = PedalTrace((0, 0.5, 1.25, 2, 2.4, 3.1), (0, 0.1, 0.55, 0.55, 0.9, 0.2))
    assert carried == trace.csv_text()
    library = PedalProfile(PedalParams(profile=TRACE), trace=trace)
    expected = [library.value(t) for t in result["time"]]
    np.testing.assert_allclose(result["pedal"], expected, rtol=0, atol=1e-12)
    assert np.ptp(result["pedal"]) == pytest.approx(0.9)  # it moves: the trace, not a default


def test_the_copy_starts_with_the_trace_profile(tmp_path, trace_file, pedal_fmu):
    copy = write_pedal_trace_fmu(pedal_fmu, trace_file, tmp_path / "PedalTrace.fmu")
    md = fmpy.read_model_description(str(copy))
    (profile,) = [v for v in md.modelVariables if v.name == "profile"]
    assert int(profile.start) == TRACE.value and (profile.min, profile.max) in ((0, 4), ("0", "4"))
    again = write_pedal_trace_fmu(copy, trace_file, tmp_path / "again.fmu")  # a copy of a copy
    with zipfile.ZipFile(again) as archive:
        names = archive.namelist()
    assert names.count(f"resources/{PEDAL_TRACE_FILE}") == 1


def test_the_trace_profile_without_a_trace_is_an_error_at_initialisation(unzipped, unzipped3):
    for folder in (unzipped["PedalSource"], unzipped3["PedalSource"]):
        inst = Instance(folder, "no_trace")
        try:
            inst.initialize(0.0, profile=TRACE.value)  # accepted: the FMU logs, never raises
            assert any(
                f"invalid parameters: profile 4 (trace) plays resources/{PEDAL_TRACE_FILE}, "
                "which this FMU does not carry" in m
                for m in inst.errors()
            ), inst.messages
            with pytest.raises(FMICallException, match=r"DoStep failed with status 2 \(discard\)"):
                inst.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
            assert inst.get("pedal") == 0.0  # the instance still answers
        finally:
            inst.fmu.freeInstance()


def test_in_process_the_trace_profile_without_a_trace_is_refused():
    slave = adapter_class("PedalSource")(instance_name="p")
    (problem,) = slave.parameter_problems({"profile": 4})
    assert "does not carry" in problem and "hmcvt export-pedal-fmu" in problem


def test_only_a_pedal_source_gets_a_trace(tmp_path, trace_file, built_fmus):
    with pytest.raises(FmuBuildError, match="needs the PedalSource FMU, got modelIdentifier Hmcvt"):
        write_pedal_trace_fmu(built_fmus["HmcvtPlant"], trace_file, tmp_path / "x.fmu")
    (tmp_path / "not.fmu").write_text("no zip")
    with pytest.raises(FmuBuildError, match="not a readable FMU"):
        write_pedal_trace_fmu(tmp_path / "not.fmu", trace_file, tmp_path / "x.fmu")
    own = tmp_path / "PedalSource.fmu"
    own.write_bytes(built_fmus["PedalSource"].read_bytes())
    with pytest.raises(FmuBuildError, match="another file than the FMU it copies"):
        write_pedal_trace_fmu(own, trace_file, own)


def test_the_cached_copy_is_one_per_fmu_and_trace(tmp_path, trace_file, built_fmus):
    fmu = built_fmus["PedalSource"]
    first = pedal_trace_copy(fmu, trace_file, tmp_path / "copies")
    assert pedal_trace_copy(fmu, trace_file, tmp_path / "copies") == first
    other = PedalTrace((0.0, 1.0), (0.0, 1.0))
    assert pedal_trace_copy(fmu, other, tmp_path / "copies") != first
    root = ET.fromstring(zipfile.ZipFile(first).read("modelDescription.xml"))
    assert {e.get("modelIdentifier") for e in root.iter("CoSimulation")} == {"PedalSource"}
