"""Shared fixtures and helpers for the hmcvt_plant tests."""

import numpy as np
import pytest

from hmcvt_plant import Plant, PlantParams, default_params


@pytest.fixture
def params() -> PlantParams:
    """The default parameter set."""
    return default_params()


def _simulate(
    p: PlantParams, pedal_of_t, sigma_of_t, t_end_s: float, h_s: float, model: str = "physical"
) -> dict[str, np.ndarray]:
    """Run the plant with inputs held over each step; return outputs per step end.

    The extra key ``time`` holds the step end times and, for the physical model,
    ``relief_flow``, ``motion_mode`` and ``bench_engine_torque`` from
    ``Plant.diagnostics()``.
    """
    plant = Plant(p, model=model)
    n = round(t_end_s / h_s)
    rows = []
    for k in range(n):
        t = k * h_s
        plant.step(t, h_s, {"pedal": pedal_of_t(t), "sigma_cmd": sigma_of_t(t)})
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
