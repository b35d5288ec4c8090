"""FMU adapter (FMI 2.0 and 3.0) for hmcvt_plant.driver.PedalProfile."""

from collections.abc import Mapping
from typing import Any

from fmus._core import DefaultExperiment, HmcvtModel
from hmcvt_plant.driver import (
    PedalParams,
    PedalProfile,
    default_pedal_params,
    pedal_params_from_flat,
)

__all__ = ["PedalSource"]


class PedalSource(HmcvtModel):
    """The driver: accelerator pedal opening as a step, ramp, table or tip-in."""

    description = "Driver accelerator pedal profile (step, ramp, piecewise linear, tip-in)"
    experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
    ports = PedalProfile.ports

    def default_params(self) -> PedalParams:
        """Return the default ramp profile."""
        return default_pedal_params()

    def unflatten(self, flat: Mapping[str, Any]) -> PedalParams:
        """Return validated PedalParams."""
        return pedal_params_from_flat(flat)

    def create(self, params: PedalParams, extra: Mapping[str, Any]) -> PedalProfile:
        """Return a profile that starts at the experiment start time."""
        return PedalProfile(params, start_time_s=self.start_time)
