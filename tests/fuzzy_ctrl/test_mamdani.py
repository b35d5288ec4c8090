import numpy as np
import pytest
from fuzzy_refs import (
    pyfuzzylite_engine,
    pyfuzzylite_evaluate,
    skfuzzy_control_evaluate,
    skfuzzy_control_system,
    skfuzzy_evaluate,
)

from fuzzy_ctrl import ControllerError, LinguisticVariable, MamdaniFis, MembershipFunction, Rule


def test_exact_centroid_of_single_triangle(rate):
    # I = M and E = M fire only rule (M, M) -> M; the centroid of a symmetric triangle.
    assert rate.evaluate(4.0, 0.0) == pytest.approx(5.0, abs=1e-12)
    # Clipped half triangle at the range end: centroid of VS alone is 1/3 of its base.
    assert rate.evaluate(0.0, -5.0) == pytest.approx(10.0 / 18.0, abs=1e-12)


def test_exact_centroid_matches_skfuzzy_on_query_points(rate, table_points):
    ours = rate.evaluate(*table_points)
    ref = skfuzzy_evaluate(rate, *table_points)
    assert np.max(np.abs(ours - ref)) < 1e-3


def test_exact_centroid_matches_pyfuzzylite_on_query_points(rate, table_points):
    ours = rate.evaluate(*table_points)
    ref = pyfuzzylite_evaluate(pyfuzzylite_engine(rate), rate, *table_points)
    assert np.max(np.abs(ours - ref)) < 1e-3


@pytest.mark.filterwarnings("ignore:Passing more than 2 positional:DeprecationWarning")
def test_exact_centroid_matches_skfuzzy_control_system_off_grid(rate):
    # the skfuzzy.control reference that bench/bench_fuzzy.py times
    rng = np.random.default_rng(2)
    i, e = rng.uniform(0, 8, 20), rng.uniform(-5, 5, 20)
    ref = skfuzzy_control_evaluate(skfuzzy_control_system(rate), rate, i, e)
    assert np.max(np.abs(rate.evaluate(i, e) - ref)) < 1e-3


def test_exact_centroid_matches_skfuzzy_off_grid(intention):
    rng = np.random.default_rng(1)
    pedal, rate = rng.uniform(0, 1, 15), rng.uniform(-2, 2, 15)
    ref = skfuzzy_evaluate(intention, pedal, rate)
    np.testing.assert_allclose(intention.evaluate(pedal, rate), ref, atol=1e-4)


def test_discrete_centroid_converges_to_exact(rate, table_points):
    exact = rate.evaluate(*table_points)
    d101 = rate.evaluate(*table_points, centroid="discrete")
    fine = rate.evaluate(*table_points, centroid="discrete", n_points=40001)
    # docs/controller.md: max 0.036, mean 0.006 output units on the query table.
    assert np.max(np.abs(d101 - exact)) == pytest.approx(0.036, abs=0.0005)
    assert np.mean(np.abs(d101 - exact)) == pytest.approx(0.006, abs=0.0005)
    assert np.max(np.abs(fine - exact)) < 2e-4


def _one_input_fis(rules):
    x = LinguisticVariable("x", (0.0, 1.0), (MembershipFunction("A", "trimf", (0, 0, 1)),))
    y = LinguisticVariable(
        "y",
        (0.0, 4.0),
        (
            MembershipFunction("L", "trapmf", (0, 0, 1, 2)),
            MembershipFunction("H", "trapmf", (1, 3, 4, 4)),
        ),
    )
    return MamdaniFis("t", (x,), y, rules)


def test_not_weight_and_trapezoid_agree_with_skfuzzy():
    fis = _one_input_fis((Rule((1,), 1, 0.7), Rule((-1,), 2)))
    x = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(fis.evaluate(x), skfuzzy_evaluate(fis, x), atol=1e-4)


def test_no_rule_fired_gives_middle_of_range():
    fis = _one_input_fis((Rule((1,), 1),))
    assert fis.evaluate(1.0) == pytest.approx(2.0)


def test_evaluate_broadcasts_and_clamps(rate):
    out = rate.evaluate(np.array([[4.0], [20.0]]), np.array([0.0, -9.0]))
    assert out.shape == (2, 2)
    assert out[1, 1] == pytest.approx(rate.evaluate(8.0, -5.0))


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((1.0,), {}, "takes 2 inputs"),
        ((np.nan, 0.0), {}, "input 'I' must be finite"),
        ((1.0, 0.0), {"centroid": "bisector"}, "centroid mode"),
        ((1.0, 0.0), {"centroid": "discrete", "n_points": 1}, ">= 2"),
    ],
)
def test_evaluate_rejects_bad_arguments(rate, args, kwargs, match):
    with pytest.raises(ControllerError, match=match):
        rate.evaluate(*args, **kwargs)


def test_fis_rejects_inconsistent_rules(rate):
    with pytest.raises(ControllerError, match="clauses"):
        MamdaniFis("x", rate.inputs, rate.output, (Rule((1,), 1),))
    with pytest.raises(ControllerError, match="term index 9"):
        MamdaniFis("x", rate.inputs, rate.output, (Rule((9, 1), 1),))
    with pytest.raises(ControllerError, match="output term index 8"):
        MamdaniFis("x", rate.inputs, rate.output, (Rule((1, 1), 8),))
