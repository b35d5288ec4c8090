"""FMU adapter (FMI 2.0 and 3.0) for hmcvt_plant.driver.PedalProfile."""

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from fmus._core import DefaultExperiment, HmcvtModel
from hmcvt_plant.driver import (
    TRACE,
    PedalParams,
    PedalProfile,
    default_pedal_params,
    pedal_params_from_flat,
)
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.trace import PedalTrace, read_pedal_trace

__all__ = ["PEDAL_TRACE_FILE", "PedalSource"]

#: The recorded trace under ``resources/`` that ``profile = 4`` plays (FMI 2.0 has no arrays);
#: ``fmus.trace_copy`` writes copies that carry one.
PEDAL_TRACE_FILE = "pedal_trace.csv"


class PedalSource(HmcvtModel):
    """The driver: accelerator pedal opening as a step, ramp, table, tip-in or recorded trace."""

    description = (
        "Driver accelerator pedal profile (step, ramp, piecewise linear, tip-in, "
        f"recorded trace from resources/{PEDAL_TRACE_FILE})"
    )
    experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.01)
    ports = PedalProfile.ports
    _trace: PedalTrace | None = None  # read once, when profile 4 first needs it

    def default_params(self) -> PedalParams:
        """Return the default ramp profile."""
        return default_pedal_params()

    def unflatten(self, flat: Mapping[str, Any]) -> PedalParams:
        """Return validated PedalParams."""
        return pedal_params_from_flat(flat)

    def create(self, params: PedalParams, extra: Mapping[str, Any]) -> PedalProfile:
        """Return a profile that starts at the experiment start time."""
        trace = self._resource_trace() if params.profile == TRACE else None
        return PedalProfile(params, start_time_s=self.start_time, trace=trace)

    def _resource_trace(self) -> PedalTrace:
        """Return the trace of ``resources/pedal_trace.csv`` (ParameterError if none)."""
        if self._trace is None:
            resources = getattr(self, "resources", None)  # the FMI library's resources folder
            path = Path(resources) / PEDAL_TRACE_FILE if resources else None
            if path is None or not path.is_file():
                raise ParameterError(
                    f"profile 4 (trace) plays resources/{PEDAL_TRACE_FILE}, which this FMU "
                    "does not carry: make a copy that does with `hmcvt export-pedal-fmu "
                    "--trace FILE.csv --out FILE.fmu`, or give the study `--pedal-trace "
                    "FILE.csv` (docs/fmus.md)"
                )
            self._trace = read_pedal_trace(path, name="trace")
        return self._trace
