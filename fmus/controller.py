"""FMI 2.0 co-simulation adapter for fuzzy_ctrl.StartController."""

import math
from collections.abc import Mapping
from typing import Any

from pythonfmu.default_experiment import DefaultExperiment

from fmus._base import HmcvtSlave, Port
from fuzzy_ctrl import (
    ControllerParams,
    StartController,
    default_controller_params,
    params_from_flat,
    params_to_flat,
)

__all__ = ["FuzzyStartController"]

_N_TARGET = 1800.0 * math.pi / 30.0  # 1800 r/min [rad/s], a start value only


class FuzzyStartController(HmcvtSlave):
    """Fuzzy HM0 start controller: chooses the rate of sigma_cmd."""

    description = "Fuzzy start controller of the HMCVT (driving intention, engine-speed deviation)"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.011)
    input_ports = (
        Port("pedal", "1", "Accelerator pedal opening", start=0.5, min=0.0, max=1.0),
        Port("engine_speed", "rad/s", "Engine crankshaft speed", start=_N_TARGET, min=0.0),
        Port("engine_speed_target", "rad/s", "Engine target speed", start=_N_TARGET, min=0.0),
        Port("speed_ratio", "1", "Speed ratio output/engine", start=0.0),
    )
    output_ports = (
        Port("sigma_cmd", "1", "Commanded pump displacement ratio", discrete=True),
        Port("sigma_rate", "1/s", "Rate of sigma_cmd over the last period", discrete=True),
        Port("intention", "1", "Driving intention I on the universe 0..8", discrete=True),
        Port("speed_deviation", "1", "Quantized engine-speed deviation E, -5..5", discrete=True),
        Port("start_complete", "1", "HM0 start finished", bool),
        Port("c0_release", "1", "Release clutch c0", bool),
        Port("c1_engage", "1", "Engage clutch c1", bool),
        Port("protection_active", "1", "Stall protection holds or backs off sigma", bool),
    )

    def default_params(self) -> ControllerParams:
        """Return the default controller parameters."""
        return default_controller_params()

    def flatten(self, params: ControllerParams) -> dict[str, Any]:
        """Return the flat FMU parameters ``<group>_<field>``."""
        return params_to_flat(params)

    def unflatten(self, flat: Mapping[str, Any]) -> ControllerParams:
        """Return validated ControllerParams."""
        return params_from_flat(dict(flat))

    def create(self, params: ControllerParams, extra: Mapping[str, Any]) -> StartController:
        """Return a controller in its initial state."""
        return StartController(params)
