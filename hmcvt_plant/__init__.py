"""HM0 (pure-hydraulic start) plant of a tractor HMCVT: numpy + stdlib only, SI inside."""

from hmcvt_plant import units
from hmcvt_plant.errors import ParameterError, PlantError
from hmcvt_plant.model import MODELS, IdentifiedPlant, PhysicalPlant, Plant, PlantModel
from hmcvt_plant.params import (
    DrivelineParams,
    EngineParams,
    GovernorParams,
    HydraulicParams,
    InitialParams,
    NumericsParams,
    PlantParams,
    VehicleParams,
    default_params,
    field_metadata,
    params_from_flat,
    params_to_flat,
)

__all__ = [
    "MODELS",
    "DrivelineParams",
    "EngineParams",
    "GovernorParams",
    "HydraulicParams",
    "IdentifiedPlant",
    "InitialParams",
    "NumericsParams",
    "ParameterError",
    "PhysicalPlant",
    "Plant",
    "PlantError",
    "PlantModel",
    "PlantParams",
    "VehicleParams",
    "default_params",
    "field_metadata",
    "params_from_flat",
    "params_to_flat",
    "units",
]
