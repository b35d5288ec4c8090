from pathlib import Path

import numpy as np
import pytest

from fuzzy_ctrl import (
    ControllerError,
    QueryTable,
    format_table,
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
    assert table_text() in doc.read_text()
