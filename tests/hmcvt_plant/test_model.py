"""Tests of the physical plant: API, equilibrium, numerics and physics checks."""

import dataclasses
import pickle
import subprocess
import sys

import numpy as np
import pytest
from plant_reference import reference_solve_ivp, staircase

from hmcvt_plant import (
    MODELS,
    IdentifiedPlant,
    NumericsParams,
    ParameterError,
    PhysicalPlant,
    Plant,
    PlantError,
    engine,
)
from hmcvt_plant.dynamics import derivatives
from hmcvt_plant.plant_ports import CLUTCH_START


def run_staircase(p, pedal, t_end_s, h_s, simulate):
    rec = simulate(at_pedal(p, pedal), lambda t: pedal, staircase, t_end_s, h_s)
    return np.c_[rec["engine_speed"], rec["output_speed"]], rec


def at_pedal(p, pedal):
    """Return ``p`` starting at the no-load speed of ``pedal`` (its ``initial_pedal``)."""
    return dataclasses.replace(p, initial=dataclasses.replace(p.initial, pedal=pedal))


def with_max_step(p, max_step_s):
    return dataclasses.replace(p, numerics=NumericsParams(max_step=max_step_s))


# ---------------------------------------------------------------- API and inputs
def test_plant_bad_model_string_raises(params):
    with pytest.raises(ParameterError, match="plant model must be one of"):
        Plant(params, model="fancy")


@pytest.mark.parametrize(
    ("inputs", "h", "match"),
    [
        ({"pedal": 1.3, "sigma_cmd": 0.0}, 0.01, r"pedal must be within \[0, 1\] \[1\], got 1.3"),
        ({"pedal": 0.5, "sigma_cmd": -1.1}, 0.01, r"sigma_cmd must be within \[-1, 1\]"),
        ({"pedal": 0.5, "sigma_cmd": float("nan")}, 0.01, r"sigma_cmd .* got nan"),
        ({"pedal": 0.5}, 0.01, r"plant input 'sigma_cmd' missing"),
        (
            {"pedal": 0.5, "sigma_cmd": 0.0, "c1_pressure_cmd": 0.0},
            0.01,
            r"plant input 'c0_pressure_cmd' missing",
        ),
        ({"pedal": "0.5", "sigma_cmd": 0.0}, 0.01, r"pedal must be of type float, got '0.5'"),
        ({"pedal": 0.5, "sigma_cmd": 0.0}, 0.0, r"step size h_s must be finite and > 0 s"),
    ],
)
def test_plant_bad_input_raises_plant_error(params, inputs, h, match):
    plant = Plant(params)
    if "sigma_cmd" in inputs and "c1_pressure_cmd" not in inputs:
        inputs = {**CLUTCH_START, **inputs}
    with pytest.raises(PlantError, match=match):
        plant.step(0.0, h, inputs)


def test_plant_outputs_are_the_declared_ports(params):
    for model in MODELS:
        plant = Plant(params, model=model)
        assert plant.ports is Plant.ports
        assert tuple(plant.outputs()) == Plant.ports.output_names
        plant.step(0.0, 0.1, {"pedal": 0.5, "sigma_cmd": 0.5, **CLUTCH_START})
        assert all(np.isfinite(v) for v in plant.outputs().values())


def test_plant_model_is_chosen_once_by_class(params):
    assert type(Plant(params)) is PhysicalPlant
    assert type(Plant(params, model="identified")) is IdentifiedPlant
    assert type(Plant(params, "identified")) is IdentifiedPlant
    assert [cls(params).model for cls in (PhysicalPlant, IdentifiedPlant)] == list(MODELS)
    with pytest.raises(ParameterError, match="plant model must be one of"):
        PhysicalPlant(params, model="identified")


