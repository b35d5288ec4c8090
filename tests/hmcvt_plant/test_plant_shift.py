"""Tests of the HM0 -> HM1 shift: events, energy, step independence, state, HM0 identity."""

import dataclasses
import math
import pickle

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hmcvt_plant import Plant, clutch, default_params, hydraulics, planetary
from hmcvt_plant.linear import operating_point
from hmcvt_plant.plant_ports import CLUTCH_START, PORTS
from hmcvt_plant.transmission import TransmissionConstants

#: The scripted shift's inputs change only at multiples of this [s].
PERIOD = 0.06
METRICS = (
    "slip_energy_c0",
    "slip_energy_c1",
    "peak_acceleration",
    "shift_start_time",
    "shift_end_time",
    "shift_start_output_torque",
    "shift_min_output_torque",
    "shift_start_engine_speed",
    "shift_min_engine_speed",
    "shift_peak_jerk",
    "shift_peak_acceleration_step",
)


def scripted(t_s: float, pedal: float = 0.5) -> dict[str, float]:
    """Sigma ramp to 1 by 8 s, c1 filled to 0.5 MPa from 9 s, to 2 MPa and c0 released at 9.6 s."""
    tq = round(math.floor(t_s / PERIOD + 1e-9) * PERIOD, 10)
    c1 = 0.0 if tq < 9.0 else (0.5e6 if tq < 9.6 else 2.0e6)
    c0 = 2.0e6 if tq < 9.6 else max(0.0, 2.0e6 * (1.0 - (tq - 9.6) / 0.3))
    return {
        "pedal": pedal,
        "sigma_cmd": min(1.0, tq / 8.0),
        "c0_pressure_cmd": c0,
        "c1_pressure_cmd": c1,
    }


def run(plant: Plant, t0: float, t1: float, h_s: float) -> None:
    """Step ``plant`` from t0 to t1 with the scripted inputs."""
    for k in range(round((t1 - t0) / h_s)):
        t = t0 + k * h_s
        plant.step(t, h_s, scripted(t))


@pytest.fixture(scope="module")
def shifted():
    """A plant stepped through the scripted shift at 5 ms (to 12 s)."""
    p = default_params()
    p = dataclasses.replace(p, initial=dataclasses.replace(p.initial, pedal=0.5))
    plant = Plant(p)
    run(plant, 0.0, 12.0, 0.005)
    return plant


def test_shift_ends_in_hm1_with_c1_locked_and_c0_open(shifted):
    out = shifted.outputs()
    assert out["transmission_range"] == 1 and out["c1_locked"] and not out["c0_locked"]
    assert out["c1_slip_speed"] == 0.0 and out["c0_torque"] == 0.0
    assert out["c1_torque"] == out["output_torque"] > 0.0
    assert out["pressure_difference"] < 0.0  # HM1 at sigma = 1: the motor pumps
    assert 9.0 + 0.05 < out["shift_start_time"] < out["shift_end_time"] < 10.5
    assert out["slip_energy_c1"] > 0.0 and out["slip_energy_c0"] > 0.0
    assert out["shift_min_output_torque"] < out["shift_start_output_torque"]
    speeds = planetary.c1_input_speed(
        out["engine_speed"], out["motor_speed"], shifted.params.planetary
    )
    assert speeds == pytest.approx(out["output_speed"], rel=1e-12)


def test_shift_energy_balance_closes(shifted):
    """engine (+ bench) work = kinetic + compression energy change + every loss."""
    d = shifted.diagnostics()
    fresh = Plant(shifted.params).diagnostics()
    supplied = d["engine_work"] + d["bench_work"]
    losses = sum(
        d[n]
        for n in (
            "accessory_work",
            "pump_loss_work",
            "leakage_work",
            "relief_work",
            "motor_loss_work",
            "resistance_work",
            "slip_energy_c0",
            "slip_energy_c1",
        )
    )
    stored = (d["kinetic_energy"] - fresh["kinetic_energy"]) + d["compression_energy"]
    residual = abs(supplied - losses - stored) / supplied
    assert residual < 1e-6  # the bound is 1 %; measured ~1e-8 (docs/plant.md 11.4)
    assert d["slip_energy_c1"] > 100.0


