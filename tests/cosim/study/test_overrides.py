"""Parameter overrides by component.variable: checked like the FMUs, applied by the study."""

import pytest

from cosim.cli.main import main
from cosim.errors import ConfigurationError
from cosim.study.overrides import check_overrides, read_overrides, write_overrides
from cosim.study.runs import default_label, scenario_system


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


# ---------------------------------------------------------------- parameter files (--set-file)
def test_write_then_read_overrides_round_trips_exactly(tmp_path):
    values = {
        "plant.plant_model": 1,
        "plant.identified_gain": 0.1 + 0.2,
        "plant.identified_a1": 0.2,
    }
    path = write_overrides(tmp_path / "model.txt", values, ["identified by a test", "SI units"])
    text = path.read_text()
    assert text.startswith("# identified by a test\n# SI units\nplant.plant_model=1\n")
    got = read_overrides(path)
    assert got == {k: repr(v) for k, v in values.items()}
    assert check_overrides(got)["plant"]["identified_gain"] == 0.1 + 0.2  # bit for bit


def test_read_overrides_skips_blank_lines_and_comments(tmp_path):
    path = tmp_path / "p.txt"
    path.write_text("\n# a comment\n plant.vehicle_mass = 7000  # kg\n\n")
    assert read_overrides(path) == {"plant.vehicle_mass": "7000"}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plant.vehicle_mass 7000\n", "p.txt, line 1: expected component.variable=value, got"),
        ("\nplant.vehicle_mass=\n", "p.txt, line 2: expected component.variable=value"),
        (
            "plant.vehicle_mass=7000\nplant.vehicle_mass=7100\n",
            "p.txt, line 2: plant.vehicle_mass is already set on line 1",
        ),
        ("# only a comment\n", "p.txt: no component.variable=value line"),
        ("plant.vehicle_mass=-1\n", "p.txt: plant: vehicle_mass must be within (0, inf) [kg]"),
        ("plant.vehicle_masss=1\n", "did you mean vehicle_mass"),
        (
            "plant.identified_a3=0.01\n",
            "p.txt: plant: invalid parameters: identified model a3 s^3 + a2 s^2 + a1 s + 1 is "
            "unstable: the Hurwitz criterion needs identified_a2 * identified_a1 > identified_a3",
        ),
    ],
)
def test_read_overrides_refuses_with_file_and_line(tmp_path, text, message):
    path = tmp_path / "p.txt"
    path.write_text(text)
    with pytest.raises(ConfigurationError) as info:
        read_overrides(path)
    assert any(message in p for p in info.value.problems), info.value.problems


def test_read_overrides_missing_or_unreadable_file(tmp_path):
    with pytest.raises(ConfigurationError, match=r"nope.txt: cannot be read \(no such file\)"):
        read_overrides(tmp_path / "nope.txt")
    (tmp_path / "bin.txt").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigurationError, match=r"bin\.txt: cannot be read"):
        read_overrides(tmp_path / "bin.txt")
    with pytest.raises(ConfigurationError, match="cannot be read"):
        read_overrides(tmp_path)  # a folder


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plant.vehicle_mass 1\n", "p.txt, line 1: expected component.variable=value"),
        ("plant.identified_a2=0.001\n", "needs identified_a2 * identified_a1 > identified_a3"),
        (None, "p.txt: cannot be read (no such file)"),
    ],
)
def test_cli_set_file_refusals_exit_2(capsys, tmp_path, text, message):
    path = tmp_path / "p.txt"
    if text is not None:
        path.write_text(text)
    for command in (["simulate"], ["export-ssp", "--out", str(tmp_path / "x.ssp")]):
        assert main([*command, "--fmu-dir", str(tmp_path), "--set-file", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"hmcvt {command[0]}: error: ") and message in err, err
        assert "Traceback" not in err and err.count("\n") == 1


def test_cli_set_file_and_ssp_exclude_each_other(capsys, tmp_path):
    path = tmp_path / "p.txt"
    path.write_text("plant.vehicle_mass=7000\n")
    argv = ["simulate", "--ssp", str(tmp_path / "a.ssp"), "--set-file", str(path)]
    assert main(argv) == 2
    assert "--set-file and --ssp exclude each other" in capsys.readouterr().err


@pytest.mark.integration
def test_cli_set_wins_over_set_file(built_fmus, tmp_path):
    from cosim.exchange.ssp import read_ssp

    path = write_overrides(
        tmp_path / "p.txt", {"plant.vehicle_mass": 7000.0, "plant.vehicle_drawbar_force": 25000.0}
    )
    fmu_dir = next(iter(built_fmus.values())).parent
    out = tmp_path / "s.ssp"
    argv = ["export-ssp", "--out", str(out), "--fmu-dir", str(fmu_dir), "--set-file", str(path)]
    assert main([*argv, "--set", "plant.vehicle_mass=7200"]) == 0
    plant = read_ssp(out, tmp_path / "x").component("plant").parameters
    assert plant["vehicle_mass"] == 7200.0 and plant["vehicle_drawbar_force"] == 25000.0
