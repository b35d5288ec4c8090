"""Calibration of the default plant against the paper's engine speed drops (section 4.2)."""

import numpy as np
import pytest

from hmcvt_plant import engine, units

PAPER_DROPS_RPM = {0.25: 115.0, 0.50: 163.0, 0.75: 240.0}


@pytest.mark.parametrize("pedal", sorted(PAPER_DROPS_RPM))
def test_open_loop_ramp_engine_drop_matches_paper(params, simulate, pedal):
    """sigma_cmd ramped 0 -> 1 over 5.3 / pedal s: drop within 15 %, no stall."""
    ramp_s = 5.3 / pedal
    r = simulate(params, lambda t: pedal, lambda t: min(1.0, t / ramp_s), ramp_s + 3.0, 0.01)
    w_no_load = engine.no_load_speed(pedal, params.engine, params.governor)
    drop_rpm = units.rad_s_to_rpm(w_no_load - r["engine_speed"].min())
    assert drop_rpm == pytest.approx(PAPER_DROPS_RPM[pedal], rel=0.15)
    assert r["engine_speed"].min() > 1.5 * params.engine.stall_speed
    target_rpm = units.rad_s_to_rpm(r["engine_speed_target"][-1])
    assert target_rpm == pytest.approx(800.0 + pedal * 1680.0)
    assert np.all(r["pressure_difference"] <= params.hydraulic.relief_pressure)
