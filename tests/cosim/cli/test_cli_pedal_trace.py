"""``hmcvt simulate --pedal-trace`` and ``hmcvt export-pedal-fmu`` end to end."""

import json

import fmpy
import numpy as np
import pytest

from cosim.cli.main import main
from cosim.study.tables import JSON_SCHEMA_VERSION
from hmcvt_plant.trace import read_pedal_trace

pytestmark = pytest.mark.integration

TRACE = "# a recorded tip-in\ntime [s],pedal [1]\n0,0.0\n0.6,0.7\n2.0,0.7\n2.6,0.4\n"


@pytest.fixture
def trace_file(tmp_path):
    path = tmp_path / "tipin_rec.csv"
    path.write_text(TRACE)
    return path


def test_simulate_plays_the_trace(capsys, built_fmus, tmp_path, trace_file):
    out, fmu_dir = tmp_path / "results", str(built_fmus["PedalSource"].parent)
    argv = ["simulate", "--pedal", "0.7", "--pedal-trace", str(trace_file), "--stop-time", "4"]
    argv += ["--step", "coupling", "--json", "--out", str(out), "--fmu-dir", fmu_dir]
    assert main(argv) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["schema_version"] == JSON_SCHEMA_VERSION and row["pedal_profile"] == "trace"
    assert row["pedal_profile_parameters"]["trace_name"] == "tipin_rec"
    assert row["paper_start_time_s"] is None  # the paper's values are for its steps
    times, values = row["intention"]["time_s"], row["intention"]["value"]
    assert len(times) == len(values) > 10 and times == sorted(times)
    assert max(values) - min(values[1:]) > 0.5  # the press and the release move I
    csv = out / "start_pedal70_trace-tipin_rec.csv"
    recording = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    trace = read_pedal_trace(trace_file)
    np.testing.assert_allclose(
        recording["pedal.pedal"], np.interp(recording["time"], trace.time_s, trace.opening)
    )
    assert {"pedal.png", "intention.png"} <= {p.name for p in out.iterdir()}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("time,pedal\n0,0\n1,1.2\n", "line 3: pedal opening must be within [0, 1], got 1.2"),
        ("t,pedal\n0,0\n1,1\n", "the header must name the columns time and pedal"),
        (None, "cannot be read (no such file)"),
    ],
)
def test_simulate_refuses_a_bad_trace_in_one_line(capsys, tmp_path, text, message):
    path = tmp_path / "bad.csv"
    if text is not None:
        path.write_text(text)
    assert main(["simulate", "--pedal-trace", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt simulate: error: pedal trace ") and err.count("\n") == 1, err
    assert message in err and str(path) in err


def test_export_pedal_fmu_writes_a_copy_any_host_plays(capsys, built_fmus, tmp_path, trace_file):
    out, fmu_dir = tmp_path / "PedalTrace.fmu", str(built_fmus["PedalSource"].parent)
    argv = ["export-pedal-fmu", "--trace", str(trace_file), "--out", str(out)]
    assert main([*argv, "--fmu-dir", fmu_dir]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    result = fmpy.simulate_fmu(str(out), stop_time=3.0, output_interval=0.1)
    trace = read_pedal_trace(trace_file)
    np.testing.assert_allclose(
        result["pedal"], np.interp(result["time"], trace.time_s, trace.opening), atol=1e-12
    )
    bad = tmp_path / "bad.csv"
    bad.write_text("time,pedal\n0,0\n0,1\n")
    assert main(["export-pedal-fmu", "--trace", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "line 3: time must be > the previous row's 0.0 s" in err and err.count("\n") == 1
