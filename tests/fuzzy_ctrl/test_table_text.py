import pytest

from fuzzy_ctrl import (
    ControllerError,
    default_controller_params,
    io_fcl,
    io_fis,
    paper_calibration,
    rate_fis,
    table_text,
)


def test_table_text_formats(rate):
    text = table_text()
    assert text.splitlines()[0].split()[:3] == ["I\\E", "-5", "-4"]
    assert len(text.splitlines()) == 10
    csv = table_text("csv").splitlines()
    assert csv[1].startswith("0,0.383,0.427,")  # the tuned sets; the paper's start 0.556
    assert io_fis.from_text(table_text("fis")) == rate_fis(
        *default_controller_params().sets.peaks()
    )
    paper = table_text("fis", params=paper_calibration())
    assert io_fis.from_text(paper) == rate_fis()
    assert io_fcl.from_text(table_text("fcl", params=paper_calibration())) == rate


def test_table_text_discrete_centroid_differs():
    assert table_text("csv", centroid="discrete") != table_text("csv")


@pytest.mark.parametrize(
    ("args", "match"), [(("xml",), "table format"), (("csv", "mom"), "centroid")]
)
def test_table_text_rejects_bad_choice(args, match):
    with pytest.raises(ControllerError, match=match):
        table_text(*args)
