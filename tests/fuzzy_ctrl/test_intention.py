import numpy as np
import pytest
from fuzzy_refs import cpp_fuzzylite_evaluate

from fuzzy_ctrl import (
    PAPER_CALIBRATION,
    ParameterError,
    StartController,
    intention_fis,
    intention_table,
    io_fcl,
    params_from_flat,
)


@pytest.mark.parametrize(("pedal", "level"), [(0.25, 1.0), (0.5, 4.0), (0.75, 7.0)])
def test_intention_steady_pedal_hits_calibrated_levels(intention, pedal, level):
    assert intention.evaluate(pedal, 0.0) == pytest.approx(level, abs=0.01)


def test_intention_rises_with_pedal_and_stays_in_centroid_limits(intention):
    pedal = np.linspace(0.0, 1.0, 101)
    levels = intention.evaluate(pedal, 0.0)
    assert np.all(np.diff(levels) >= -1e-12)
    assert levels[0] == pytest.approx(2 / 3) and levels[-1] == pytest.approx(22 / 3)


def test_intention_fast_press_raises_and_release_lowers(intention):
    for pedal in (0.25, 0.5, 0.75):
        steady = intention.evaluate(pedal, 0.0)
        assert intention.evaluate(pedal, 2.0) > steady + 0.3
        assert intention.evaluate(pedal, -2.0) < steady - 0.3


def test_intention_fcl_loads_in_cpp_fuzzylite(intention, tmp_path):
    path = tmp_path / "intention.fcl"
    io_fcl.write(intention, path)
    pedal, rate = np.meshgrid(np.linspace(0, 1, 9), np.linspace(-2, 2, 5))
    ref = cpp_fuzzylite_evaluate(path, "fcl", ("pedal", "pedal_rate"), (pedal, rate), tmp_path)
    np.testing.assert_allclose(intention.evaluate(pedal, rate), ref, atol=1e-3)


def test_intention_table_grid_holds_the_pedal_set_corners():
    qt = intention_table()
    assert len(qt.row_points) == 105 and len(qt.column_points) == 41
    for corner in (0.2422, 1 / 3, 2 / 3, 0.7578):
        assert min(abs(x - corner) for x in qt.row_points) < 1e-12


def test_intention_table_bilinear_is_within_stated_tolerance_of_inference(intention):
    """docs/controller.md: bilinear within 0.12 (mean 0.003) of inference; steady within 0.015."""
    qt = intention_table()
    pedal, rate = np.meshgrid(np.linspace(0, 1, 501), np.linspace(-2, 2, 201), indexing="ij")
    error = np.abs(np.vectorize(qt.bilinear)(pedal, rate) - intention.evaluate(pedal, rate))
    assert error.max() < 0.12 and error.mean() < 0.003
    steady = np.linspace(0, 1, 2001)
    table = np.array([qt.bilinear(p, 0.0) for p in steady])
    assert np.max(np.abs(table - intention.evaluate(steady, 0.0))) < 0.015
    assert np.all(np.diff(table) >= 0.0)  # monotone in the pedal like the FIS


def test_intention_with_moved_pedal_corners_loads_in_cpp_fuzzylite(tmp_path):
    """The corners as parameters: another FIS, cross-checked as the default one."""
    fis = intention_fis(0.0, 0.3)
    path = tmp_path / "moved.fcl"
    io_fcl.write(fis, path)
    pedal, rate = np.meshgrid(np.linspace(0, 1, 11), np.linspace(-2, 2, 5))
    ref = cpp_fuzzylite_evaluate(path, "fcl", ("pedal", "pedal_rate"), (pedal, rate), tmp_path)
    np.testing.assert_allclose(fis.evaluate(pedal, rate), ref, atol=1e-3)
    # no plateau: the intention rises from the first opening on
    assert fis.evaluate(0.05, 0.0) > fis.evaluate(0.0, 0.0) + 0.1


def test_the_controller_reads_its_intention_corners():
    corners = {"intention_pedal_plateau_end": 0.1, "intention_pedal_small_peak": 0.3}
    p = params_from_flat(PAPER_CALIBRATION | corners)
    c = StartController(p)
    assert c.intention_table.bilinear(0.2, 0.0) == pytest.approx(
        float(intention_fis(0.1, 0.3).evaluate(0.2, 0.0)), abs=0.015
    )
    assert c.intention_table.bilinear(0.2, 0.0) > intention_table().bilinear(0.2, 0.0) + 0.3
    with pytest.raises(ParameterError, match=r"intention_pedal_plateau_end < .*got 0.3 and 0.3"):
        params_from_flat({"intention_pedal_plateau_end": 0.3, "intention_pedal_small_peak": 0.3})
