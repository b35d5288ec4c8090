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
from cosim.study.settings import SETTLE_HOLD_S, StudySettings

pytestmark = pytest.mark.integration

COUPLED = StudySettings(step_size_s="coupling")


def test_stop_when_ends_the_run_at_the_first_point_its_test_holds(built_fmus):
    system = scenario_system(built_fmus, 0.75, StudySettings(stop_time_s=10.0))
    full = simulate(system, record=["controller.sigma_cmd"])
    seen = []
    half = simulate(
        system,
        record=["controller.sigma_cmd"],
        until=StopWhen(("controller.sigma_cmd",), lambda t, v: seen.append(t) or v >= 0.5),
    )
    k = int(np.argmax(full["controller.sigma_cmd"] >= 0.5))
    assert 0 < k < len(full) - 1 and len(half) == k + 1
    np.testing.assert_array_equal(half, full[: k + 1])  # the same run, ended there
    assert seen == list(full["time"][: k + 1])  # the test sees every point's time
    at_once = simulate(
        system,
        record=["plant.engine_speed"],
        until=StopWhen(("plant.engine_speed",), lambda *a: True),
    )
    assert len(at_once) == 1
    with pytest.raises(ConfigurationError, match="variables must be a tuple"):
        StopWhen("plant.engine_speed", lambda *a: True)
    with pytest.raises(ConfigurationError, match=r"'plant\.sigma' not recorded"):
        until = StopWhen(("plant.sigma",), lambda t, v: True)
        simulate(system, record=["plant.engine_speed"], until=until)


@pytest.mark.parametrize("pedal", [0.25, 0.75])
def test_until_complete_ends_after_10_s_in_hm1_with_the_metrics_of_the_timed_run(built_fmus, pedal):
    timed = run_start(built_fmus, pedal, COUPLED)
    ended = run_start(built_fmus, pedal, StudySettings.settled())
    t, hm1 = ended.recording["time"], ended.recording["plant.transmission_range"]
    entered = t[np.argmax(hm1 == 1)]
    assert ended.metrics.end_mode == "HM1" and np.all(hm1[t >= entered] == 1)
    step = t[1] - t[0]  # 10 s in HM1, then the end: at the first point after
    assert entered + SETTLE_HOLD_S <= t[-1] + 1e-9 < entered + SETTLE_HOLD_S + step
    for name, value in timed.metrics.as_dict().items():
        if isinstance(value, float) and math.isnan(value):
            assert math.isnan(getattr(ended.metrics, name)), name
        else:
            assert getattr(ended.metrics, name) == value, name


def test_a_start_that_downshifts_in_hm1_is_not_complete(built_fmus):
    """25 % pedal, +10 % drawbar: HM1 at 23.34 s, the protection downshifts 5.8 s later."""
    drawbar = {"plant.vehicle_drawbar_force": 1.1 * 26500.0}
    result = run_start(built_fmus, 0.25, StudySettings.settled(), overrides=drawbar)
    assert result.metrics.end_mode == "aborted" and not result.metrics.start_complete
    assert result.recording["time"][-1] == 60.0  # no completion: the run goes to the limit
    assert np.any(result.recording["plant.transmission_range"] == 1)  # it was in HM1


def test_until_complete_runs_to_the_limit_without_a_complete_start(built_fmus):
    settings = StudySettings(step_size_s="coupling", until="complete", stop_time_s=6.0)
    result = run_start(built_fmus, 0.25, settings)  # the 25 % start needs 19 s
    assert result.recording["time"][-1] == 6.0 and result.metrics.end_mode == "HM0"


def test_cli_until_complete_and_its_refusals(built_fmus, tmp_path, capsys):
    fmu_dir = str(built_fmus["HmcvtPlant"].parent)
    argv = ["simulate", "--pedal", "0.75", "--fmu-dir", fmu_dir, "--no-plots", "--json"]
    argv += ["--until", "complete", "--stop-time", "60", "--step", "coupling"]
    assert main([*argv, "--out", str(tmp_path / "r")]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    full_run = run_start(built_fmus, 0.75, StudySettings()).metrics  # 30 s at 5 ms
    assert row["end_mode"] == "HM1" and row["start_time_s"] == pytest.approx(full_run.start_time_s)
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())[0]["end_mode"] == "HM1"
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--until", "forever"])
    assert info.value.code == 2 and "invalid choice: 'forever'" in capsys.readouterr().err
    assert main(["simulate", "--ssp", str(tmp_path / "x.ssp"), "--until", "complete"]) == 2
    assert "--until and --ssp exclude each other" in capsys.readouterr().err
    with pytest.raises(ConfigurationError, match="until must be one of time, complete"):
        StudySettings(until="done")
