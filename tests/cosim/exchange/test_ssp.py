"""Tests of cosim.exchange.ssp: SSD writing (checked against FMPy's XSDs) and reading."""

import importlib.util
import zipfile
from pathlib import Path

import numpy as np
import pytest
from zip_archives import make_zip

from cosim.engine.master import simulate
from cosim.engine.system import Component, Connection, Experiment, System
from cosim.errors import SspError
from cosim.exchange.ssp import read_ssd, read_ssp, ssd_xml, write_ssp

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"


def _toy_system(toys) -> System:
    return System(
        "toy",
        (
            Component("src", toys["CosimToyStep"], {"value": 2.0, "t_step": 0.1}),
            Component("ctrl", toys["CosimToySampler"], step_size_s=0.2),
            Component("x", toys["CosimToyIntegrator"], {"y0": 1.0}),
        ),
        (
            Connection("src", "y", "x", "u"),
            Connection("x", "y", "ctrl", "u"),
            Connection("ctrl", "y", "x", "v"),
        ),
        Experiment(stop_time_s=1.0, step_size_s=0.05),
    )


@pytest.mark.integration
def test_ssd_validates_against_fmpy_schema(toys, tmp_path):
    from lxml import etree

    ssd = pytest.importorskip("fmpy.ssp.ssd")
    root = etree.fromstring(ssd_xml(_toy_system(toys)))
    ssd.validate_tree(root, "SystemStructureDescription.xsd")  # raises on failure
    path = write_ssp(_toy_system(toys), tmp_path / "toy.ssp")
    desc = ssd.read_ssd(str(path))  # FMPy's own reader, with validation
    assert [e.name for e in desc.system.elements] == ["src", "ctrl", "x"]
    assert len(desc.system.connections) == 3


@pytest.mark.integration
def test_ssd_declares_osp_steps_and_typed_parameters(toys):
    xml = ssd_xml(_toy_system(toys)).decode()
    assert '<osp:FixedStepAlgorithm baseStepSize="0.05" />' in xml
    assert '<osp:StepSizeHint value="0.2" />' in xml
    assert '<ssv:Real value="2.0" />' in xml
    assert 'source="resources/CosimToyStep.fmu"' in xml


@pytest.mark.integration
def test_ssp_round_trip_reproduces_system_and_results(toys, tmp_path):
    system = _toy_system(toys)
    path = write_ssp(system, tmp_path / "toy.ssp")
    with zipfile.ZipFile(path) as zf:
        assert sorted(zf.namelist()) == [
            "SystemStructure.ssd",
            "resources/CosimToyIntegrator.fmu",
            "resources/CosimToySampler.fmu",
            "resources/CosimToyStep.fmu",
        ]
    back = read_ssp(path, tmp_path / "x")
    assert back.name == system.name
    assert back.connections == system.connections
    assert back.experiment == system.experiment
    for a, b in zip(system.components, back.components, strict=True):
        assert (a.name, dict(a.parameters)) == (b.name, dict(b.parameters))
        assert b.step_size_s == (a.step_size_s or system.experiment.step_size_s)
        assert b.fmu.is_relative_to((tmp_path / "x").resolve())
    np.testing.assert_array_equal(simulate(system), simulate(back))


@pytest.mark.integration
def test_libcosim_matches_jacobi_master_on_toys(toys, tmp_path):
    """libcosim's fixed-step algorithm is Jacobi: our Jacobi mode must agree exactly."""
    pytest.importorskip("libcosimpy")
    spec = importlib.util.spec_from_file_location(
        "libcosim_ssp_example", EXAMPLES / "libcosim_ssp.py"
    )
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    system = _toy_system(toys)
    names = ["x.y", "ctrl.y", "src.y"]
    ours = simulate(system, algorithm="jacobi", record=names)
    theirs = example.run_ssp(write_ssp(system, tmp_path / "toy.ssp"), names)
    np.testing.assert_array_equal(theirs["time"], ours["time"][1:])
    for name in ("x.y", "src.y"):
        np.testing.assert_allclose(theirs[name], ours[name][1:], rtol=1e-9, atol=0)
    # A slow component (ctrl, 0.2 s = 4 macro steps): libcosim shows its new output when
    # the step completes, our master as soon as it is computed; they agree at completion.
    done = np.round(theirs["time"] * 1e9).astype(np.int64) % 200_000_000 == 0
    assert done.sum() == 5
    np.testing.assert_allclose(theirs["ctrl.y"][done], ours["ctrl.y"][1:][done], rtol=1e-9)
    gauss_seidel = simulate(system, record=names)
    assert not np.allclose(gauss_seidel["x.y"][1:], theirs["x.y"])  # by design


_SSD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
 xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
 xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" name="t" version="1.0">
 <ssd:System name="t"><ssd:Elements>
  <ssd:Component name="a" source="{source}"/>
 </ssd:Elements>{connections}</ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations>
  <ssc:Annotation type="com.opensimulationplatform"><osp:Algorithm>
   <osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm></ssc:Annotation>
 </ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"""


def _ssd(tmp_path, source="resources/a.fmu", connections=""):
    path = tmp_path / "SystemStructure.ssd"
    path.write_text(_SSD.format(source=source, connections=connections))
    return path


def test_read_ssd_minimal(tmp_path):
    system = read_ssd(_ssd(tmp_path))
    assert system.components[0].fmu == (tmp_path / "resources" / "a.fmu").resolve()
    assert system.experiment == Experiment(stop_time_s=1.0, step_size_s=0.1)


@pytest.mark.parametrize(
    "source", ["../a.fmu", "/etc/a.fmu", "file:///etc/a.fmu", "http://example.com/a.fmu"]
)
def test_read_ssd_refuses_sources_outside(tmp_path, source):
    with pytest.raises(SspError, match="relative path inside the SSP"):
        read_ssd(_ssd(tmp_path, source=source))


def test_read_ssd_refuses_system_connectors_and_dtd(tmp_path):
    con = (
        '<ssd:Connections><ssd:Connection startConnector="y" endElement="a"'
        ' endConnector="u"/></ssd:Connections>'
    )
    with pytest.raises(SspError, match="only component-to-component"):
        read_ssd(_ssd(tmp_path, connections=con))
    path = tmp_path / "bomb.ssd"
    path.write_text('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><x>&a;</x>')
    with pytest.raises(SspError, match="DTDs and entities are not allowed"):
        read_ssd(path)


def test_read_ssd_needs_base_step(tmp_path):
    path = _ssd(tmp_path)
    path.write_text(path.read_text().replace("osp:FixedStepAlgorithm", "osp:Other"))
    with pytest.raises(SspError, match="no osp:FixedStepAlgorithm"):
        read_ssd(path)


def test_read_ssp_requires_ssd_at_top(tmp_path):
    archive = make_zip(tmp_path / "a.ssp", {"sub/SystemStructure.ssd": b"<x/>"})
    with pytest.raises(SspError, match=r"no SystemStructure\.ssd at its top level"):
        read_ssp(archive, tmp_path / "out")