def test_package_imports_without_scipy():
    code = (
        "import sys, hmcvt_plant, hmcvt_plant.linear; "
        "p = hmcvt_plant.Plant(hmcvt_plant.default_params(), 'identified'); "
        "p.step(0, 0.1, {'pedal': 0.5, 'sigma_cmd': 1.0, 'c0_pressure_cmd': 2e6, "
        "'c1_pressure_cmd': 0.0}); "
        "sys.exit('scipy' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


# ---------------------------------------------------------------- initial state
@pytest.mark.parametrize("pedal", [0.0, 0.25, 0.5, 0.75, 1.0])
def test_plant_starts_in_equilibrium(params, pedal):
    plant = Plant(
        dataclasses.replace(params, initial=dataclasses.replace(params.initial, pedal=pedal))
    )
    plant.step(0.0, 1.0, {"pedal": pedal, "sigma_cmd": 0.0, **CLUTCH_START})
    x = plant.get_state()["x"]
    assert x[0] == pytest.approx(
        engine.no_load_speed(pedal, params.engine, params.governor), rel=1e-14
    )
    rates = derivatives(0.0, tuple(x[:5]), (pedal, 0.0), plant.constants.base, 0)
    assert max(abs(v) for v in rates) < 1e-9
    out = plant.outputs()
    assert out["vehicle_speed"] == 0.0 and out["pressure_difference"] == 0.0
    assert out["engine_speed"] < out["engine_speed_target"]


def test_plant_outputs_before_first_step_use_initial_pedal(params):
    p = dataclasses.replace(params, initial=dataclasses.replace(params.initial, pedal=0.5))
    w0 = engine.no_load_speed(0.5, p.engine, p.governor)
    assert Plant(p).outputs()["engine_speed"] == w0


def test_plant_state_round_trip_is_bit_identical(params):
    def run(plant, t0, n):
        out = []
        for k in range(n):
            t = t0 + 0.055 * k
            plant.step(t, 0.055, {"pedal": 0.6, "sigma_cmd": min(1.0, t / 6.0), **CLUTCH_START})
            out.append(plant.outputs())
        return out

    a = Plant(params)
    run(a, 0.0, 40)
    state = pickle.loads(pickle.dumps(a.get_state()))
    tail_a = run(a, 40 * 0.055, 60)
    b = Plant(params)
    b.set_state(state)
    assert run(b, 40 * 0.055, 60) == tail_a
    with pytest.raises(PlantError, match="does not fit"):
        Plant(params, model="identified").set_state(state)


# ---------------------------------------------------------------- numerics
def test_plant_any_step_size_is_covered_by_substeps(params, simulate):
    fine, _ = run_staircase(params, 0.5, 6.0, 0.005, simulate)
    coarse, _ = run_staircase(params, 0.5, 6.0, 0.5, simulate)
    np.testing.assert_allclose(coarse, fine[99::100], rtol=1e-9)


def test_plant_matches_solve_ivp_over_30s_start(params, simulate):
    ref = reference_solve_ivp(params, 0.5, 30.0, 0.05)
    got, rec = run_staircase(params, 0.5, 30.0, 0.05, simulate)
    assert rec["vehicle_speed"][-1] > 1.0
    err = np.max(np.abs(got - ref), axis=0) / np.max(np.abs(ref), axis=0)
    assert np.all(err < 1e-4), err


def test_plant_rk4_convergence_order(params, simulate):
    ref = reference_solve_ivp(params, 0.5, 8.0, 0.05)
    errs = []
    for max_step in (0.01, 0.005, 0.0025):
        got, _ = run_staircase(with_max_step(params, max_step), 0.5, 8.0, 0.05, simulate)
        errs.append(np.max(np.abs(got - ref) / np.max(np.abs(ref), axis=0)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7), (errs, orders)


# ---------------------------------------------------------------- physics
def test_plant_energy_balance_over_a_start(params, simulate, energy_terms):
    p = at_pedal(params, 0.5)
    r = simulate(p, lambda t: 0.5, lambda t: min(1.0, t / 10.6), 13.0, 0.01)
    supplied, terms = energy_terms(p, r)
    assert terms["load"] > 0.5 * supplied
    assert abs(sum(terms.values()) - supplied) < 0.01 * supplied


def test_plant_relief_limits_dp(params, simulate):
    r = simulate(params, lambda t: 0.75, lambda t: 1.0, 4.0, 0.01)
    relief = params.hydraulic.relief_pressure
    assert r["pressure_difference"].max() <= relief
    assert r["pressure_difference"].max() == relief
    assert r["relief_flow"].max() > 0.0
    assert np.all(r["relief_flow"] >= 0.0)


def test_plant_stuck_below_breakaway_without_chattering(params, simulate):
    r = simulate(params, lambda t: 0.5, lambda t: 0.01, 20.0, 0.01)
    assert np.all(r["motor_speed"] == 0.0) and np.all(r["motion_mode"] == 0.0)
    assert np.all(r["vehicle_acceleration"] == 0.0)
    assert r["pressure_difference"][-1] > 0.5 * r["pressure_difference"].max() > 0.0


def test_plant_stops_and_never_rolls_back(params, simulate):
    r = simulate(params, lambda t: 0.5, lambda t: 0.4 if t < 4.0 else 0.0, 12.0, 0.01)
    assert r["vehicle_speed"].max() > 0.3
    assert np.all(r["motor_speed"] >= 0.0)
    modes = r["motion_mode"]
    assert np.count_nonzero(np.diff(modes)) == 2  # one breakaway, one stop
    assert modes[-1] == 0.0 and r["motor_speed"][-1] == 0.0


def test_plant_stall_raises_and_keeps_state(params):
    p = dataclasses.replace(
        params, vehicle=dataclasses.replace(params.vehicle, drawbar_force=45000.0)
    )
    plant = Plant(p)
    with pytest.raises(PlantError, match=r"engine stalled at t = .* engine_stall_speed"):
        for k in range(2000):
            before = plant.get_state()
            plant.step(
                0.01 * k,
                0.01,
                {"pedal": 0.25, "sigma_cmd": min(1.0, 0.01 * k / 5.0), **CLUTCH_START},
            )
    assert plant.get_state() == before


def test_plant_hm0_end_speed_ratio_is_reached_at_sigma_one(params, simulate):
    r = simulate(params, lambda t: 0.5, lambda t: min(1.0, t / 10.6), 16.0, 0.01)
    assert r["sigma"][-1] == pytest.approx(1.0, abs=1e-6)
    assert r["speed_ratio"][-1] == pytest.approx(r["hm0_end_speed_ratio"][-1], rel=1e-3)


def test_plant_jerk_is_derivative_of_acceleration(params, simulate):
    r = simulate(params, lambda t: 0.5, lambda t: min(1.0, t / 10.6), 8.0, 0.002)
    moving = r["motion_mode"] == 1.0
    t, a, j = r["time"][moving], r["vehicle_acceleration"][moving], r["vehicle_jerk"][moving]
    a_int = a[0] + np.r_[0.0, np.cumsum(0.5 * (j[1:] + j[:-1]) * np.diff(t))]
    np.testing.assert_allclose(a_int, a, rtol=0, atol=5e-3 * np.abs(a).max())


def test_plant_check_valves_keep_both_lines_at_charge_pressure(params):
    """Braking (sigma cut while moving) turns dp negative: the high side swaps to line B."""
    light = dataclasses.replace(params.vehicle, drawbar_force=0.0)  # coasting, no pull
    plant = Plant(dataclasses.replace(params, vehicle=light))
    p_c = params.hydraulic.charge_pressure
    seen = []
    for k in range(800):
        t = 0.01 * k
        plant.step(t, 0.01, {"pedal": 0.5, "sigma_cmd": 0.5 if t < 4.0 else 0.1, **CLUTCH_START})
        d, dp = plant.diagnostics(), plant.outputs()["pressure_difference"]
        assert min(d["line_pressure_a"], d["line_pressure_b"]) == p_c
        assert d["line_pressure_a"] - d["line_pressure_b"] == pytest.approx(dp, abs=1e-6)
        seen.append(dp)
    assert max(seen) > 1e6 and min(seen) < -1e6  # both lines were the high side
    assert plant.outputs()["motor_speed"] >= 0.0


def test_plant_bench_torque_is_the_drawbar_equivalent(params, simulate):
    v, d = params.vehicle, params.driveline
    bench = v.drawbar_force * v.wheel_radius / (d.final_drive_ratio * d.efficiency)
    on_bench = dataclasses.replace(
        params, vehicle=dataclasses.replace(v, drawbar_force=0.0, bench_torque=bench)
    )
    a = simulate(params, lambda t: 0.5, lambda t: min(1.0, t / 5.0), 8.0, 0.05)
    b = simulate(on_bench, lambda t: 0.5, lambda t: min(1.0, t / 5.0), 8.0, 0.05)
    assert a["vehicle_speed"][-1] > 1.0
    for key in ("engine_speed", "output_speed", "pressure_difference"):
        np.testing.assert_allclose(b[key], a[key], rtol=1e-9, atol=1e-9 * np.abs(a[key]).max())


# ---------------------------------------------------------------- engine held by a bench
def held(p):
    """The parameter set with the engine held at its initial governed speed."""
    return dataclasses.replace(p, engine=dataclasses.replace(p.engine, bench_mode=1))


def test_plant_bench_mode_holds_the_engine_speed(params, simulate):
    w0 = engine.no_load_speed(0.5, params.engine, params.governor)

    def pedal(t):
        return 0.5 if t < 6.0 else 0.9  # a later pedal change moves the target, not the speed

    r = simulate(held(at_pedal(params, 0.5)), pedal, lambda t: min(1.0, t / 5.0), 8.0, 0.01)
    free = simulate(at_pedal(params, 0.5), pedal, lambda t: min(1.0, t / 5.0), 8.0, 0.01)
    assert np.all(r["engine_speed"] == w0)
    assert r["engine_speed_target"][-1] > r["engine_speed_target"][0]
    assert free["engine_speed"].min() < w0 - 10.0  # free on its governor, it droops
    assert r["vehicle_speed"][-1] > 1.0
    np.testing.assert_array_equal(
        r["pump_flow"], params.hydraulic.pump_displacement * r["sigma"] * w0
    )
    # the bench carries the pump: engine + bench torque = accessories + pump torque
    total = r["engine_torque"] + r["bench_engine_torque"]
    np.testing.assert_allclose(
        total, params.engine.accessory_torque + r["pump_torque"], rtol=1e-12, atol=1e-9
    )
    assert np.all(free["bench_engine_torque"] == 0.0)


def test_plant_bench_mode_energy_and_flow_balance(params, simulate, energy_terms):
    """Engine plus bench work is what the transmission dissipates and stores (1 %)."""
    p = held(at_pedal(params, 0.5))
    h = p.hydraulic
    r = simulate(p, lambda t: 0.5, lambda t: min(1.0, t / 10.6), 13.0, 0.01)
    supplied, terms = energy_terms(p, r)
    assert terms["engine kinetic"] == 0.0  # the bench holds the speed
    assert terms["load"] > 0.5 * supplied
    assert abs(sum(terms.values()) - supplied) < 0.01 * supplied
    t = np.r_[0.0, r["time"]]
    net_flow = r["pump_flow"] - r["motor_flow"] - r["leakage_flow"] - r["relief_flow"]
    stored = np.trapezoid(np.r_[0.0, net_flow], t)
    assert stored == pytest.approx(
        h.volume / h.bulk_modulus * r["pressure_difference"][-1], rel=0.01
    )


def test_plant_bench_mode_step_follows_the_engine_held_linearisation(params):
    """A small sigma step of the held plant is the linear model with w_e held (G1 G2)."""
    from scipy import signal

    from hmcvt_plant.linear import linearize, operating_point

    p = held(params)
    x_op = operating_point(p, 0.5, 0.6)
    assert x_op[0] == engine.no_load_speed(0.5, p.engine, p.governor)
    a, b, c, d = linearize(p, x_op, (0.5, 0.6), hold_engine_speed=True)
    plant = Plant(p)
    state = plant.get_state()
    x = [*list(x_op), x_op[4] / p.driveline.gear_ratio, *state["x"][6:]]
    plant.set_state({**state, "x": x, "mode": [0, 1, 1], "u": [0.5, 0.6, 2.0e6, 0.0]})
    h_s, eps0, rows = 0.005, x_op[4] / (p.driveline.gear_ratio * x_op[0]), []
    for k in range(300):
        plant.step(k * h_s, h_s, {"pedal": 0.5, "sigma_cmd": 0.61, **CLUTCH_START})
        rows.append(plant.outputs()["speed_ratio"] - eps0)
    t = h_s * np.arange(1, 301)
    _, lin, _ = signal.lsim((a, b, c, d), np.full(301, 0.01), np.r_[0.0, t], interp=False)
    np.testing.assert_allclose(rows, lin[1:], atol=2e-4 * 0.01 * 0.27)


def _cycling_pedal(t_s: float) -> float:
    """Press to 60 % over 1 s, hold to 40 s, release over 1 s, rest; every 60 s."""
    phase = t_s % 60.0
    return 0.6 * min(1.0, phase, max(0.0, 41.0 - phase))


@pytest.mark.slow
def test_one_hour_with_the_pedal_cycling_stays_finite_physical_and_balanced(
    params, simulate, energy_terms
):
    from fuzzy_ctrl import StartController, default_controller_params

    controller = StartController(default_controller_params())
    params = at_pedal(params, _cycling_pedal(0.0))
    r = simulate(params, _cycling_pedal, controller, 3600.0, 0.01)
    assert all(np.isfinite(values).all() for values in r.values())
    e, h = params.engine, params.hydraulic
    assert e.stall_speed < r["engine_speed"].min() and r["engine_speed"].max() <= e.high_idle_speed
    assert np.abs(r["pressure_difference"]).max() <= h.relief_pressure
    assert r["vehicle_speed"].min() >= 0.0  # never rolls back
    assert 0.0 <= r["sigma"].min() and r["sigma"].max() <= 1.0
    supplied, terms = energy_terms(params, r)
    assert terms["load"] > 0.3 * supplied
    assert abs(sum(terms.values()) - supplied) < 0.01 * supplied
