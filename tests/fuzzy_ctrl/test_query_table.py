from pathlib import Path

import numpy as np
import pytest
from printed import assert_printed_in

from fuzzy_ctrl import (
    ControllerError,
    QueryTable,
    format_table,
    grid_points,
    grid_table,
    paper_calibration,
    query_table,
    surface,
    table_text,
)

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "controller.md"


@pytest.fixture
def qt(rate):
    return QueryTable(query_table(rate), 0, -5)


def test_nearest_lookup_rounds_half_up_and_clamps(qt):
    assert qt.nearest(0.5, -5.0) == qt.rows[1][0]
    assert qt.nearest(0.49, -4.5) == qt.rows[0][1]
    assert qt.nearest(-3.0, 99.0) == qt.rows[0][10]
    assert qt.nearest(12.0, -99.0) == qt.rows[8][0]


def test_bilinear_lookup_hits_nodes_and_interpolates(qt):
    assert qt.bilinear(3.0, 2.0) == qt.rows[3][7]
    mid = qt.bilinear(3.5, 2.5)
    expected = (qt.rows[3][7] + qt.rows[3][8] + qt.rows[4][7] + qt.rows[4][8]) / 4
    assert mid == pytest.approx(expected)
    assert qt.bilinear(8.0, 5.0) == qt.rows[8][10]
    assert qt.bilinear(-1.0, -7.0) == qt.rows[0][0]


def test_table_lookup_differs_from_inference_by_documented_amount(rate, qt):
    i, e = np.meshgrid(np.linspace(0, 8, 81), np.linspace(-5, 5, 101), indexing="ij")
    full = rate.evaluate(i, e)
    near = np.vectorize(qt.nearest)(i, e)
    bil = np.vectorize(qt.bilinear)(i, e)
    # docs/controller.md: nearest differs by up to 1.43, bilinear by up to 0.71.
    assert 1.3 < np.max(np.abs(near - full)) < 1.5
    assert 0.6 < np.max(np.abs(bil - full)) < 0.75


def test_query_table_needs_two_inputs(intention):
    fis = intention
    one = type(fis)(
        fis.name,
        fis.inputs[:1],
        fis.output,
        tuple(type(r)(r.antecedent[:1], r.consequent) for r in fis.rules),
    )
    with pytest.raises(ControllerError, match="2-input"):
        query_table(one)


def test_query_table_rejects_bad_array():
    with pytest.raises(ControllerError, match="2 x 2"):
        QueryTable(np.zeros(3), 0, 0)


def test_query_table_on_an_uneven_grid():
    # f(x, y) = 2 x + 3 y + x y is bilinear: the lookup is exact for it on any grid
    xs, ys = [0.0, 0.25, 0.75, 1.0], [-2.0, 0.0, 3.0]
    x, y = np.meshgrid(xs, ys, indexing="ij")
    qt = QueryTable(2 * x + 3 * y + x * y, xs, ys)
    for u, v in [(0.05, -1.0), (0.3, 2.0), (0.99, 2.9), (0.5, 0.0)]:
        assert qt.bilinear(u, v) == pytest.approx(2 * u + 3 * v + u * v)
    assert qt.bilinear(-5.0, 9.0) == pytest.approx(0.0 + 9.0)  # clamped to (0, 3)
    assert qt.nearest(0.5, 1.5) == qt.rows[2][2]  # midpoints: ties go up
    assert qt.nearest(0.49, 1.49) == qt.rows[1][1]


@pytest.mark.parametrize(
    ("rows", "match"),
    [([0.0, 1.0], "row points must be 3 finite numbers"), ([0.0, 2.0, 1.0], "strictly increasing")],
)
def test_query_table_rejects_bad_points(rows, match):
    with pytest.raises(ControllerError, match=match):
        QueryTable(np.zeros((3, 2)), rows, 0)


def test_grid_points_add_the_set_corners(intention):
    pedal = grid_points(intention.inputs[0], 0.25)
    assert pedal.tolist() == pytest.approx(
        [0.0, 0.2422, 0.25, 1 / 3, 0.5, 2 / 3, 0.75, 0.7578, 1.0]
    )
    assert grid_points(intention.inputs[1], 1.0).tolist() == [-2.0, -1.0, 0.0, 1.0, 2.0]


@pytest.mark.parametrize("step", [0.3, 0.0, -0.1])
def test_grid_points_need_a_step_dividing_the_range(intention, step):
    with pytest.raises(ControllerError, match="must be > 0 and divide its range"):
        grid_points(intention.inputs[0], step)


def test_grid_table_equals_inference_at_its_nodes(rate):
    qt = grid_table(rate, (0.5, 0.5))
    i, e = np.meshgrid(qt.row_points, qt.column_points, indexing="ij")
    np.testing.assert_allclose(qt.rows, rate.evaluate(i, e), rtol=0, atol=1e-12)
    assert len(qt.row_points) == 17 and qt.column_points[1] == -4.5


def test_format_table_text_and_csv():
    table = np.array([[0.5, 1.0], [2.0, 3.25]])
    text = format_table(table, 0, -1)
    assert text.splitlines()[0].split() == ["I\\E", "-1", "0"]
    assert format_table(table, 0, -1, csv=True) == "I\\E,-1,0\n0,0.500,1.000\n1,2.000,3.250\n"


def test_surface_grid(rate):
    x1, _, y = surface(rate, n=5)
    assert x1.shape == y.shape == (5, 5)
    assert y[2, 2] == pytest.approx(rate.evaluate(4.0, 0.0))


@pytest.mark.parametrize("doc", [DOC, ROOT / "README.md"], ids=lambda p: p.name)
def test_query_table_in_docs_is_generated_text(doc):
    assert_printed_in(table_text(), doc.read_text(), doc.name)
    if doc == DOC:  # docs/controller.md also shows the paper's sets
        assert_printed_in(table_text(params=paper_calibration()), DOC.read_text(), DOC.name)
