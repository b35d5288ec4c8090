"""Controller parameters: frozen dataclasses and flat FMU names."""

import dataclasses
import math
from dataclasses import dataclass, field
from enum import IntEnum

from fuzzy_ctrl.errors import ParameterError

__all__ = [
    "ControlParams",
    "ControlStrategy",
    "ControllerParams",
    "IntentionParams",
    "LookupMode",
    "PiParams",
    "ProtectionParams",
    "RampParams",
    "ReferenceParams",
    "ReleaseParams",
    "ShiftParams",
    "default_controller_params",
    "params_from_flat",
    "params_to_flat",
]


class _Coded(IntEnum):
    """An FMI Integer parameter with named codes."""

    @classmethod
    def parse(cls, value: "_Coded | int | str", name: str) -> "_Coded":
        """Return the member for an int code or a case-insensitive name.

        Parameters
        ----------
        value : member, int or str
            The integer code or the member name (any case).
        name : str
            Parameter name for the error message.

        Returns
        -------
        member of the enum

        Raises
        ------
        ParameterError
            For any other value (the allowed ones are named).
        """
        if isinstance(value, str):
            try:
                return cls[value.strip().upper()]
            except KeyError:
                pass
        elif isinstance(value, int | float) and float(value).is_integer():
            try:
                return cls(int(value))
            except ValueError:
                pass
        allowed = ", ".join(f"{m.value} = {m.name.lower()}" for m in cls)
        raise ParameterError(f"{name} must be one of {allowed}; got {value!r}")


class LookupMode(_Coded):
    """How a FIS is read on line: its query table or full inference."""

    NEAREST = 0  #: query table at the nearest grid point (the paper's way)
    BILINEAR = 1  #: query table, bilinear interpolation
    INFERENCE = 2  #: full Mamdani inference with the exact centroid


class ControlStrategy(_Coded):
    """Which law sets the rate of sigma_cmd (docs/controller.md, strategies)."""

    FUZZY = 0  #: paper Table 1: rate U(I, E)
    RAMP = 1  #: open-loop ramp, rate calibrated against the pedal opening
    PI = 2  #: the ramp's rate plus a PI correction on the engine-speed deviation


def _coded(cls: type[_Coded], description: str) -> dict:
    """Return the field metadata of an integer-coded parameter."""
    return {
        "unit": "1",
        "description": description,
        "min": min(m.value for m in cls),
        "max": max(m.value for m in cls),
        "enum": tuple(m.name.lower() for m in cls),
    }


def _p(default, unit: str, description: str, lo: float | None = None, hi: float | None = None):
    meta = {"unit": unit, "description": description}
    if lo is not None:
        meta["min"] = lo
    if hi is not None:
        meta["max"] = hi
    return field(default=default, metadata=meta)


def _check_ranges(obj, group: str) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if "enum" in f.metadata:
            object.__setattr__(obj, f.name, type(f.default).parse(value, f"{group}_{f.name}"))
            continue
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ParameterError(f"{group}_{f.name} must be a number, got {value!r}")
        lo, hi = f.metadata.get("min", -math.inf), f.metadata.get("max", math.inf)
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ParameterError(
                f"{group}_{f.name} must be within [{lo:g}, {hi:g}] {f.metadata['unit']}, "
                f"got {value!r}"
            )
        object.__setattr__(obj, f.name, float(value))


@dataclass(frozen=True)
class ControlParams:
    """Sampling, strategy and the scaling of the displacement-ratio-rate FIS."""

    sample_period: float = _p(0.06, "s", "Control period T; the rate is per period", 0.001, 10.0)
    strategy: ControlStrategy = field(
        default=ControlStrategy.FUZZY,
        metadata=_coded(
            ControlStrategy, "Rate law: 0 = fuzzy Table 1, 1 = open-loop ramp, 2 = ramp + PI"
        ),
    )
    lookup_mode: LookupMode = field(
        default=LookupMode.BILINEAR,
        metadata=_coded(
            LookupMode, "Rate lookup: 0 = table nearest, 1 = table bilinear, 2 = inference"
        ),
    )
    quantization_factor: float = _p(
        10.0, "1", "Deviation universe units per droop band of speed deviation", 0.001, 1e6
    )
    scale_factor: float = _p(
        0.001, "1", "Displacement-ratio change per period per output-universe unit", 0.0, 1.0
    )
    max_step: float = _p(
        600.0, "s", "Largest step accepted (bounds the samples one step runs)", 0.001, 1e6
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "control")


