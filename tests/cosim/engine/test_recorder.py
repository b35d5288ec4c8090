"""Tests of cosim.engine.recorder."""

import numpy as np
import pytest
from fmpy.util import read_csv as fmpy_read_csv
from fmpy.util import write_csv as fmpy_write_csv

from cosim.engine.recorder import Recorder, read_csv, write_csv


def test_recorder_rows_types_and_growth():
    rec = Recorder(["a.x", "a.n", "a.b"], ["Real", "Integer", "Boolean"], capacity=1)
    for i in range(5):
        rec.observe(0.1 * i, [i * 1.5, i, i % 2 == 1])
    out = rec.result()
    assert out.dtype.names == ("time", "a.x", "a.n", "a.b")
    assert out["a.n"].dtype == np.int32 and out["a.b"].dtype == np.bool_
    np.testing.assert_array_equal(out["a.x"], [0, 1.5, 3, 4.5, 6])
    assert out["a.b"].tolist() == [False, True, False, True, False]


def test_recorder_rejects_time_column_and_length_mismatch():
    with pytest.raises(ValueError, match="reserved"):
        Recorder(["time"], ["Real"], 1)
    with pytest.raises(ValueError, match="names but"):
        Recorder(["a"], [], 1)


def test_write_csv_fmpy_header_and_round_trip(tmp_path):
    rec = Recorder(["p.y", "c.flag"], ["Real", "Boolean"], 3)
    rec.observe(0.0, [1.0 / 3.0, False])
    rec.observe(0.005, [2.5e-17, True])
    path = tmp_path / "r.csv"
    write_csv(path, rec.result())
    lines = path.read_text().splitlines()
    assert lines[0] == '"time","p.y","c.flag"'
    assert lines[2].endswith(",1")
    back = read_csv(path)
    assert back["p.y"][0] == 1.0 / 3.0  # full precision
    assert fmpy_read_csv(path)["c.flag"].tolist() == [0.0, 1.0]


def test_write_csv_writes_the_bytes_of_fmpy_write_csv(tmp_path):
    rec = Recorder(["p.y", "p.n", "c.flag"], ["Real", "Integer", "Boolean"], 1)
    reals = [1.0 / 3.0, -0.0, 1e-300, 5e-324, 1.7976931348623157e308, 1e16, 123456.789, 0.1]
    reals += [float("nan"), float("inf"), -float("inf"), -2.5e-17, 1e22, 100.0]
    for i, y in enumerate(reals):
        rec.observe(0.005 * i, [y, (-1) ** i * (2**31 - 1) // (i + 1), i % 3 == 0])
    result = rec.result()
    ours, theirs = tmp_path / "ours.csv", tmp_path / "fmpy.csv"
    write_csv(ours, result)
    fields = [
        (n, np.int8 if result.dtype[n] == np.bool_ else result.dtype[n]) for n in result.dtype.names
    ]
    fmpy_write_csv(theirs, result.astype(np.dtype(fields)))
    assert ours.read_bytes() == theirs.read_bytes()


def test_write_csv_requires_time_first(tmp_path):
    bad = np.zeros(2, dtype=[("x", float), ("time", float)])
    with pytest.raises(ValueError, match="'time' first"):
        write_csv(tmp_path / "x.csv", bad)
