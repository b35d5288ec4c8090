"""Parameter overrides by component.variable: checked like the FMUs, applied by the study."""

import pytest

from cosim.cli import main
from cosim.errors import ConfigurationError
from cosim.study import check_overrides, default_label, scenario_system


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"vehicle_mass": 1.0}, "'vehicle_mass': a parameter is named component.variable"),
        ({"gearbox.ratio": 1.0}, "with component one of pedal, controller, plant"),
        (
            {"plant.vehicle_drawbarforce": 1.0},
            "plant has no parameter 'vehicle_drawbarforce'; did you mean vehicle_drawbar_force",
        ),
        ({"plant.engine_speed": 1.0}, "plant has no parameter 'engine_speed'"),
        (
            {"plant.vehicle_mass": -5.0},
            "plant: vehicle_mass must be within (0, inf) [kg], got -5.0",
        ),
        ({"plant.vehicle_mass": "heavy"}, "plant.vehicle_mass takes a number [kg], got 'heavy'"),
        (
            {"controller.control_lookup_mode": 1.5},
            "controller: control_lookup_mode must be an integer [1], got 1.5",
        ),
        (
            {"controller.protection_hold_deviation": -0.1},
            "controller: invalid parameters: protection thresholds must satisfy",
        ),
        (
            {"pedal.pwl_time_2": 0.0},
            "pedal: invalid parameters: pwl_time_2 must be > pwl_time_1",
        ),
    ],
)
def test_check_overrides_refuses_with_the_fmus_message(overrides, message):
    with pytest.raises(ConfigurationError) as info:
        check_overrides(overrides)
    assert any(message in p for p in info.value.problems), info.value.problems


def test_check_overrides_parses_strings_by_type_and_lists_every_problem():
    got = check_overrides(
        {"plant.vehicle_drawbar_force": "29150", "controller.control_lookup_mode": "1"}
    )
    assert got == {
        "plant": {"vehicle_drawbar_force": 29150.0},
        "controller": {"control_lookup_mode": 1},
    }
    assert check_overrides(None) == {} == check_overrides({})
    with pytest.raises(ConfigurationError) as info:
        check_overrides({"plant.vehicle_mass": 0.0, "plant.x": 1.0, "y": 2.0})
    assert len(info.value.problems) == 3


def test_scenario_applies_overrides_after_its_own_values(tmp_path):
    fmus = {m: tmp_path / f"{m}.fmu" for m in ("HmcvtPlant", "FuzzyStartController", "PedalSource")}
    overrides = {"plant.vehicle_drawbar_force": 29150.0, "pedal.step_time": 1.0}
    system = scenario_system(fmus, 0.5, overrides=overrides)
    assert system.component("plant").parameters == {
        "initial_pedal": 0.5,
        "vehicle_drawbar_force": 29150.0,
    }
    assert system.component("pedal").parameters["step_time"] == 1.0
    assert system.component("pedal").parameters["step_opening"] == 0.5
    system = scenario_system(fmus, 0.6, overrides={"controller.control_sample_period": 0.05})
    assert system.component("controller").step_size_s == 0.05


def test_default_label_names_pedal_and_changes():
    assert default_label(0.6, {}) == "pedal 60 %"
    changes = {"plant.vehicle_mass": 7200.0, "controller.control_lookup_mode": 1}
    assert default_label(0.6, changes) == (
        "pedal 60 %, plant.vehicle_mass=7200, controller.control_lookup_mode=1"
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--set", "plant.vehicle_mass"],
            "--set takes COMPONENT.VARIABLE=VALUE, got 'plant.vehicle_mass'",
        ),
        (["--set", "plant.nope=1"], "plant has no parameter 'nope'"),
        (["--set", "plant.vehicle_mass=-1"], "vehicle_mass must be within (0, inf) [kg], got -1.0"),
        (["--set", "controller.control_sample_period=abc"], "takes a number [s], got 'abc'"),
    ],
)
def test_cli_set_refuses_unknown_names_and_bad_values(capsys, tmp_path, argv, message):
    assert main(["simulate", "--fmu-dir", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