@dataclass(frozen=True)
class IntentionParams:
    """Driving-intention identification: pedal-rate filter and lookup."""

    pedal_filter_time_constant: float = _p(
        0.1, "s", "First-order low-pass time constant of the pedal before the rate", 0.0, 10.0
    )
    lookup_mode: LookupMode = field(
        default=LookupMode.BILINEAR,
        metadata=_coded(
            LookupMode, "Intention lookup: 0 = table nearest, 1 = table bilinear, 2 = inference"
        ),
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "intention")


@dataclass(frozen=True)
class ReferenceParams:
    """The controller's target speed n_t on the governor's droop line.

    n_t = n_set (1 - droop f(I)), f(I) = f_min + (f_max - f_min) I / 8: the speed at
    which the governor, at its set point n_set, delivers the fraction f(I) of the
    full-load torque (docs/controller.md, target speed).
    """

    droop: float = _p(
        0.105, "1", "Governor droop: (set point - full-torque speed) / set point", 0.01, 0.5
    )
    load_fraction_min: float = _p(
        0.4, "1", "Governor torque fraction f at which n_t lies, at intention I = 0", 0.0, 1.0
    )
    load_fraction_max: float = _p(
        0.7, "1", "Governor torque fraction f at which n_t lies, at intention I = 8", 0.0, 1.0
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "reference")
        if self.load_fraction_min > self.load_fraction_max:
            raise ParameterError(
                "reference_load_fraction_min must be <= reference_load_fraction_max (f(I) "
                f"non-decreasing), got {self.load_fraction_min} > {self.load_fraction_max}"
            )


@dataclass(frozen=True)
class RampParams:
    """Open-loop ramp: rate of sigma_cmd against the pedal opening.

    Piecewise linear through the three study openings 25 / 50 / 75 %, extended
    linearly beyond them, clipped to the rate limits common to all strategies.
    """

    rate_pedal_25: float = _p(0.0467, "1/s", "Ramp rate of sigma_cmd at 25 % pedal", 0.0, 100.0)
    rate_pedal_50: float = _p(0.0938, "1/s", "Ramp rate of sigma_cmd at 50 % pedal", 0.0, 100.0)
    rate_pedal_75: float = _p(0.1353, "1/s", "Ramp rate of sigma_cmd at 75 % pedal", 0.0, 100.0)

    def __post_init__(self) -> None:
        _check_ranges(self, "ramp")


@dataclass(frozen=True)
class PiParams:
    """PI correction of the ramp rate on the relative engine-speed deviation.

    rate = ramp rate * (1 + K_p (dev + reset_rate * integral of dev dt)),
    dev = (n_e - n_t) / n_t.
    """

    proportional_gain: float = _p(
        2.5, "1", "Relative change of the ramp rate per unit (n_e - n_t)/n_t", 0.0, 1e3
    )
    reset_rate: float = _p(
        0.11, "1/s", "Integral action: repeats of the proportional action per second", 0.0, 1e3
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "pi")


@dataclass(frozen=True)
class ProtectionParams:
    """Stall protection outside the fuzzy table (on relative deviation)."""

    hold_deviation: float = _p(
        -0.3, "1", "Hold sigma_cmd when (n_e - n_t)/n_t falls below this", -1.0, 0.0
    )
    release_deviation: float = _p(
        -0.25, "1", "End the hold when (n_e - n_t)/n_t rises above this", -1.0, 0.0
    )
    backoff_deviation: float = _p(
        -0.4, "1", "Reduce sigma_cmd when (n_e - n_t)/n_t falls below this", -1.0, 0.0
    )
    backoff_rate: float = _p(
        0.1, "1/s", "Rate at which sigma_cmd is reduced in back-off", 0.0, 100.0
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "protection")
        if not self.backoff_deviation <= self.hold_deviation <= self.release_deviation:
            raise ParameterError(
                "protection thresholds must satisfy backoff_deviation <= hold_deviation <= "
                f"release_deviation, got {self.backoff_deviation}, {self.hold_deviation}, "
                f"{self.release_deviation}"
            )


