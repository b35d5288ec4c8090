"""FMI 2.0 co-simulation adapter for hmcvt_plant.Plant."""

from collections.abc import Mapping
from typing import Any

from pythonfmu.default_experiment import DefaultExperiment

from fmus._base import HmcvtSlave, Port
from hmcvt_plant import MODELS, Plant, PlantParams, default_params, params_from_flat, params_to_flat
from hmcvt_plant.model import INPUT_UNITS, OUTPUT_UNITS

__all__ = ["HmcvtPlant"]

_MEANING = {
    "pedal": "Accelerator pedal opening",
    "sigma_cmd": "Commanded pump displacement ratio",
    "engine_speed": "Engine crankshaft speed",
    "engine_speed_target": "Governed engine target speed for the pedal",
    "output_speed": "Transmission output shaft speed",
    "motor_speed": "Hydraulic motor shaft speed",
    "speed_ratio": "Speed ratio output/engine",
    "sigma": "Pump displacement ratio (after the actuator lag)",
    "pressure_difference": "High minus low loop pressure",
    "pump_flow": "Pump geometric flow",
    "motor_flow": "Motor geometric flow",
    "leakage_flow": "Laminar leakage flow",
    "engine_torque": "Engine torque",
    "pump_torque": "Pump shaft torque",
    "vehicle_speed": "Tractor forward speed",
    "vehicle_acceleration": "Tractor acceleration",
    "vehicle_jerk": "Tractor jerk",
    "hm0_end_speed_ratio": "Speed ratio reached at sigma = 1 (end of HM0)",
}
_START = {"pedal": 0.6, "sigma_cmd": 0.5}


class HmcvtPlant(HmcvtSlave):
    """The HM0 (pure-hydraulic start) plant, physical or identified."""

    description = "HMCVT HM0 start-up plant (physical model or identified paper eq. 9)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.02)
    input_ports = tuple(
        Port(n, u, _MEANING[n], start=_START[n], min=0.0, max=1.0) for n, u in INPUT_UNITS.items()
    )
    output_ports = tuple(Port(n, u, _MEANING[n]) for n, u in OUTPUT_UNITS.items())
    extra_parameters = (
        Port(
            "plant_model", "1", "Model: 0 physical, 1 identified eq. 9", int, 0, 0, len(MODELS) - 1
        ),
    )

    def default_params(self) -> PlantParams:
        """Return the calibrated plant parameters."""
        return default_params()

    def flatten(self, params: PlantParams) -> dict[str, Any]:
        """Return the flat FMU parameters ``<group>_<field>``."""
        return params_to_flat(params)

    def unflatten(self, flat: Mapping[str, Any]) -> PlantParams:
        """Return validated PlantParams."""
        return params_from_flat(dict(flat))

    def create(self, params: PlantParams, extra: Mapping[str, Any]) -> Plant:
        """Return a plant of the model selected by ``plant_model``."""
        return Plant(params, model=MODELS[extra["plant_model"]])
