import numpy as np
import pytest

from fuzzy_ctrl import query_table
from fuzzy_ctrl.rate import RATE_TABLE, RATE_TERMS

#: Paper Table 1 transcribed from docs/paper.md section 4 (rows I = VS..VB, columns E = VS..VB).
PAPER_TABLE_1 = """
VS  VS  S   LS  LS  LS  M
S   LS  LS  LS  LS  LS  M
LS  M   M   M   LB  LB  LB
M   LB  LB  B   B   B   B
M   LB  B   VB  VB  VB  VB
"""


def test_rate_fis_rules_are_paper_table_1(rate):
    paper = [line.split() for line in PAPER_TABLE_1.strip().splitlines()]
    assert [list(row) for row in RATE_TABLE] == paper
    assert len(rate.rules) == 35
    seen = set()
    for rule in rate.rules:
        i, e = rule.antecedent
        assert rule.connective == "and" and rule.weight == 1.0
        assert rate.inputs[0].terms[i - 1].name == ("VS", "S", "M", "B", "VB")[i - 1]
        assert rate.output.terms[rule.consequent - 1].name == paper[i - 1][e - 1]
        seen.add((i, e))
    assert len(seen) == 35  # every cell of the table exactly once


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


def test_rate_intention_variable_is_intention_fis_output(rate):
    from fuzzy_ctrl import intention_fis
    from fuzzy_ctrl.rate import INTENTION_RANGE, intention_variable

    i = intention_variable()
    assert i.range == INTENTION_RANGE and i.term_names == ("VS", "S", "M", "B", "VB")
    assert rate.inputs[0] == i == intention_fis().output
