"""`hmcvt export-fmu`: the closed loop as one FMU Container, against our master."""

import json
import re
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from cosim.cli.main import main  # noqa: E402
from cosim.engine.master import simulate  # noqa: E402
from cosim.engine.system import Component, Experiment, System  # noqa: E402
from cosim.errors import ConfigurationError  # noqa: E402
from cosim.exchange.container import (  # noqa: E402
    EXPORT_EXTRA,
    container_description,
    embedded_start_values,
)
from cosim.study.export import CONTAINER_OUTPUTS, CONTAINER_PARAMETERS, STUDY_CONTAINER  # noqa: E402
from cosim.study.runs import scenario_system  # noqa: E402
from cosim.study.settings import StudySettings  # noqa: E402

pytestmark = pytest.mark.integration

H = 0.06  # the container's step by default: the coupling step, the controller period [s]
COUPLED = StudySettings.coupled()
RECORD = [f"{instance}.{output}" for instance, output in CONTAINER_OUTPUTS]
OUTPUTS = [output for _, output in CONTAINER_OUTPUTS]


def _folder(built: dict[str, Path]) -> Path:
    return Path(built["HmcvtPlant"]).parent


@pytest.fixture(scope="module")
def container(built_fmus, tmp_path_factory) -> Path:
    """``hmcvt export-fmu`` of the study at pedal 0.5 (30 s), built once per module."""
    path = tmp_path_factory.mktemp("container") / "HmcvtStart.fmu"
    assert main(["export-fmu", "--out", str(path), "--fmu-dir", str(_folder(built_fmus))]) == 0
    return path


def _container_run(container: Path, stop_s: float = 30.0, **start_values) -> np.ndarray:
    return simulate_fmu(
        str(container),
        stop_time=stop_s,
        step_size=H,
        output_interval=H,
        output=OUTPUTS,
        start_values=start_values,
    )


def _max_relative_difference(result: np.ndarray, recording: np.ndarray) -> float:
    assert len(result) == len(recording)
    assert np.allclose(result["time"], recording["time"], rtol=0.0, atol=1e-12)
    worst = 0.0
    for name, column in zip(OUTPUTS, RECORD, strict=True):
        a, b = result[name].astype(float), recording[column].astype(float)
        worst = max(worst, float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)))
    return worst


def test_container_description_is_the_study_system(built_fmus):
    system = scenario_system(built_fmus, 0.5, COUPLED)
    description = container_description(system, STUDY_CONTAINER, "HmcvtStart.fmu")
    assert description["fmu"] == ["pedal", "controller", "plant"]  # the master's step order
    assert description["sequential"] is True and description["step_size"] == H
    assert description["path"]["plant"] == "HmcvtPlant.fmu"
    links = [tuple(link) for link in description["link"]]
    assert links == [
        (c.start_component, c.start_variable, c.end_component, c.end_variable)
        for c in system.connections
    ]
    assert "start" not in description  # its C master would set them over a host's values
    start = embedded_start_values(system, STUDY_CONTAINER)
    for comp in system.components:  # every value the study sets
        assert all(start[comp.name][k] == v for k, v in comp.parameters.items())
    assert start["pedal"]["step_opening"] == start["plant"]["initial_pedal"] == 0.5
    assert start["pedal"]["ramp_opening"] == 0.5  # every target of pedal_opening
    exposed = {e for e, _, _ in description["input"]}
    assert exposed == set(CONTAINER_PARAMETERS)
    missing = {**built_fmus, "HmcvtPlant": Path("missing.fmu")}
    with pytest.raises(ConfigurationError, match="FMU file not found"):
        container_description(scenario_system(missing, 0.5), STUDY_CONTAINER, "HmcvtStart.fmu")


def test_container_passes_fmpy_validate(container):
    assert validate_fmu(str(container)) == []
    md = read_model_description(str(container))
    assert (md.defaultExperiment.stopTime, md.defaultExperiment.stepSize) == ("30.0", "0.06")
    names = {v.name: v for v in md.modelVariables}
    assert {n for n in names if names[n].causality == "parameter"} == set(CONTAINER_PARAMETERS)
    assert {n for n in names if names[n].causality == "output"} == set(OUTPUTS)
    assert names["pedal_opening"].start == "0.5"


def test_container_equals_our_gauss_seidel_master(built_fmus, container):
    expected = simulate(scenario_system(built_fmus, 0.5, COUPLED), record=RECORD)
    assert _max_relative_difference(_container_run(container), expected) <= 1e-9


