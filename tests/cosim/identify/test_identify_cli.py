"""``hmcvt identify --data``: user files, the validation rule, bad files and bad options."""

import contextlib
import io
import json

import numpy as np
import pytest
from conftest import eq9_step

from cosim.cli.main import main
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN

HEADER = "t,u,y\n"


def _write(path, t, u, y):
    path.write_text(_text(*([repr(float(v)) for v in col] for col in (t, u, y))))
    return path


@pytest.fixture
def eq9_files(tmp_path):
    """Three step tests of eq. 9 (offsets added), 5 ms samples."""
    files = []
    for k, (amplitude, step_s) in enumerate(((0.1, 0.5), (0.2, 0.3), (0.15, 0.4)), 1):
        t, u, y = eq9_step(amplitude, step_s)
        files.append(_write(tmp_path / f"step{k}.csv", t, u + 0.3, y + 0.08))
    return files


def _identify_json(files, *extra):
    argv = ["identify", *[a for f in files for a in ("--data", str(f))], *extra]
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*argv, "--time", "t", "--input", "u", "--output", "y", "--json"]) == 0
    return json.loads(out.getvalue())


def test_identify_data_validation_option_and_resampling(eq9_files, tmp_path):
    """--validation FILE holds it out; an irregular file is resampled to the coarsest grid."""
    t, u, y = eq9_step(0.1, 0.5)
    keep = np.ones(t.size, bool)
    keep[7::11] = False  # drop samples: not uniform
    irregular = _write(tmp_path / "irregular.csv", t[keep], u[keep] + 0.3, y[keep] + 0.08)
    report = _identify_json([irregular, eq9_files[1]], "--validation", str(eq9_files[2]))
    assert report["data"]["estimation"] == [str(irregular), str(eq9_files[1])]
    assert report["data"]["validation"] == [str(eq9_files[2])] and report["bench"] is None
    assert report["data"]["resample_s"] == pytest.approx((t[-1] - t[0]) / (keep.sum() - 1))
    got = [report["K"], report["a3"], report["a2"], report["a1"]]
    # the coarser grid moves the step by up to one sample, which the fit absorbs in a3 (3 %)
    np.testing.assert_allclose(got, [EQ9_GAIN, *EQ9_DENOMINATOR[:3]], rtol=0.05)
    assert report["structure"] == "P3" and report["validation_fit_percent"] > 99.0
    assert report["parameters"]["plant.identified_gain"] == report["K"]


