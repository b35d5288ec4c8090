"""Runs that end when a test holds (`StopWhen`) or when the start completes (`--until`)."""

import json
import math

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.engine.master import simulate
from cosim.engine.observers import StopWhen
from cosim.errors import ConfigurationError
from cosim.study.runs import run_start, scenario_system
from cosim.study.settings import StudySettings

pytestmark = pytest.mark.integration

COUPLED = StudySettings(step_size_s="coupling")


def test_stop_when_ends_the_run_at_the_first_point_its_test_holds(built_fmus):
    system = scenario_system(built_fmus, 0.75, StudySettings(stop_time_s=10.0))
    full = simulate(system, record=["controller.sigma_cmd"])
    half = simulate(
        system,
        record=["controller.sigma_cmd"],
        until=StopWhen("controller.sigma_cmd", lambda v: v >= 0.5),
    )
    k = int(np.argmax(full["controller.sigma_cmd"] >= 0.5))
    assert 0 < k < len(full) - 1 and len(half) == k + 1
    np.testing.assert_array_equal(half, full[: k + 1])  # the same run, ended there
    at_once = simulate(
        system, record=["plant.engine_speed"], until=StopWhen("plant.engine_speed", lambda v: True)
    )
    assert len(at_once) == 1
    with pytest.raises(ConfigurationError, match=r"'plant\.sigma' is not recorded"):
        simulate(system, record=["plant.engine_speed"], until=StopWhen("plant.sigma", bool))


@pytest.mark.parametrize("pedal", [0.25, 0.75])
def test_until_complete_ends_at_the_shift_end_with_the_same_start_and_shift(built_fmus, pedal):
    timed = run_start(built_fmus, pedal, COUPLED)
    settings = StudySettings(step_size_s="coupling", until="complete", stop_time_s=60.0)
    ended = run_start(built_fmus, pedal, settings)
    t = ended.recording["time"]
    m, ref = ended.metrics, timed.metrics
    assert m.end_mode == "HM1" and t[-1] - 0.06 < m.shift_end_s <= t[-1]  # the first point in HM1
    assert ended.recording["plant.transmission_range"][-1] == 1
    assert np.all(ended.recording["plant.transmission_range"][:-1] == 0)
    for name, value in ref.as_dict().items():
        if name == "max_pressure_difference_pa":  # over the run: the HM1 reversal comes later
            assert m.max_pressure_difference_pa <= value
        elif isinstance(value, float) and math.isnan(value):
            assert math.isnan(getattr(m, name)), name
        else:
            assert getattr(m, name) == value, name


def test_until_complete_runs_to_the_limit_without_a_complete_start(built_fmus):
    settings = StudySettings(step_size_s="coupling", until="complete", stop_time_s=6.0)
    result = run_start(built_fmus, 0.25, settings)  # the 25 % start needs 21 s
    assert result.recording["time"][-1] == 6.0 and result.metrics.end_mode == "HM0"


def test_cli_until_complete_and_its_refusals(built_fmus, tmp_path, capsys):
    fmu_dir = str(built_fmus["HmcvtPlant"].parent)
    argv = ["simulate", "--pedal", "0.75", "--fmu-dir", fmu_dir, "--no-plots", "--json"]
    argv += ["--until", "complete", "--stop-time", "60", "--step", "coupling"]
    assert main([*argv, "--out", str(tmp_path / "r")]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["end_mode"] == "HM1" and row["start_time_s"] == pytest.approx(7.38)
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--until", "forever"])
    assert info.value.code == 2 and "invalid choice: 'forever'" in capsys.readouterr().err
    assert main(["simulate", "--ssp", str(tmp_path / "x.ssp"), "--until", "complete"]) == 2
    assert "--until and --ssp exclude each other" in capsys.readouterr().err
    with pytest.raises(ConfigurationError, match="until must be one of time, complete"):
        StudySettings(until="done")
