"""Shared fixtures and helpers for the hmcvt_plant tests."""

import numpy as np
import pytest

from hmcvt_plant import Plant, PlantParams, default_params, engine
from hmcvt_plant.plant_ports import CLUTCH_START


@pytest.fixture
def params() -> PlantParams:
    """The default parameter set."""
    return default_params()


def _simulate(
    p: PlantParams, pedal_of_t, sigma_of_t, t_end_s: float, h_s: float, model: str = "physical"
) -> dict[str, np.ndarray]:
    """Run the plant with inputs held over each step; return outputs per step end.

    ``sigma_of_t`` is a function of time, or a ``fuzzy_ctrl.StartController`` that closes the
    loop (stepped before the plant with the plant's outputs from t, as in the study). The
    extra key ``time`` holds the step end times and, for the physical model,
    ``relief_flow``, ``motion_mode`` and ``bench_engine_torque`` from
    ``Plant.diagnostics()``.
    """
    plant = Plant(p, model=model)
    controller = sigma_of_t if hasattr(sigma_of_t, "step") else None
    n = round(t_end_s / h_s)
    rows = []
    for k in range(n):
        t = k * h_s
        if controller is None:
            sigma_cmd = sigma_of_t(t)
        else:  # the study's order: the controller sees the plant outputs from t
            out = plant.outputs()
            inputs = {n: out[n] for n in ("engine_speed", "engine_speed_target", "speed_ratio")}
            controller.step(t, h_s, {"pedal": pedal_of_t(t), **inputs})
            sigma_cmd = controller.outputs()["sigma_cmd"]
        plant.step(t, h_s, {"pedal": pedal_of_t(t), "sigma_cmd": sigma_cmd, **CLUTCH_START})
        row = dict(plant.outputs())
        row["time"] = t + h_s
        if model == "physical":
            row["relief_flow"] = plant.diagnostics()["relief_flow"]
            row["motion_mode"] = plant.diagnostics()["motion_mode"]
            row["bench_engine_torque"] = plant.diagnostics()["bench_engine_torque"]
        rows.append(row)
    return {key: np.array([r[key] for r in rows]) for key in rows[0]}


@pytest.fixture
def simulate():
    """The plant runner ``simulate(p, pedal_of_t, sigma_of_t, t_end_s, h_s, model)``."""
    return _simulate


def _energy_terms(p: PlantParams, r: dict[str, np.ndarray]) -> tuple[float, dict]:
    """Return the work supplied to the plant and where it went, from a ``simulate`` run [J].

    Supplied: the engine's delivered torque plus a bench's holding torque, times engine
    speed. Terms: the engine's kinetic energy, accessories, pump and motor losses,
    leakage, relief, compression, driveline losses, the load's work and the kinetic energy
    of the vehicle and the transmission. The run starts at rest, the engine at the no-load
    speed of ``p.initial.pedal``.
    """
    e, h, d, v = p.engine, p.hydraulic, p.driveline, p.vehicle
    w0 = engine.no_load_speed(p.initial.pedal, e, p.governor)

    def series(key, initial=0.0):
        return np.r_[initial, r[key]]

    t = series("time")
    w_e, t_e = series("engine_speed", w0), series("engine_torque", e.accessory_torque)
    dp, w_m, w_o = series("pressure_difference"), series("motor_speed"), series("output_speed")
    speed, accel = series("vehicle_speed"), series("vehicle_acceleration")
    force = v.rolling_resistance * v.mass * v.gravity + series("drawbar_pull", v.drawbar_force)
    trap = np.trapezoid
    supplied = trap((t_e + series("bench_engine_torque")) * w_e, t)
    terms = {
        "engine kinetic": 0.5 * e.inertia * (w_e[-1] ** 2 - w_e[0] ** 2),
        "accessories": trap(e.accessory_torque * w_e, t),
        "pump mechanical": trap(series("pump_torque") * w_e / h.pump_gear_ratio
                                - dp * series("pump_flow"), t),
        "leakage": trap(dp * series("leakage_flow"), t),
        "relief": trap(dp * series("relief_flow"), t),
        "compression": 0.5 * h.volume / h.bulk_modulus * dp[-1] ** 2,
        "motor": trap((h.motor_torque_loss * h.motor_displacement * np.abs(dp)
                       + h.motor_damping * w_m) * w_m, t),
        "driveline": trap((1.0 / d.efficiency - 1.0) * (force + v.mass * accel) * speed, t),
        "load": trap(force * speed + v.bench_torque * w_o, t),
        "vehicle kinetic": 0.5 * v.mass * speed[-1] ** 2 + 0.5 * d.output_inertia * w_o[-1] ** 2
        + 0.5 * h.motor_inertia * w_m[-1] ** 2,
    }  # fmt: skip
    return supplied, terms


@pytest.fixture
def energy_terms():
    """The energy bookkeeping ``energy_terms(p, r) -> (supplied, terms)`` [J]."""
    return _energy_terms
