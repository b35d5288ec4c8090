"""tests/printed.py: a documented figure may sit one unit of its last digit off, no more."""

import pytest
from printed import assert_printed_in, one_unit

DOC = """Some text.

identified  0.2617  6.4907e-04  97.54 / 97.85  P3D
eq. 9       0.2530  7.2000e-04  -9.60, -4.51 +- 11.15j
"""


def test_one_unit_of_the_last_digit():
    assert [one_unit(f) for f in ("6.4907e-04", "+3.5", "-9.22", "1.00e+02")] == pytest.approx(
        [1e-8, 0.1, 0.01, 1.0]
    )
    with pytest.raises(ValueError, match="not a decimal figure: '12'"):
        one_unit("12")


@pytest.mark.parametrize(
    "computed",
    [
        "identified  0.2617  6.4907e-04  97.54 / 97.85  P3D",  # as documented
        "identified  0.2617  6.4908e-04  97.54 / 97.85  P3D",  # a rounding boundary
        "identified  0.2618  6.4906e-04  97.53 / 97.86  P3D",  # every figure one unit off
        "identified 0.2617 6.4907e-04 97.54 / 97.85 P3D",  # other widths of the spaces
        "eq. 9       0.2530  7.2000e-04  -9.61, -4.51 +- 11.14j",
    ],
)
def test_figures_one_unit_apart_match(computed):
    assert_printed_in(computed, DOC, "DOC")


@pytest.mark.parametrize(
    ("computed", "message"),
    [
        ("identified  0.2617  6.4909e-04  97.54 / 97.85  P3D", "DOC prints 6.4907e-04 where"),
        ("identified  0.2617  6.4907e-04  97.54 / 97.83  P3D", "DOC prints 97.85 where"),
        ("identified  0.2617  6.4907e-04  97.54 / 97.85  P4D", "DOC does not hold"),
        ("identified  0.262  6.4907e-04  97.54 / 97.85  P3D", "DOC does not hold"),  # digits
        ("eq. 8       0.2530  7.2000e-04  -9.60, -4.51 +- 11.15j", "DOC does not hold"),
        ("eq. 9       0.2530  7.2000e-04  -9.60, +4.51 +- 11.15j", "DOC prints -4.51 where"),
    ],
)
def test_anything_else_fails_naming_the_figure(computed, message):
    with pytest.raises(AssertionError, match=message):
        assert_printed_in(computed, DOC, "DOC")
