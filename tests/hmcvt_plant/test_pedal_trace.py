"""hmcvt_plant.trace: a recorded pedal trace, its CSV file and the trace profile."""

import numpy as np
import pytest

from hmcvt_plant.driver import TRACE, PedalParams, PedalProfile, profile_parameters
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.trace import PedalTrace, read_pedal_trace, trace_name


def _csv(tmp_path, text, name="drive.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_trace_interpolates_as_numpy_interp_and_holds_outside():
    rng = np.random.default_rng(7)
    times = np.cumsum(rng.uniform(0.01, 0.5, 40))
    openings = rng.uniform(0.0, 1.0, 40)
    trace = PedalTrace(tuple(times), tuple(openings))
    queries = np.concatenate(
        [[-5.0, times[0], times[-1], times[-1] + 3.0], rng.uniform(-1, 25, 500)]
    )
    got = [trace.value(t) for t in queries]
    assert got == np.interp(queries, times, openings).tolist()
    assert trace.value(-5.0) == openings[0] and trace.value(1e9) == openings[-1]
    profile = PedalProfile(PedalParams(profile=TRACE), trace=trace)
    assert [profile.value(t) for t in queries] == got


def test_the_csv_text_reads_back_exactly(tmp_path):
    trace = PedalTrace((0.0, 0.1, 1.0 / 3.0, 2.5), (0.0, 0.123456789012345, 0.7, 2.0 / 3.0), "x")
    back = read_pedal_trace(_csv(tmp_path, trace.csv_text()), name="x")
    assert back == trace and back.digest == trace.digest


@pytest.mark.parametrize(
    "text",
    [
        "time,pedal\n0,0.1\n1,0.5\n",
        "# recorded on the test track\n\nTime [s], Pedal [1], speed\n0,0.1,3\n1,0.5,4\n",
        '"pedal","time"\n0.1,0\n0.5,1\n',
        "time [ s ],pedal\r\n0.0,0.1\r\n1.0,0.5\r\n\r\n",
    ],
)
def test_headers_with_units_other_columns_and_comments_are_read(tmp_path, text):
    trace = read_pedal_trace(_csv(tmp_path, text, "lap 3 (wet).csv"))
    assert (trace.time_s, trace.opening, trace.name) == ((0.0, 1.0), (0.1, 0.5), "lap-3-wet")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("time,pedal\n0,0\n1,1.5\n", "line 3: pedal opening must be within [0, 1], got 1.5"),
        ("time,pedal\n0,0\n1,-0.1\n", "line 3: pedal opening must be within [0, 1], got -0.1"),
        ("time,pedal\n0,0\n1,nan\n", "line 3: pedal opening must be within [0, 1], got nan"),
        ("time,pedal\n0,0\n0,0.5\n", "line 3: time must be > the previous row's 0.0 s"),
        ("time,pedal\n1,0\n0.5,0.5\n", "got 0.5 s"),
        ("time,pedal\n0,0\ninf,0.5\n", "line 3: time must be a finite number [s], got inf"),
        (
            "time,pedal\n0,0\n1,full\n",
            "line 3: pedal must be a number [1, within [0, 1]], got 'full'",
        ),
        ("time,pedal\n0,0\n1\n", "line 3: pedal must be a number [1, within [0, 1]], got ''"),
        ("time,pedal\nzero,0\n1,0.5\n", "line 2: time must be a number [s], got 'zero'"),
        ("time,pedal\n0,0.5\n", "needs at least 2 rows, got 1"),
        ("time,opening\n0,0\n1,1\n", "the header must name the columns time and pedal"),
        ("time,opening\n0,0\n1,1\n", "missing pedal, got 'time,opening'"),
        ("time [ms],pedal\n0,0\n1,1\n", "line 1: column time must be in [s], got [ms]"),
        ("time,pedal [%]\n0,0\n1,1\n", "column pedal must be in [1], got [%]"),
        ("time,pedal,pedal\n0,0,0\n1,1,1\n", "column pedal appears twice"),
        ("# only a comment\n", "no header line (time,pedal)"),
        ("", "no header line"),
    ],
)
def test_a_bad_file_is_refused_naming_the_line_and_value(tmp_path, text, message):
    path = _csv(tmp_path, text)
    with pytest.raises(ParameterError) as err:
        read_pedal_trace(path)
    assert message in str(err.value) and f"pedal trace {path}" in str(err.value), err.value


def test_every_bad_row_is_named_up_to_ten(tmp_path):
    rows = "".join(f"{k},2\n" for k in range(14))
    with pytest.raises(ParameterError) as err:
        read_pedal_trace(_csv(tmp_path, "time,pedal\n" + rows))
    text = str(err.value)
    assert "line 2:" in text and "line 11:" in text and "line 12:" not in text
    assert text.endswith("... and 4 more problems")


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ParameterError, match=r"pedal trace .*nope.csv: cannot be read \(no such"):
        read_pedal_trace(tmp_path / "nope.csv")


@pytest.mark.parametrize(
    ("times", "openings", "message"),
    [
        ((0.0,), (0.5,), "needs at least 2 rows, got 1"),
        ((0.0, 1.0), (0.5,), "2 times but 1 openings"),
        ((0.0, 1.0, 1.0), (0.5, 0.5, 0.5), "row 3: time must be > the previous row's 1.0 s"),
        ((0.0, float("nan")), (0.5, 0.5), "row 2: time must be a finite number [s], got nan"),
        ((0.0, 1.0), (0.5, 1.01), "row 2: pedal opening must be within [0, 1], got 1.01"),
        ((0.0, "x"), (0.5, 0.5), "pedal trace values must be numbers"),
    ],
)
def test_a_bad_trace_is_refused_naming_the_row(times, openings, message):
    with pytest.raises(ParameterError) as err:
        PedalTrace(times, openings)
    assert message in str(err.value)


def test_a_name_is_a_file_name_tag():
    assert trace_name("lap 3 (wet)") == "lap-3-wet" and trace_name("  ") == ""
    with pytest.raises(ParameterError, match="name must be letters, digits, - and _, got 'a b'"):
        PedalTrace((0.0, 1.0), (0.0, 1.0), "a b")


def test_the_trace_profile_needs_a_trace_and_lists_it():
    with pytest.raises(ParameterError, match=r"profile 4 \(trace\) plays a recorded pedal trace"):
        PedalProfile(PedalParams(profile=TRACE))
    with pytest.raises(ParameterError, match="trace must be a PedalTrace or None, got tuple"):
        PedalProfile(PedalParams(profile=TRACE), trace=((0, 1), (0, 1)))
    trace = PedalTrace((0.0, 2.0), (0.0, 0.8), "ramp")
    listed = profile_parameters(PedalParams(profile=TRACE), trace)
    assert listed == {"trace_name": "ramp", "trace_points": 2, "trace_sha256": trace.digest}
    assert profile_parameters(PedalParams(profile=TRACE)) == {}
    profile = PedalProfile(PedalParams(profile=TRACE), trace=trace)
    profile.step(0.0, 1.5)
    state = profile.get_state()
    assert profile.outputs() == {"pedal": float(np.interp(1.5, (0.0, 2.0), (0.0, 0.8)))}
    profile.step(1.5, 10.0)
    profile.set_state(state)
    assert profile.outputs()["pedal"] == trace.value(1.5)
