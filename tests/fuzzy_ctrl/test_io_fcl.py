import numpy as np
import pytest
from fuzzy_refs import cpp_fuzzylite_evaluate

from fuzzy_ctrl import FisFormatError, io_fcl, query_table


def test_fcl_round_trip_is_exact(rate, intention, tmp_path):
    for fis in (rate, intention):
        path = tmp_path / f"{fis.name}.fcl"
        io_fcl.write(fis, path)
        assert io_fcl.read(path) == fis


def test_fcl_text_uses_iec_point_lists(rate):
    text = io_fcl.to_text(rate)
    assert "FUNCTION_BLOCK displacement_ratio_rate" in text
    assert "TERM VS := (0, 1) (1.6666666666666667, 0);" in text
    assert "METHOD : COG;" in text
    assert "RULE 1 : if I is VS and E is VS then U is VS;" in text


def test_fcl_reads_fuzzylite_style_terms_and_iec_accu(rate):
    text = io_fcl.to_text(rate)
    text = text.replace("TERM VS := (0, 1) (2, 0);", "TERM VS := Triangle 0 0 2;")
    text = text.replace("    ACCU : MAX;\n", "").replace(
        "ACT : MIN;", "ACT : MIN;\n    ACCU : MAX;"
    )
    text = "(* header comment *)\n" + text.replace(";\n    RULE 2", "\n    RULE 2")
    assert io_fcl.from_text(text) == rate


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("METHOD : COG;", "METHOD : MOM;", "METHOD must be COG"),
        ("AND : MIN;", "AND : PROD;", "AND must be MIN"),
        ("ACCU : MAX;", "ACCU : BSUM;", "ACCU must be MAX"),
        ("FUNCTION_BLOCK", "FUNCTION", "no FUNCTION_BLOCK"),
        ("TERM VS := (0, 1) (2, 0);", "TERM VS := (0, 0.5) (2, 0);", "triangle or trapezoid"),
        ("TERM VS := (0, 1) (2, 0);", "TERM VS := Bell 0 1 2;", "point list or one of"),
        ("RULE 1 : if I is VS", "RULE 1 : if I is XX", "FCL rule"),
        ("END_RULEBLOCK", "", "no RULEBLOCK"),
    ],
)
def test_fcl_reader_rejects_bad_text(rate, old, new, match):
    with pytest.raises(FisFormatError, match=match):
        io_fcl.from_text(io_fcl.to_text(rate).replace(old, new, 1))


def test_fcl_loads_in_cpp_fuzzylite_with_same_table(rate, table_points, tmp_path):
    path = tmp_path / "rate.fcl"
    io_fcl.write(rate, path)
    ref = cpp_fuzzylite_evaluate(path, "fcl", ("I", "E"), table_points, tmp_path)
    assert np.max(np.abs(query_table(rate) - ref)) < 1e-3