def test_container_stepped_finer_holds_between_its_steps_and_keeps_the_metrics(
    built_fmus, container
):
    """A host at 5 ms: the container steps its FMUs every 60 ms and holds its outputs between;
    the metric outputs at the end are those of the study at 5 ms (the plant's and the
    controller's, step-independent)."""
    fine = simulate_fmu(
        str(container), stop_time=30.0, step_size=0.005, output_interval=0.005, output=OUTPUTS
    )
    coarse = simulate(scenario_system(built_fmus, 0.5, COUPLED), record=RECORD)
    on_grid = fine[::12]  # 60 ms / 5 ms
    assert _max_relative_difference(on_grid, coarse) <= 1e-9
    between = fine["engine_speed"][1:12]
    assert np.all(between == fine["engine_speed"][0])  # held until the container's next step
    study = simulate(scenario_system(built_fmus, 0.5), record=RECORD)  # 5 ms
    for name, column in zip(OUTPUTS, RECORD, strict=True):
        if name.endswith("_time") or name.startswith(("start_", "shift_", "peak_", "slip_")):
            assert fine[name][-1] == pytest.approx(study[column][-1], rel=1e-9, abs=1e-9), name


def test_container_parameters_take_effect(built_fmus, container):
    def first_true(times, flags):
        flags = flags.astype(bool)
        assert flags.any()
        return float(times[np.argmax(flags)])

    starts = {}
    for pedal in (0.25, 0.75):
        result = _container_run(container, pedal_opening=pedal)
        starts[pedal] = first_true(result["time"], result["start_complete"])
        master = simulate(scenario_system(built_fmus, pedal, COUPLED), record=RECORD)
        expected = first_true(master["time"], master["controller.start_complete"])
        assert starts[pedal] == pytest.approx(expected, abs=1e-9)  # fmpy's time grid
    assert starts[0.25] > starts[0.75] + 5.0  # the paper: 21 s vs 7 s

    changes = {"vehicle_mass": 8000.0, "drawbar_force": 15000.0}
    result = _container_run(container, 12.0, **changes)
    overrides = {"plant.vehicle_mass": 8000.0, "plant.vehicle_drawbar_force": 15000.0}
    settings = StudySettings.coupled(stop_time_s=12.0)
    system = scenario_system(built_fmus, 0.5, settings, overrides=overrides)
    expected = simulate(system, record=RECORD)
    assert _max_relative_difference(result, expected) <= 1e-9
    default = simulate(scenario_system(built_fmus, 0.5, settings))
    assert not np.array_equal(expected["plant.vehicle_speed"], default["plant.vehicle_speed"])


def test_embedded_copies_start_at_the_system_values(built_fmus, container):
    # the modelDescription and resources/start_values.json of each copy inside the container
    expected = embedded_start_values(scenario_system(built_fmus, 0.5), STUDY_CONTAINER)
    with zipfile.ZipFile(container) as archive:
        for index, instance in enumerate(["pedal", "controller", "plant"]):
            folder = f"resources/{index:02x}"
            values = json.loads(archive.read(f"{folder}/resources/start_values.json"))
            assert values == expected[instance]
            root = ET.fromstring(archive.read(f"{folder}/modelDescription.xml"))
            starts = {sv.get("name"): sv[0].get("start") for sv in root.iter("ScalarVariable")}
            for name, value in values.items():
                assert starts[name] == (
                    repr(float(value)) if isinstance(value, float) else str(value)
                )
        lines = archive.read("resources/container.txt").decode().splitlines()
    counts = [lines[i + 1] for i, line in enumerate(lines) if line.startswith("# Start values")]
    assert counts and set(counts) == {"0 0"}  # the container's C master sets none


def test_our_master_sets_container_parameters_before_setup_and_they_hold(built_fmus, container):
    # our master sets parameters before fmi2SetupExperiment (fmusim's order, not fmpy's)
    stop = 12.0  # a whole number of the container's steps
    record = [f"start.{output}" for output in OUTPUTS]
    for pedal in (0.25, 0.75):
        values = {"pedal_opening": pedal, "vehicle_mass": 5500.0}
        one = System("one", (Component("start", container, values),), (), Experiment(stop, H))
        result = simulate(one, record=record)
        result.dtype.names = ("time", *OUTPUTS)
        overrides = {"plant.vehicle_mass": 5500.0}
        settings = StudySettings.coupled(stop_time_s=stop)
        expected = simulate(
            scenario_system(built_fmus, pedal, settings, overrides=overrides), record=RECORD
        )
        assert _max_relative_difference(result, expected) <= 1e-9


def test_docs_give_the_controller_period_the_fmus_have():
    from fuzzy_ctrl.params import default_controller_params

    text = (Path(__file__).resolve().parents[3] / "docs" / "fmus.md").read_text()
    periods = re.findall(r"`control_sample_period`\s+=\s+(\d+) ms", text)
    period_ms = round(default_controller_params().control.sample_period * 1000)
    assert len(periods) >= 3 and set(periods) == {str(period_ms)}  # rates, test, limits


def test_export_fmu_without_the_extra_names_it(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox", None)  # import fails
    monkeypatch.setitem(sys.modules, "fmu_manipulation_toolbox.assembly", None)
    assert main(["export-fmu", "--out", str(tmp_path / "HmcvtStart.fmu")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt export-fmu: error:") and EXPORT_EXTRA in err
    assert "\n" not in err.strip() and not list(tmp_path.iterdir())
