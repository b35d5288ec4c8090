"""fuzzy_ctrl.firing: which Table 1 rules fired."""

import itertools

import numpy as np
import pytest

from fuzzy_ctrl import ControllerError, firing_strengths, rules_fired


def _tri(x, peak, half_width):
    return max(0.0, 1.0 - abs(x - peak) / half_width)


def _rules_by_hand(points, threshold=0.2):
    """Independent truth: evenly spaced triangles, row-major rule numbers."""
    fired = set()
    for i, e in points:
        i, e = min(max(i, 0.0), 8.0), min(max(e, -5.0), 5.0)
        for r, c in itertools.product(range(5), range(7)):
            strength = min(_tri(i, 2.0 * r, 2.0), _tri(e, -5.0 + 5.0 * c / 3.0, 5.0 / 3.0))
            if strength >= threshold:
                fired.add(7 * r + c + 1)
    return tuple(sorted(fired))


@pytest.mark.parametrize(
    ("i", "e", "rules"),
    [
        (4.0, 0.0, (18,)),  # row M, column M: one rule at strength 1
        (0.0, -5.0, (1,)),  # row VS, column VS
        (8.0, 5.0, (35,)),  # row VB, column VB
        (1.0, 0.0, (4, 11)),  # VS and S at 0.5, column M
        (12.0, 9.0, (35,)),  # clamped to the universes like the FIS
    ],
)
def test_rules_fired_at_single_points(i, e, rules):
    assert rules_fired([i], [e]) == rules


def test_rules_fired_matches_hand_computation_on_a_trajectory():
    rng = np.random.default_rng(9)
    i, e = rng.uniform(-1.0, 9.0, 300), rng.uniform(-6.0, 6.0, 300)
    assert rules_fired(i, e) == _rules_by_hand(zip(i, e, strict=True))
    assert rules_fired(i, e, 0.7) == _rules_by_hand(zip(i, e, strict=True), 0.7)


def test_rules_fired_threshold_is_inclusive():
    # E = -1/3 is LS at exactly 0.2 (LS peaks at -5/3, half width 5/3)
    assert rules_fired([4.0], [-1.0 / 3.0]) == (17, 18)
    assert rules_fired([4.0], [-0.34]) == (17, 18)
    assert rules_fired([4.0], [-0.33]) == (18,)


def test_firing_strengths_shape_and_row_major_order():
    s = firing_strengths([2.0, 6.0], [-5.0, 5.0])
    assert s.shape == (35, 2)
    assert s[7, 0] == 1.0 and s[27, 1] == 1.0 and s.sum() == 2.0  # rules 8 and 28


def test_rules_fired_of_no_samples_is_empty():
    assert rules_fired([], []) == ()


@pytest.mark.parametrize(
    ("i", "e", "threshold", "match"),
    [
        ([1.0, 2.0], [0.0], 0.2, "1-D of equal length"),
        ([[1.0]], [[0.0]], 0.2, "1-D of equal length"),
        ([np.nan], [0.0], 0.2, "must be finite"),
        ([1.0], [0.0], 0.0, r"firing threshold must be within \(0, 1\], got 0.0"),
        ([1.0], [0.0], 1.5, "firing threshold must be within"),
    ],
)
def test_rules_fired_rejects_bad_input(i, e, threshold, match):
    with pytest.raises(ControllerError, match=match):
        rules_fired(i, e, threshold)
