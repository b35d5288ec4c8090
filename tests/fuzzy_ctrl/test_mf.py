import numpy as np
import pytest

from fuzzy_ctrl import ControllerError, LinguisticVariable, MembershipFunction
from fuzzy_ctrl.mf import evenly_spaced_terms


def test_trimf_matches_matlab_corners():
    t = MembershipFunction("A", "trimf", (0.0, 2.0, 4.0))
    np.testing.assert_allclose(t([-1, 0, 1, 2, 3, 4, 5]), [0, 0, 0.5, 1, 0.5, 0, 0])


def test_trimf_shoulder_is_one_at_vertical_side():
    t = MembershipFunction("A", "trimf", (0.0, 0.0, 2.0))
    np.testing.assert_allclose(t([0.0, 1.0, 2.0]), [1.0, 0.5, 0.0])


def test_trapmf_values():
    t = MembershipFunction("A", "trapmf", (0.0, 1.0, 2.0, 4.0))
    np.testing.assert_allclose(t([-1, 0.5, 1, 1.5, 3, 4, 5]), [0, 0.5, 1, 1, 0.5, 0, 0])


def test_trapmf_shoulders():
    t = MembershipFunction("A", "trapmf", (0.0, 0.0, 1.0, 2.0))
    np.testing.assert_allclose(t([0.0, 1.5]), [1.0, 0.5])


@pytest.mark.parametrize(
    ("kind", "params", "match"),
    [
        ("gaussmf", (0, 1), "kind"),
        ("trimf", (0, 1), "needs 3"),
        ("trimf", (0, 2, 1), "non-decreasing"),
        ("trimf", (1, 1, 1), "non-zero width"),
        ("trapmf", (0, 1, np.nan, 2), "finite"),
    ],
)
def test_membership_function_rejects_bad_definition(kind, params, match):
    with pytest.raises(ControllerError, match=match):
        MembershipFunction("A", kind, params)


def test_linguistic_variable_rejects_bad_range_and_duplicates():
    t = MembershipFunction("A", "trimf", (0, 1, 2))
    with pytest.raises(ControllerError, match="low < high"):
        LinguisticVariable("x", (2.0, 1.0), (t,))
    with pytest.raises(ControllerError, match="unique"):
        LinguisticVariable("x", (0.0, 2.0), (t, t))
    with pytest.raises(ControllerError, match="no term 'B'"):
        LinguisticVariable("x", (0.0, 2.0), (t,)).term_index("B")


def test_evenly_spaced_terms_have_shoulders():
    terms = evenly_spaced_terms(("VS", "S", "M"), 0.0, 8.0)
    assert [t.params for t in terms] == [(0, 0, 4), (0, 4, 8), (4, 8, 8)]
    with pytest.raises(ControllerError, match="at least 2"):
        evenly_spaced_terms(("VS",), 0.0, 1.0)