def test_shift_metrics_do_not_depend_on_the_communication_step(shifted):
    ref = {n: shifted.outputs()[n] for n in METRICS}
    for h_s in (0.01, 0.02, 0.03, 0.06):
        plant = Plant(shifted.params)
        run(plant, 0.0, 12.0, h_s)
        got = plant.outputs()
        for name in METRICS:
            assert got[name] == pytest.approx(ref[name], rel=1e-9, abs=1e-9), (h_s, name)


def test_shift_state_restores_bit_identically_mid_shift(shifted):
    a = Plant(shifted.params)
    run(a, 0.0, 9.62, 0.02)  # inside the shift: c1 slipping, commands in their dead time
    state = pickle.loads(pickle.dumps(a.get_state()))
    assert state["commands"][0][1:] or state["commands"][1][1:]  # a change under way
    b = Plant(shifted.params)
    b.set_state(state)
    run(a, 9.62, 11.0, 0.02)
    run(b, 9.62, 11.0, 0.02)
    assert a.get_state() == b.get_state() and a.outputs() == b.outputs()


def test_shift_with_start_commands_is_the_hm0_plant(params):
    """Clutch commands at their start values: no clutch event, c1 open, HM0 throughout."""
    plant = Plant(params)
    for k in range(600):
        t = 0.02 * k
        plant.step(t, 0.02, {"pedal": 0.6, "sigma_cmd": min(1.0, t / 6.0), **CLUTCH_START})
    out = plant.outputs()
    assert out["transmission_range"] == 0 and out["c0_locked"] and not out["c1_locked"]
    assert out["shift_start_time"] == out["shift_end_time"] == -1.0
    assert out["c1_torque"] == 0.0 and out["slip_energy_c0"] == out["slip_energy_c1"] == 0.0
    assert (
        out["output_torque"]
        == out["c0_torque"]
        == pytest.approx(plant.constants.output_resistance, rel=1e-3)
    )


def _held(params, sigma: float = 1.0):
    """A bench-held engine at the steady HM0 state of sigma (pedal 0.5)."""
    p = dataclasses.replace(params, engine=dataclasses.replace(params.engine, bench_mode=1))
    p = dataclasses.replace(p, initial=dataclasses.replace(p.initial, pedal=0.5))
    x_op = operating_point(p, 0.5, sigma)
    plant = Plant(p)
    state = plant.get_state()
    x = [*x_op, x_op[4] / p.driveline.gear_ratio, *state["x"][6:]]
    plant.set_state({**state, "x": x, "mode": [0, 1, 1], "u": [0.5, sigma, 2.0e6, 0.0]})
    return p, plant


def test_shift_c0_breaks_loose_at_the_analytic_instant(params):
    """Steady HM0: c0 carries T_Ro; released, it slips when its capacity falls to T_Ro."""
    p, plant = _held(params)
    k = plant.constants
    for j in range(20):
        plant.step(0.02 * j, 0.02, {"pedal": 0.5, "sigma_cmd": 1.0, **CLUTCH_START})
    t0 = 0.4
    for j in range(30):
        t = t0 + 0.02 * j
        plant.step(
            t, 0.02, {"pedal": 0.5, "sigma_cmd": 1.0, **CLUTCH_START, "c0_pressure_cmd": 0.0}
        )
    c0, i = p.c0, p.driveline.gear_ratio
    level = (k.output_resistance / (i * c0.static_friction * c0.friction_faces * c0.mean_radius)
             + c0.spring_force) / c0.piston_area  # fmt: skip
    expected = t0 + c0.dead_time + clutch.pressure_crossing(2.0e6, 0.0, level, c0)
    # steady to ~1e-7 of T_Ro (the start is an operating point): the instant to ~1e-7 tau
    assert plant.diagnostics()["c0_unlock_time"] == pytest.approx(expected, abs=1e-6)
    assert not plant.outputs()["c0_locked"]


