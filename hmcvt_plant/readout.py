"""The physical model's outputs and diagnostics, read from its state and mode."""

from typing import Any

from hmcvt_plant import driveline, engine, hydraulics, planetary
from hmcvt_plant.params import PlantParams
from hmcvt_plant.plant_ports import METRIC_OUTPUTS, PORTS
from hmcvt_plant.run_metrics import RunMetrics
from hmcvt_plant.transmission import (
    DISTANCE,
    ENERGY_NAMES,
    LOCKED,
    Mode,
    TransmissionConstants,
    evaluate,
    is_hm0,
    slips,
    vehicle_motion,
)

__all__ = [
    "clutch_outputs_hm0",
    "diagnostics",
    "metric_outputs",
    "outputs",
    "transmission_range",
]


def transmission_range(mode: Mode, c0_pressure_pa: float, k: TransmissionConstants) -> int:
    """Return 1 (HM1) with c1 locked and c0 without capacity, else 0 (HM0)."""
    return int(mode.c1 == LOCKED and c0_pressure_pa <= k.kiss0)


def outputs(
    x: tuple[float, ...],
    u: tuple[float, ...],
    mode: Mode,
    metrics: RunMetrics,
    k: TransmissionConstants,
) -> dict[str, Any]:
    """Return the outputs of :data:`hmcvt_plant.model.PORTS` (SI).

    In HM0 the formulas are those of the HM0 plant (bit for bit); elsewhere the speeds,
    acceleration and jerk are those of the output shaft in the present mode.

    Parameters
    ----------
    x : tuple of float
        State (:data:`hmcvt_plant.transmission.STATE_NAMES`).
    u : tuple of 4 float
        (pedal, sigma_cmd, effective (delayed) c0 and c1 commands [Pa]).
    mode : Mode
    metrics : RunMetrics
    k : TransmissionConstants
    """
    c, p = k.base, k.base.p
    e, h, d = p.engine, p.hydraulic, p.driveline
    w_e, t_e, sig, dp, w_m, w_o = x[:6]
    sol = evaluate(0.0, x, u, k, mode)
    speed, accel, jerk_v = vehicle_motion(x, u, k, mode, sol)
    end_ratio = max(0.0, (hydraulics.pump_flow(1.0, w_e, h) - c.leakage * dp)) / (
        h.motor_displacement * d.gear_ratio * w_e
    )
    s0, s1 = slips(x, k)
    out = {
        "engine_speed": w_e,
        "engine_speed_target": engine.target_speed(u[0], e),
        "output_speed": w_o,
        "motor_speed": w_m,
        "speed_ratio": w_o / w_e,
        "sigma": sig,
        "pressure_difference": dp,
        "pump_flow": hydraulics.pump_flow(sig, w_e, h),
        "motor_flow": h.motor_displacement * w_m,
        "leakage_flow": c.leakage * dp,
        "engine_torque": t_e,
        "pump_torque": hydraulics.pump_torque(sig, dp, h),
        "vehicle_speed": speed,
        "vehicle_acceleration": accel,
        "vehicle_jerk": jerk_v,
        "drawbar_pull": p.vehicle.drawbar_force
        + p.vehicle.draft_rise_force * driveline.draft_share(x[DISTANCE], p.vehicle),
        "hm0_end_speed_ratio": end_ratio,
        "c0_pressure": x[6],
        "c1_pressure": x[7],
        "c0_slip_speed": 0.0 if mode.c0 == LOCKED else s0,
        "c1_slip_speed": 0.0 if mode.c1 == LOCKED else s1,
        "c0_torque": sol.c0_torque,
        "c1_torque": sol.c1_torque,
        "output_torque": sol.c0_torque + sol.c1_torque,
        "c0_locked": mode.c0 == LOCKED,
        "c1_locked": mode.c1 == LOCKED,
        "transmission_range": transmission_range(mode, x[6], k),
        "slip_energy_c0": x[8 + ENERGY_NAMES.index("slip_energy_c0")],
        "slip_energy_c1": x[8 + ENERGY_NAMES.index("slip_energy_c1")],
        **metric_outputs(metrics),
    }
    return {name: out[name] for name in PORTS.output_names}


def diagnostics(
    x: tuple[float, ...], u: tuple[float, ...], mode: Mode, k: TransmissionConstants
) -> dict[str, float]:
    """Return the internal quantities of ``PhysicalPlant.diagnostics`` (SI)."""
    c, p = k.base, k.base.p
    h = p.hydraulic
    w_e, _t_e, sig, dp, w_m, w_o = x[:6]
    sol = evaluate(0.0, x, u, k, mode)
    q_net = hydraulics.pump_flow(sig, w_e, h) - h.motor_displacement * w_m - c.leakage * dp
    relief = q_net - hydraulics.relief_limited_rate(dp, q_net, h)
    p_a, p_b = hydraulics.line_pressures(dp, h)
    w_t = engine.target_speed(u[0], p.engine)
    if mode.vehicle == 0 and is_hm0(mode, x, u, k):
        load = (1.0 - h.motor_torque_loss) * h.motor_displacement * dp
    elif mode.vehicle == 0:
        load = sol.holding / p.driveline.gear_ratio
    else:
        load = k.motor_load(x) * mode.vehicle
    j_e, j_m, j_o = k.inertias
    out = {
        "relief_flow": relief,
        "line_pressure_a": p_a,
        "line_pressure_b": p_b,
        "load_torque": load,
        "governor_torque": engine.governor_torque(w_e, w_t, p.engine, p.governor),
        "motion_mode": float(mode.vehicle),
        "bench_engine_torque": sol.bench,
        "kinetic_energy": 0.5 * (j_e * w_e**2 + j_m * w_m**2 + j_o * w_o**2),
        "compression_energy": 0.5 * c.capacitance * dp**2,
    }
    out.update({name: x[8 + i] for i, name in enumerate(ENERGY_NAMES)})
    return out


def clutch_outputs_hm0(
    engine_speed_rad_s: float, output_speed_rad_s: float, u: tuple[float, ...], p: PlantParams
) -> dict[str, Any]:
    """Return the clutch and shift outputs of a model without clutches (always HM0).

    c0 locked, c1 open; the pressures read their commands (no fill is modelled), the
    torques 0 (no torques are modelled), c1's slip the kinematic one of the planetary
    train with c0 locked.
    """
    w_m = output_speed_rad_s * p.driveline.gear_ratio
    s1 = planetary.c1_input_speed(engine_speed_rad_s, w_m, p.planetary) - output_speed_rad_s
    return {
        "c0_pressure": u[2],
        "c1_pressure": u[3],
        "c0_slip_speed": 0.0,
        "c1_slip_speed": s1,
        "c0_torque": 0.0,
        "c1_torque": 0.0,
        "output_torque": 0.0,
        "c0_locked": True,
        "c1_locked": False,
        "transmission_range": 0,
        "slip_energy_c0": 0.0,
        "slip_energy_c1": 0.0,
    }


def metric_outputs(metrics: RunMetrics) -> dict[str, float]:
    """Return the outputs that report the running metrics (:data:`METRIC_OUTPUTS`, SI)."""
    return {name: getattr(metrics, name) for name in METRIC_OUTPUTS}