def _bad(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt identify: error: ") and err.count("\n") == 1, err
    assert message in err and "Traceback" not in err, err


def _text(t, u, y, header=HEADER):
    """CSV text of three columns (numbers or strings)."""
    return header + "".join(f"{a},{b},{c}\n" for a, b, c in zip(t, u, y, strict=True))


T = [round(0.01 * k, 2) for k in range(40)]
U = [0.0] * 10 + [1.0] * 30
Y = [0.0] * 40


def _with(values, k, value):
    return [value if i == k else v for i, v in enumerate(values)]


#: Every bad-file case of the issue (and more): file text -> message.
BAD_FILES = {
    "missing column": (
        _text(T, U, Y, "t,x,y\n"),
        "bad.csv: no input column 'u'; the columns are ['t', 'x', 'y']",
    ),
    "fewer than 20 samples": (
        _text(T[:19], U[:19], Y[:19]),
        "bad.csv: 19 samples; identification needs at least 20",
    ),
    "non-monotonic time": (
        _text(_with(T, 21, 0.1), U, Y),
        "time column 't' decreases at line 23 (0.1 s after 0.2 s); time must be strictly",
    ),
    "duplicated time": (
        _text(_with(T, 21, 0.2), U, Y),
        "time column 't' is duplicated at line 22 and line 23 (0.2 s twice)",
    ),
    "NaN": (
        _text(T, U, _with(Y, 5, "nan")),
        "bad.csv: column 'y' has nan at line 7; every value must be a finite number",
    ),
    "inf": (
        _text(T, _with(U, 3, "inf"), Y),
        "bad.csv: column 'u' has inf at line 5; every value must be a finite number",
    ),
    "constant input": (
        _text(T, [0.5] * 40, T),
        "bad.csv: input column 'u' is constant (0.5 in all 40 samples)",
    ),
    "not a number": (
        _text(T, _with(U, 9, "high"), Y),
        "bad.csv: line 11, column 'u': 'high' is not a number",
    ),
    "empty": ("", "bad.csv: empty file; the first line must name the columns"),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_identify_data_bad_file_exits_2_naming_the_problem(capsys, tmp_path, eq9_files, case):
    text, message = BAD_FILES[case]
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    argv = ["identify", "--data", str(bad), "--data", str(eq9_files[0])]
    _bad(capsys, [*argv, "--time", "t", "--input", "u", "--output", "y"], message)


@pytest.mark.parametrize("kind", ["missing", "binary", "folder"])
def test_identify_data_unreadable_file_exits_2(capsys, tmp_path, eq9_files, kind):
    path = tmp_path / "bad.csv"
    if kind == "binary":
        path.write_bytes(b"\xff\xfe\x00\x81")
    elif kind == "folder":
        path.mkdir()
    message = "bad.csv: no such file" if kind == "missing" else "cannot be read as a UTF-8 CSV"
    argv = ["identify", "--data", str(path), "--data", str(eq9_files[0])]
    _bad(capsys, [*argv, "--time", "t", "--input", "u", "--output", "y"], message)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--bench", "free"], "--bench is a bench option, not one of --data"),
        (["--set", "plant.vehicle_mass=7000"], "--set is a bench option, not one of --data"),
        (["--lowpass", "1000"], "cutoff_hz must be within (0, 100) Hz (the Nyquist frequency)"),
        (["--resample", "-1"], "resampling step_s must be within"),
    ],
)
def test_identify_data_refuses_bad_options(capsys, eq9_files, extra, message):
    argv = ["identify", "--data", str(eq9_files[0]), "--data", str(eq9_files[1])]
    _bad(capsys, [*argv, "--time", "t", "--input", "u", "--output", "y", *extra], message)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--data", "a.csv", "--time", "t"], "--data needs the column names --input, --output"),
        (["--time", "t"], "--time needs --data FILE"),
        (["--validation", "v.csv"], "--validation needs --data FILE"),
        (["--pedal", "1.5"], "bench pedal opening must be within [0, 1], got 1.5"),
        (["--set", "controller.control_scale_factor=0.1"], "takes plant parameters only"),
        (["--set", "plant.initial_pedal=0.3"], "plant.initial_pedal is set by the bench (--pedal"),
        (["--set", "plant.vehicle_mass=-1"], "vehicle_mass must be within (0, inf) [kg]"),
        (["--set", "plant.identified_a3=1"], "needs identified_a2 * identified_a1 > identified_a3"),
    ],
)
def test_identify_refuses_bad_usage(capsys, tmp_path, argv, message):
    bench = [] if "--data" in argv or "--time" in argv or "--validation" in argv else ["--fmu-dir"]
    _bad(capsys, ["identify", *bench, *([str(tmp_path)] if bench else []), *argv], message)


def test_identify_data_needs_two_files_or_a_validation_file(capsys, eq9_files):
    argv = ["identify", "--data", str(eq9_files[0]), "--time", "t", "--input", "u", "--output", "y"]
    _bad(capsys, argv, "give at least two data files (the last one is held out for validation)")


def test_unstable_paper_fit_gets_no_parameter_file(eq9_identified, eq9_tests, tmp_path):
    """A paper-structure fit the plant would refuse: reported, and no parameter file."""
    import dataclasses

    from cosim.identify import ContinuousModel, Identification
    from cosim.identify.workflow import report_text

    bad = ContinuousModel([0.25], [1.0, 0.01, 0.1, 1.0])  # a2 a1 = 0.001 < a3 = 1
    paper = dataclasses.replace(eq9_identified.paper, model=bad)
    result = dataclasses.replace(eq9_identified, paper=paper)
    ident = Identification(result, *eq9_tests)
    report = ident.as_dict()
    assert report["parameters"] is None
    assert "cannot run in the plant's identified mode" in report["parameters_problem"]
    assert "identified_a2 * identified_a1 > identified_a3" in report["parameters_problem"]
    assert "no parameter file: the fitted paper structure" in report_text(report)
    written = ident.write(tmp_path)
    assert "parameters" not in written and not (tmp_path / "identified_model.txt").exists()
    assert (tmp_path / "identified_model.json").is_file() and (tmp_path / "identify.png").is_file()
