"""The plant's running metrics: extrema and located instants, whatever the communication step."""

import dataclasses
import math
import re

import numpy as np
import pytest
from test_plant_shift import PERIOD, run, scripted

from hmcvt_plant import Plant, PlantError, default_params, events
from hmcvt_plant.plant_ports import CLUTCH_START, METRIC_OUTPUTS

METRICS = METRIC_OUTPUTS
STEPS = (0.005, 0.01, 0.02, 0.03, 0.06)


def _params(**numerics):
    p = default_params()
    p = dataclasses.replace(p, initial=dataclasses.replace(p.initial, pedal=0.5))
    return dataclasses.replace(p, numerics=dataclasses.replace(p.numerics, **numerics))


def _recorded(plant, h_s, t1=12.0):
    """Step through the scripted shift; return the outputs after every step."""
    rows = [plant.outputs()]
    for k in range(round(t1 / h_s)):
        plant.step(k * h_s, h_s, scripted(k * h_s))
        rows.append(plant.outputs())
    return {name: np.array([r[name] for r in rows]) for name in rows[0]}


@pytest.fixture(scope="module")
def at_5ms():
    plant = Plant(_params())
    return plant, _recorded(plant, 0.005)


def test_metrics_are_ports_and_start_from_the_initial_state():
    fresh = Plant(_params()).outputs()
    assert set(METRICS) <= set(fresh)
    assert fresh["start_min_engine_speed"] == fresh["engine_speed"]
    assert fresh["start_min_engine_speed_time"] == 0.0
    assert fresh["breakaway_time"] == fresh["c1_command_time"] == -1.0


def test_start_extrema_cover_every_recorded_sample_of_the_start(at_5ms):
    """At 5 ms the samples are the sub-step ends, plus both sides of each located event."""
    plant, r = at_5ms
    out = plant.outputs()
    t = 0.005 * np.arange(r["engine_speed"].size)
    start = t <= out["c1_command_time"]
    assert out["c1_command_time"] == pytest.approx(9.0, abs=1e-12)  # the script's c1 fill
    assert out["c1_command_engine_speed"] == r["engine_speed"][start][-1]
    assert out["start_min_engine_speed"] == r["engine_speed"][start].min()
    lowest = t[start][np.argmin(r["engine_speed"][start])]
    assert out["start_min_engine_speed_time"] == pytest.approx(lowest, abs=1e-12)
    peak = np.abs(r["vehicle_jerk"][start]).max()
    assert peak <= out["start_peak_jerk"] <= peak * 1.5  # event sides may add a sample
    assert out["peak_pressure_difference"] >= np.abs(r["pressure_difference"]).max()
    assert r["engine_speed"][~start].min() < out["start_min_engine_speed"]  # the shift's dip


def test_breakaway_instant_is_located_inside_the_step(at_5ms):
    plant, r = at_5ms
    t_b = plant.outputs()["breakaway_time"]
    moving = np.flatnonzero(r["vehicle_speed"] > 0.0)[0]
    assert 0.005 * (moving - 1) <= t_b <= 0.005 * moving
    finer = Plant(_params(max_step=0.0005))
    _recorded(finer, 0.005, t1=t_b + 0.1)
    assert finer.outputs()["breakaway_time"] == pytest.approx(t_b, abs=1e-6)  # RK4 at 10x finer


@pytest.mark.parametrize("model", ["physical", "identified"])
def test_every_metric_is_the_same_at_every_step_that_divides_the_period(model):
    outs = []
    for h_s in STEPS:
        assert math.isclose(PERIOD / h_s, round(PERIOD / h_s))
        plant = Plant(_params(), model=model)
        run(plant, 0.0, 12.0, h_s)
        outs.append(plant.outputs())
    for out, h_s in zip(outs[1:], STEPS[1:], strict=True):
        for name in METRICS:
            assert out[name] == pytest.approx(outs[0][name], rel=1e-9, abs=1e-9), (h_s, name)


def _stall_time(h_s: float, **numerics) -> tuple[float, float]:
    """Run a start that stalls; return (the located stall instant, the failed step's start)."""
    p = _params(**numerics)
    p = dataclasses.replace(p, vehicle=dataclasses.replace(p.vehicle, drawbar_force=45000.0))
    plant = Plant(p)
    for k in range(round(60.0 / h_s)):
        held = math.floor(k * h_s / PERIOD + 1e-9) * PERIOD  # sigma_cmd held over a period
        u = {"pedal": 0.25, "sigma_cmd": min(1.0, held / 5.0)}
        try:
            plant.step(k * h_s, h_s, {**u, **CLUTCH_START})
        except PlantError as err:
            found = re.search(r"engine stalled at t = (\S+) s", str(err))
            return float(found.group(1)), k * h_s
    raise AssertionError("no stall")


def test_stall_instant_is_located_and_the_same_at_every_step():
    t_5, start = _stall_time(0.005)
    assert start < t_5 <= start + 0.005
    for h_s in STEPS[1:]:
        t_h, start = _stall_time(h_s)
        assert t_h == pytest.approx(t_5, rel=1e-9) and start < t_h <= start + h_s
    assert _stall_time(0.005, max_step=0.0005)[0] == pytest.approx(t_5, abs=1e-5)


def test_locate_returns_an_exact_root_it_lands_on():
    """A linear event function: the first secant lands on the root (it used to return 1)."""
    f0, f1 = -0.012650703453843448, 0.0047993314887193606
    theta = events.locate(lambda th: f0 + (f1 - f0) * th, f0, f1)
    assert theta == pytest.approx(-f0 / (f1 - f0), rel=1e-12)
    assert events.locate(lambda th: th - 0.25, -0.25, 0.75) == 0.25
