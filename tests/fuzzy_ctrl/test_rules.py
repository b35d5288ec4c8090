import pytest

from fuzzy_ctrl import ControllerError, Rule
from fuzzy_ctrl.rules import format_rule, parse_rule, rules_from_table


def test_parse_rule_reads_not_or_and_weight(rate):
    i, e = rate.inputs
    r = parse_rule("IF I is S OR E is NOT VB THEN U is M with 0.5", rate.inputs, rate.output)
    assert r == Rule((2, -7), 4, 0.5, "or")
    assert parse_rule(format_rule(r, (i, e), rate.output), rate.inputs, rate.output) == r


def test_parse_rule_dont_care_input(rate):
    r = parse_rule("if E is M then U is VB", rate.inputs, rate.output)
    assert r.antecedent == (0, 4)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("I is S then U is M", "must read"),
        ("if I is S then X is M", "output must be"),
        ("if I is S and E is M or E is S then U is M", "mixes"),
        ("if Q is S then U is M", "clause"),
        ("if I is XX then U is M", "no term 'XX'"),
    ],
)
def test_parse_rule_rejects_bad_text(rate, text, match):
    with pytest.raises(ControllerError, match=match):
        parse_rule(text, rate.inputs, rate.output)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"antecedent": (0, 0), "consequent": 1}, "at least one clause"),
        ({"antecedent": (1, 0), "consequent": 0}, "consequent"),
        ({"antecedent": (1, 0), "consequent": 1, "weight": 2.0}, "weight"),
        ({"antecedent": (1, 0), "consequent": 1, "connective": "xor"}, "connective"),
    ],
)
def test_rule_rejects_bad_codes(kwargs, match):
    with pytest.raises(ControllerError, match=match):
        Rule(**kwargs)


def test_rules_from_table_checks_shape(rate):
    i, e = rate.inputs
    with pytest.raises(ControllerError, match="5 x 7"):
        rules_from_table((("VS",),), i, e, rate.output)
