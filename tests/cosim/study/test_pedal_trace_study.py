"""The study with a recorded pedal trace, and the pedal rate acting on the intention."""

import dataclasses
import math

import numpy as np
import pytest

from cosim.errors import ConfigurationError
from cosim.study.metrics import intention_series
from cosim.study.report import simulate_study
from cosim.study.runs import run_start
from cosim.study.settings import StudySettings
from cosim.study.tables import json_rows
from fuzzy_ctrl import StartController, default_controller_params
from fuzzy_ctrl.intention import PEDAL_RATE_RANGE
from fuzzy_ctrl.query_table import lookup
from hmcvt_plant.driver import PedalParams
from hmcvt_plant.trace import PedalTrace

pytestmark = pytest.mark.integration

RUN_S = 6.0
RAMP = {
    "pedal.profile": 1,
    "pedal.initial_opening": 0.0,
    "pedal.ramp_opening": 0.5,
    "pedal.ramp_start_time": 0.0,
    "pedal.ramp_rise_time": 2.0,
}


def _settings(**changes) -> StudySettings:
    return StudySettings.coupled(stop_time_s=RUN_S, **changes)


def _same_floats(a, b) -> bool:
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


def _intention_truth(recording: np.ndarray, rate_acts: bool = True) -> np.ndarray:
    """The intention FIS's own value at each sample's pedal and filtered pedal rate.

    At the coupling step each row after the first is one controller sample, made with the
    pedal of that row (the pedal steps first in the Gauss-Seidel order); the controller
    low-passes the pedal (``intention_pedal_filter_time_constant``) and differentiates it.
    """
    p = default_controller_params()
    period, tau = p.control.sample_period, p.intention.pedal_filter_time_constant
    alpha = 1.0 if tau == 0.0 else -math.expm1(-period / tau)
    controller = StartController(p)  # its intention sets (the defaults)
    table, fis = controller.intention_table, controller.intention_fis
    truth, filtered = [], None
    for pedal in recording["pedal.pedal"][1:]:
        previous = pedal if filtered is None else filtered
        filtered = previous + alpha * (pedal - previous)
        rate = min(max((filtered - previous) / period, PEDAL_RATE_RANGE[0]), PEDAL_RATE_RANGE[1])
        truth.append(lookup(table, fis, p.intention.lookup_mode, pedal, rate if rate_acts else 0.0))
    return np.array(truth)


def test_the_pedal_rate_moves_the_intention_of_a_ramp_not_of_a_step(built_fmus):
    step = run_start(built_fmus, 0.5, _settings()).recording
    ramp = run_start(built_fmus, 0.5, _settings(), overrides=RAMP).recording
    assert step["time"][1] == pytest.approx(0.06)  # one row per controller sample
    for rec in (step, ramp):
        np.testing.assert_allclose(
            rec["controller.intention"][1:], _intention_truth(rec), atol=1e-12
        )
    # the step is held from t = 0: its rate never acts
    np.testing.assert_allclose(
        step["controller.intention"][1:], _intention_truth(step, False), atol=1e-12
    )
    without_rate = _intention_truth(ramp, rate_acts=False)
    acted = np.max(np.abs(ramp["controller.intention"][1:] - without_rate))
    assert acted > 0.1, f"the pedal rate moved I by {acted} only"
    # the two trajectories to the same opening differ while the ramp rises, then agree
    rising = ramp["time"] < 2.0
    assert np.max(np.abs(ramp["controller.intention"] - step["controller.intention"])[rising]) > 1.0
    late = ramp["time"] > 4.0
    np.testing.assert_allclose(
        ramp["controller.intention"][late], step["controller.intention"][late]
    )


def test_a_trace_equal_to_the_table_profile_reproduces_its_run(built_fmus):
    table = PedalParams()  # the default table: 6 breakpoints
    n = table.pwl_points
    pwl = run_start(built_fmus, 0.5, _settings(), overrides={"pedal.profile": 2})
    trace = PedalTrace(table.pwl_time[:n], table.pwl_opening[:n], "table")
    played = run_start(built_fmus, 0.5, _settings(pedal_trace=trace))
    a, b = pwl.metrics.as_dict(), played.metrics.as_dict()
    profile_keys = {"pedal_profile", "pedal_profile_parameters"}
    for key in a.keys() - profile_keys:
        if isinstance(a[key], float):
            assert _same_floats(a[key], b[key]) or abs(a[key] - b[key]) <= 1e-12, key
        else:
            assert a[key] == b[key], key
    assert (pwl.metrics.pedal_profile, played.metrics.pedal_profile) == ("pwl", "trace")
    assert played.metrics.pedal_profile_parameters == {
        "trace_name": "table",
        "trace_points": n,
        "trace_sha256": trace.digest,
    }
    for name in pwl.recording.dtype.names:
        np.testing.assert_allclose(played.recording[name], pwl.recording[name], rtol=1e-12)
    t = played.recording["time"]
    expected = np.interp(t, table.pwl_time[:n], table.pwl_opening[:n])
    np.testing.assert_allclose(played.recording["pedal.pedal"], expected, rtol=0, atol=1e-15)
    assert np.ptp(expected) == 0.5  # it moved: 0 to the table's 0.5 within the run


def test_the_trace_names_the_files_and_its_intention_is_in_the_json(built_fmus, tmp_path):
    trace_file = tmp_path / "tip in.csv"
    trace_file.write_text("time,pedal\n0,0\n1,0.6\n2,0.6\n2.5,0.3\n")
    out = tmp_path / "results"
    (result,) = simulate_study(
        [0.5],
        out_dir=out,
        fmu_dir=built_fmus["PedalSource"].parent,
        settings=_settings(pedal_trace=trace_file),
        plots=False,
    )
    assert (out / "start_pedal50_trace-tip-in.csv").is_file()
    (row,) = json_rows([result.metrics], [result.provenance], [result.recording])
    series = row["intention"]
    assert series == intention_series(result.recording)
    rec = result.recording
    at = np.searchsorted(rec["time"], series["time_s"])
    assert series["value"] == rec["controller.intention"][at].tolist()
    held = np.interp(rec["time"], series["time_s"], np.arange(len(at)))
    assert (
        rec["controller.intention"] == np.array(series["value"])[np.floor(held).astype(int)]
    ).all()
    assert len(series["time_s"]) > 10 and max(series["value"]) > min(series["value"][1:])


def test_the_trace_and_a_profile_override_exclude_each_other(built_fmus, tmp_path):
    with pytest.raises(
        ConfigurationError, match=r"pedal.profile: the pedal trace sets the profile"
    ):
        run_start(
            built_fmus,
            0.5,
            _settings(pedal_trace=PedalTrace((0.0, 1.0), (0.0, 0.5))),
            overrides={"pedal.profile": 1},
        )
    bad = tmp_path / "bad.csv"
    bad.write_text("time,pedal\n0,0\n1,7\n")
    with pytest.raises(ConfigurationError, match=r"bad.csv, line 3: pedal opening .* got 7.0"):
        StudySettings(pedal_trace=bad)
    with pytest.raises(ConfigurationError, match="a PedalTrace or a CSV file's path, got 3"):
        StudySettings(pedal_trace=3)
    assert dataclasses.replace(StudySettings(), pedal_trace=None).pedal_trace is None
