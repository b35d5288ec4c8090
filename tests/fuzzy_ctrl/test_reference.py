"""fuzzy_ctrl.reference: the target speed n_t on the governor's droop line."""

import math

import numpy as np
import pytest

from fuzzy_ctrl import ControllerError, ParameterError, ReferenceParams, load_fraction
from fuzzy_ctrl import reference_speed as n_t
from hmcvt_plant.engine import full_load_torque, governor_torque
from hmcvt_plant.params import EngineParams, GovernorParams

N_SET = 1640.0 * math.pi / 30.0  # 50 % pedal set point [rad/s]


def test_reference_load_fraction_is_linear_in_intention_and_clamped():
    p = ReferenceParams(load_fraction_min=0.4, load_fraction_max=0.7)
    assert load_fraction(0.0, p) == 0.4
    assert load_fraction(8.0, p) == pytest.approx(0.7)
    assert load_fraction(4.0, p) == pytest.approx(0.55)
    assert load_fraction(-3.0, p) == 0.4 and load_fraction(11.0, p) == pytest.approx(0.7)


def test_reference_speed_is_where_the_droop_governor_gives_that_torque_share():
    """Independent truth: the plant's governor at n_t delivers f(I) of its full-load torque."""
    p = ReferenceParams()
    e, g = EngineParams(), GovernorParams(droop=p.droop)
    for intention in (0.0, 1.0, 4.0, 7.0, 8.0):
        speed = n_t(N_SET, intention, p)
        share = governor_torque(speed, N_SET, e, g) / full_load_torque(speed, e)
        assert share == pytest.approx(load_fraction(intention, p), rel=1e-12)


def test_reference_speed_falls_with_intention_within_the_droop_band():
    p = ReferenceParams()
    speeds = [n_t(N_SET, i, p) for i in np.linspace(0.0, 8.0, 33)]
    assert np.all(np.diff(speeds) < 0.0)
    assert (1.0 - p.droop) * N_SET < min(speeds) and max(speeds) < N_SET


@pytest.mark.parametrize(
    ("set_point", "intention", "match"),
    [
        (0.0, 4.0, r"set point must be finite and > 0 rad/s, got 0.0"),
        (math.inf, 4.0, "set point must be finite"),
        (N_SET, math.nan, r"intention must be finite, within \[0, 8\], got nan"),
    ],
)
def test_reference_speed_rejects_bad_inputs(set_point, intention, match):
    with pytest.raises(ControllerError, match=match):
        n_t(set_point, intention, ReferenceParams())


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"load_fraction_min": 0.8}, "reference_load_fraction_min must be <= reference_load"),
        ({"droop": 0.0}, r"reference_droop must be within \[0.01, 0.5\] \[1\], got 0.0"),
        ({"load_fraction_max": 1.5}, r"reference_load_fraction_max must be within \[0, 1\]"),
    ],
)
def test_reference_params_reject_bad_values(changes, match):
    with pytest.raises(ParameterError, match=match):
        ReferenceParams(**changes)
