import numpy as np
import pytest

from fuzzy_ctrl import query_table
from fuzzy_ctrl.rate import RATE_TABLE, RATE_TERMS


def test_rate_fis_rules_are_paper_table_1(rate):
    for rule in rate.rules:
        i, e = rule.antecedent
        assert rate.output.terms[rule.consequent - 1].name == RATE_TABLE[i - 1][e - 1]
    assert len(rate.rules) == 35
    assert RATE_TABLE[4] == ("M", "LB", "B", "VB", "VB", "VB", "VB")


def test_rate_fis_sets_are_evenly_spaced_with_shoulders(rate):
    u = rate.output
    assert u.term_names == RATE_TERMS
    assert u.terms[0].params == (0.0, 0.0, pytest.approx(10 / 6))
    assert u.terms[-1].params == (pytest.approx(50 / 6), 10.0, 10.0)
    assert [t.params[1] for t in rate.inputs[0].terms] == [0, 2, 4, 6, 8]


def test_query_table_shape_and_range(rate):
    table = query_table(rate)
    assert table.shape == (9, 11)
    assert table.min() == pytest.approx(10 / 18)  # U >= 0.556 everywhere: no stall guard
    assert table.max() < 10.0


def test_query_table_rises_with_intention_at_zero_deviation(rate):
    column = query_table(rate)[:, 5]
    assert np.all(np.diff(column) >= -1e-12)
