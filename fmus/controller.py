"""FMU adapter (FMI 2.0 and 3.0) for fuzzy_ctrl.StartController."""

from collections.abc import Mapping
from typing import Any

from fmus._core import DefaultExperiment, HmcvtModel
from fuzzy_ctrl import (
    ControllerParams,
    StartController,
    default_controller_params,
    params_from_flat,
)

__all__ = ["FuzzyStartController"]


class FuzzyStartController(HmcvtModel):
    """Fuzzy HM0 start controller: chooses the rate of sigma_cmd."""

    description = "Fuzzy start controller of the HMCVT (driving intention, engine-speed deviation)"
    experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.011)
    ports = StartController.ports

    def default_params(self) -> ControllerParams:
        """Return the default controller parameters."""
        return default_controller_params()

    def unflatten(self, flat: Mapping[str, Any]) -> ControllerParams:
        """Return validated ControllerParams."""
        return params_from_flat(dict(flat))

    def create(self, params: ControllerParams, extra: Mapping[str, Any]) -> StartController:
        """Return a controller in its initial state."""
        return StartController(params)