@dataclass(frozen=True)
class ReleaseParams:
    """What happens when the driver lets the pedal go during the start."""

    pedal_threshold: float = _p(0.02, "1", "Pedal below this counts as released", 0.0, 1.0)
    sigma_rate: float = _p(
        0.5, "1/s", "Rate at which sigma_cmd returns to 0 when released", 0.0, 100.0
    )

    def __post_init__(self) -> None:
        _check_ranges(self, "release")


@dataclass(frozen=True)
class ShiftParams:
    """Start-complete detection and the HM0 -> HM1 clutch flags."""

    settle_window: float = _p(
        0.3, "s", "Window over which speed ratio and engine speed must settle", 0.0, 10.0
    )
    settle_tolerance: float = _p(
        0.02, "1", "Allowed spread of the speed ratio in the window, relative", 0.0, 1.0
    )
    engine_settle_tolerance: float = _p(
        0.005, "1", "Allowed spread of the engine speed in the window, relative", 0.0, 1.0
    )
    min_speed_ratio: float = _p(0.1, "1", "Least speed ratio for a complete start", 0.0, 10.0)
    overlap: float = _p(0.1, "s", "Delay from c1_engage to c0_release", 0.0, 10.0)

    def __post_init__(self) -> None:
        _check_ranges(self, "shift")


@dataclass(frozen=True)
class ControllerParams:
    """All parameters of :class:`~fuzzy_ctrl.controller.StartController`."""

    control: ControlParams = field(default_factory=ControlParams)
    intention: IntentionParams = field(default_factory=IntentionParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    ramp: RampParams = field(default_factory=RampParams)
    pi: PiParams = field(default_factory=PiParams)
    protection: ProtectionParams = field(default_factory=ProtectionParams)
    release: ReleaseParams = field(default_factory=ReleaseParams)
    shift: ShiftParams = field(default_factory=ShiftParams)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not isinstance(getattr(self, f.name), f.default_factory):
                raise ParameterError(
                    f"ControllerParams.{f.name} must be a {f.default_factory.__name__}, "
                    f"got {type(getattr(self, f.name)).__name__}"
                )


def default_controller_params() -> ControllerParams:
    """Return the documented default parameters (docs/controller.md)."""
    return ControllerParams()


def params_to_flat(p: ControllerParams) -> dict[str, float | int]:
    """Return the flat FMU parameters of a parameter set.

    Parameters
    ----------
    p : ControllerParams

    Returns
    -------
    dict of str to float or int
        ``{"<group>_<field>": value}`` (units in the field metadata); lookup modes
        and the strategy as their int codes.
    """
    flat: dict[str, float | int] = {}
    for g in dataclasses.fields(p):
        group = getattr(p, g.name)
        for f in dataclasses.fields(group):
            value = getattr(group, f.name)
            flat[f"{g.name}_{f.name}"] = int(value) if isinstance(value, IntEnum) else value
    return flat


def params_from_flat(flat: dict[str, float | int | str]) -> ControllerParams:
    """Build parameters from flat FMU names.

    Missing names keep their defaults.

    Parameters
    ----------
    flat : dict of str to float, int or str
        ``{"<group>_<field>": value}``; lookup modes and the strategy also by
        name.

    Returns
    -------
    ControllerParams

    Raises
    ------
    ParameterError
        For an unknown name or a value outside its range.
    """
    known = params_to_flat(ControllerParams())
    unknown = sorted(set(flat) - set(known))
    if unknown:
        raise ParameterError(f"unknown controller parameters {unknown}; known are {sorted(known)}")
    groups = {}
    for g in dataclasses.fields(ControllerParams):
        values = {
            f.name: flat[f"{g.name}_{f.name}"]
            for f in dataclasses.fields(g.default_factory)
            if f"{g.name}_{f.name}" in flat
        }
        groups[g.name] = g.default_factory(**values)
    return ControllerParams(**groups)
