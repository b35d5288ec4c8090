"""The peaks of the sets of I, E and U as controller parameters (``sets_*_peaks_*``)."""

import numpy as np
import pytest
from fuzzy_refs import cpp_fuzzylite_evaluate

from fuzzy_ctrl import (
    ParameterError,
    StartController,
    default_controller_params,
    intention_fis,
    io_fcl,
    paper_calibration,
    params_from_flat,
    query_table,
    rate_fis,
)
from fuzzy_ctrl.mf import triangle_terms

MOVED = {
    "sets_intention_peaks_1": 1.5,
    "sets_intention_peaks_2": 4.5,
    "sets_intention_peaks_3": 6.5,
    "sets_deviation_peaks_1": -4.0,
    "sets_deviation_peaks_2": -0.8,
    "sets_deviation_peaks_3": 0.1,
    "sets_deviation_peaks_4": 0.9,
    "sets_deviation_peaks_5": 2.5,
    "sets_rate_peaks_1": 1.0,
    "sets_rate_peaks_2": 3.0,
    "sets_rate_peaks_3": 5.2,
    "sets_rate_peaks_4": 7.0,
    "sets_rate_peaks_5": 9.0,
}


def test_the_paper_calibration_has_the_papers_evenly_spaced_sets():
    assert rate_fis(*paper_calibration().sets.peaks()) == rate_fis()
    assert rate_fis(*default_controller_params().sets.peaks()) != rate_fis()  # tuned


def test_triangle_terms_are_a_partition_of_unity():
    peaks = (-5.0, -4.0, -0.8, 0.1, 0.9, 2.5, 5.0)
    x = np.linspace(-5.0, 5.0, 1001)
    total = sum(t(x) for t in triangle_terms(tuple("abcdefg"), peaks))
    np.testing.assert_allclose(total, 1.0, atol=1e-12)


def test_moved_rate_fis_agrees_with_fuzzylite(tmp_path):
    """Another partition of I, E and U, cross-checked as the paper's one is."""
    fis = rate_fis(*params_from_flat(MOVED).sets.peaks())
    path = tmp_path / "moved_rate.fcl"
    io_fcl.write(fis, path)
    i, e = np.meshgrid(np.linspace(0, 8, 9), np.linspace(-5, 5, 11))
    ref = cpp_fuzzylite_evaluate(path, "fcl", ("I", "E"), (i, e), tmp_path)
    np.testing.assert_allclose(fis.evaluate(i, e), ref, atol=1e-3)
    assert not np.allclose(fis.evaluate(i, e), rate_fis().evaluate(i, e), atol=0.05)


def test_intention_output_follows_its_sets():
    """A steady half pedal fires only (M, Z) -> M: I is the centroid of the M triangle."""
    peaks = params_from_flat(MOVED).sets.peaks()[0]
    fis = intention_fis(intention_peaks=peaks)
    assert float(fis.evaluate(0.5, 0.0)) == pytest.approx((1.5 + 4.5 + 6.5) / 3, abs=1e-9)
    assert float(intention_fis().evaluate(0.5, 0.0)) == pytest.approx(4.0, abs=1e-9)


def test_the_controller_reads_its_sets():
    p = params_from_flat(MOVED)
    c = StartController(p)
    np.testing.assert_array_equal(np.array(c.table.rows), query_table(rate_fis(*p.sets.peaks())))
    assert c.intention_table.bilinear(0.5, 0.0) == pytest.approx(12.5 / 3, abs=1e-9)
    default = StartController(default_controller_params())
    assert c.rate_limits != default.rate_limits  # the output sets bound the rate


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"sets_rate_peaks_2": 1.0}, r"sets_rate_peaks_1..5 must increase strictly inside 0..10"),
        ({"sets_deviation_peaks_1": -5.0}, r"sets_deviation_peaks_1..5 .* got -5.0, "),
        ({"sets_intention_peaks_3": 9.0}, r"sets_intention_peaks_3 .*9"),
    ],
)
def test_disordered_or_outside_peaks_are_refused(changes, message):
    with pytest.raises(ParameterError, match=message):
        params_from_flat(changes)
