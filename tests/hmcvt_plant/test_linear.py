"""Tests of the analytic G1 / G and the numerical linearization against eq. 9."""

from pathlib import Path

import numpy as np
import pytest
import scipy.signal
from printed import assert_printed_in

from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_plant.linear import (
    analytic_g1,
    analytic_transfer,
    compare_with_eq9,
    eq9_comparison_table,
    linearize,
    operating_point,
    paper_printed_g1,
)

EQ9_POLES = np.roots(EQ9_DENOMINATOR)
DOC = Path(__file__).resolve().parents[2] / "docs" / "plant.md"


@pytest.mark.parametrize(("pedal", "sigma"), [(0.25, 0.3), (0.5, 0.6), (0.75, 1.0)])
def test_linearize_matches_analytic(params, pedal, sigma):
    x_op = operating_point(params, pedal, sigma)
    a, b, c, d = linearize(params, x_op, (pedal, sigma))
    num, den = scipy.signal.ss2tf(a, b, c, d)
    num_ref, den_ref = analytic_transfer(params)
    np.testing.assert_allclose(
        den[0] / den[0][-1] if den.ndim > 1 else den / den[-1], den_ref, rtol=1e-6
    )
    np.testing.assert_allclose(num[0][-1] / den[-1], num_ref[0], rtol=1e-6)


def test_operating_point_is_equilibrium(params):
    x = operating_point(params, 0.5, 0.8)
    assert x[2] == pytest.approx(0.8)
    h = params.hydraulic
    pump = h.pump_displacement * x[2] * x[0] / h.pump_gear_ratio
    from hmcvt_plant.hydraulics import leakage_conductance

    assert pump == pytest.approx(h.motor_displacement * x[4] + leakage_conductance(h) * x[3])


def test_default_params_reproduce_eq9(params):
    r = compare_with_eq9(params)
    for pole in r["poles"]:
        nearest = EQ9_POLES[np.argmin(np.abs(EQ9_POLES - pole))]
        assert abs(pole - nearest) <= 0.10 * abs(nearest)
    assert abs(r["dc_gain"] / EQ9_GAIN - 1.0) <= 0.10


@pytest.mark.parametrize("doc", [DOC, DOC.parents[1] / "README.md"], ids=lambda p: p.name)
def test_eq9_comparison_table_in_docs_is_generated(params, doc):
    table = eq9_comparison_table(params)
    assert "| DC gain [1] |" in table
    assert_printed_in(table, doc.read_text(), doc.name)


def test_analytic_g1_has_stiffness_term_the_paper_misses(params):
    c = analytic_g1(params)[3]
    h = params.hydraulic
    assert c == pytest.approx((1 - h.motor_torque_loss) * h.motor_displacement**2, rel=0.02)
    _, _, _, c_printed = paper_printed_g1(params)
    assert c_printed < 0.01 * c


def test_full_linearization_is_stable(params):
    x_op = operating_point(params, 0.5, 1.0)
    a, *_ = linearize(params, x_op, (0.5, 1.0), hold_engine_speed=False)
    assert a.shape == (5, 5)
    assert np.all(np.linalg.eigvals(a).real < 0.0)


def test_laminar_leakage_is_total_leakage_without_bleed(params):
    from hmcvt_plant.hydraulics import laminar_leakage_conductance, leakage_conductance

    h = params.hydraulic
    lam = h.leakage_coefficient * (h.pump_displacement + h.motor_displacement) / h.viscosity
    assert laminar_leakage_conductance(h) == lam
    assert leakage_conductance(h) == lam + h.bleed_coefficient