def _reference_lock(p, x0: list[float], p1: float):
    """solve_ivp of the c0-locked, c1-slipping mode with the engine held, to c1's lock.

    States (dp, w_o, slip energy); written here from the equations of docs/plant.md 11
    (w_m = i w_o): C ddp = q_p sigma w_e / i4 - q_m i w_o - C_t dp,
    (J_out + i^2 J_m) dw_o = i (q_m dp (1 - C_f) - f_m i w_o) - T_Ro + T1 L,
    L = 1 + i / (i_s (1 + k) i_1): c1's torque on the output and, through the sun, the motor.
    """
    tc = TransmissionConstants.from_params(p)
    h, d, g, c1 = p.hydraulic, p.driveline, p.planetary, p.c1
    i, k, i_1 = d.gear_ratio, g.ring_sun_ratio, g.carrier_gear_ratio
    w_e, sig = x0[0], x0[2]
    cap = hydraulics.leakage_conductance(h)
    j_tot = tc.inertias[2] + i**2 * tc.inertias[1]
    lever = 1.0 + i / (g.sun_gear_ratio * (1.0 + k) * i_1)

    def slip(w_o):
        return (k * w_e / g.ring_gear_ratio - i * w_o / g.sun_gear_ratio) / ((1 + k) * i_1) - w_o

    def rhs(t, y):
        dp, w_o, _ = y
        s1 = slip(w_o)
        mu = c1.kinetic_friction + (c1.static_friction - c1.kinetic_friction) * math.exp(
            -abs(i_1 * s1) / c1.friction_decay_speed
        )
        t1 = i_1 * mu * (p1 * c1.piston_area - c1.spring_force) * c1.friction_faces * c1.mean_radius
        ddp = (h.pump_displacement * sig * w_e / h.pump_gear_ratio - h.motor_displacement * i * w_o
               - cap * dp) / (h.volume / h.bulk_modulus)  # fmt: skip
        drive = i * (
            h.motor_displacement * dp * (1 - h.motor_torque_loss) - h.motor_damping * i * w_o
        )
        return [ddp, (drive - tc.output_resistance + t1 * lever) / j_tot, t1 * abs(s1)]

    def locked(t, y):
        return slip(y[1])

    locked.terminal, locked.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 2.0), [x0[3], x0[5], 0.0], method="DOP853", rtol=1e-12,
                    atol=[1e-3, 1e-11, 1e-9], events=locked)  # fmt: skip
    return sol.t_events[0][0], sol.y_events[0][0]


def test_shift_c1_locks_at_the_instant_solve_ivp_finds(params):
    """Engine held at sigma = 1, c1 at a constant 0.6 MPa: it slips, then locks (tie-up)."""
    p, plant = _held(params)
    p1 = 0.6e6
    state = plant.get_state()
    x = state["x"]
    x[7] = p1
    commands = [state["commands"][0], [[p1, p1]]]
    plant.set_state({**state, "x": x, "commands": commands, "u": [0.5, 1.0, 2.0e6, p1]})
    t_lock, y_lock = _reference_lock(p, x, p1)
    inputs = {"pedal": 0.5, "sigma_cmd": 1.0, **CLUTCH_START, "c1_pressure_cmd": p1}
    for j in range(12):  # to 0.12 s, after the lock (later the tie-up breaks c1 loose again)
        plant.step(0.01 * j, 0.01, inputs)
    assert plant.outputs()["c1_locked"]
    assert plant.diagnostics()["c1_lock_time"] == pytest.approx(t_lock, abs=2e-8)
    assert plant.outputs()["slip_energy_c1"] == pytest.approx(y_lock[2], rel=1e-6)
    assert plant.outputs()["c0_locked"]  # tie-up: both locked, the engine on the bench


def test_shift_ports_declare_the_contract_names():
    names = set(PORTS.output_names)
    assert {"c0_pressure", "c1_pressure", "c0_slip_speed", "c1_slip_speed", "c0_torque",
            "c1_torque", "output_torque", "transmission_range", *METRICS} <= names  # fmt: skip
    assert PORTS.c0_pressure_cmd.start == 2.0e6 and PORTS.c1_pressure_cmd.start == 0.0
    assert PORTS.transmission_range.kind is int


def test_shift_identified_model_stays_in_hm0(params):
    plant = Plant(params, model="identified")
    run(plant, 0.0, 11.0, 0.06)
    out = plant.outputs()
    assert out["transmission_range"] == 0 and out["c0_locked"] and not out["c1_locked"]
    assert out["c1_pressure"] == 2.0e6 and out["c0_pressure"] == 0.0  # the commands
    assert out["shift_start_time"] == -1.0 and out["slip_energy_c1"] == 0.0
    assert out["c1_slip_speed"] > 0.0 and out["peak_acceleration"] > 0.0
    assert np.isfinite(list(out.values())).all()
