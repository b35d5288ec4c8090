"""FMU adapter (FMI 2.0 and 3.0) for hmcvt_plant.Plant."""

from collections.abc import Mapping
from typing import Any

from fmus._core import DefaultExperiment, HmcvtModel
from hmcvt_plant import MODELS, Plant, PlantParams, default_params, params_from_flat
from hmcvt_plant.model import MODEL_PARAMETER

__all__ = ["HmcvtPlant"]


class HmcvtPlant(HmcvtModel):
    """The HM0 (pure-hydraulic start) plant, physical or identified."""

    description = "HMCVT HM0 start-up plant (physical model or identified third-order model)"
    experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.02)
    ports = Plant.ports
    extra_parameters = (MODEL_PARAMETER,)

    def default_params(self) -> PlantParams:
        """Return the calibrated plant parameters."""
        return default_params()

    def unflatten(self, flat: Mapping[str, Any]) -> PlantParams:
        """Return validated PlantParams."""
        return params_from_flat(dict(flat))

    def create(self, params: PlantParams, extra: Mapping[str, Any]) -> Plant:
        """Return a plant of the model selected by ``plant_model``."""
        return Plant(params, model=MODELS[extra[MODEL_PARAMETER.name]])
