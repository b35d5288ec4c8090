import numpy as np
import pytest
from fuzzy_refs import cpp_fuzzylite_evaluate

from fuzzy_ctrl import FisFormatError, io_fis, query_table


def test_fis_round_trip_is_exact(rate, intention, tmp_path):
    for fis in (rate, intention):
        path = tmp_path / f"{fis.name}.fis"
        io_fis.write(fis, path)
        assert io_fis.read(path) == fis


def test_fis_text_has_matlab_sections(rate):
    text = io_fis.to_text(rate)
    assert "[System]\nName='displacement_ratio_rate'\nType='mamdani'" in text
    assert "MF1='VS':'trimf',[0 0 2]" in text
    assert "\n1 1, 1 (1) : 1\n" in text


def test_fis_reads_matlab_style_text(rate):
    text = io_fis.to_text(rate).replace("[0 0 2]", "[0, 0, 2]") + "% comment\n"
    assert io_fis.from_text(text) == rate


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("AndMethod='min'", "AndMethod='prod'", "AndMethod must be 'min'"),
        ("Type='mamdani'", "Type='sugeno'", "Type must be 'mamdani'"),
        ("NumOutputs=1", "NumOutputs=2", "NumOutputs must be 1"),
        ("1 1, 1 (1) : 1", "1 1 1 (1) : 1", "rule must read"),
        ("NumMFs=5", "NumMFs=6", "lacks key 'MF6'"),
        ("[System]", "Name='x'\n[System]", "outside any section"),
    ],
)
def test_fis_reader_rejects_bad_text(rate, old, new, match):
    with pytest.raises(FisFormatError, match=match):
        io_fis.from_text(io_fis.to_text(rate).replace(old, new, 1))


def test_fis_loads_in_cpp_fuzzylite_with_same_table(rate, table_points, tmp_path):
    path = tmp_path / "rate.fis"
    io_fis.write(rate, path)
    ref = cpp_fuzzylite_evaluate(path, "fis", ("I", "E"), table_points, tmp_path)
    assert np.max(np.abs(query_table(rate) - ref)) < 1e-3
