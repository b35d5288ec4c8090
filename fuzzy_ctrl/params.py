"""Controller parameters: frozen dataclasses and flat FMU names."""

from dataclasses import dataclass, field

from fuzzy_ctrl.errors import ParameterError
from fuzzy_ctrl.rate import (
    DEVIATION_PEAKS,
    DEVIATION_RANGE,
    INTENTION_PEAKS,
    INTENTION_RANGE,
    RATE_PEAKS,
    RATE_RANGE,
)
from hmcvt_ports import Coded, Validated, flatten, param, unflatten

__all__ = [
    "PAPER_CALIBRATION",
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
    "SetsParams",
    "ShiftParams",
    "ShiftProtection",
    "default_controller_params",
    "paper_calibration",
    "params_from_flat",
    "params_to_flat",
]


class LookupMode(Coded):
    """How a FIS is read on line: its query table or full inference."""

    NEAREST = 0  #: query table at the nearest grid point (the paper's way)
    BILINEAR = 1  #: query table, bilinear interpolation
    INFERENCE = 2  #: full Mamdani inference with the exact centroid


class ControlStrategy(Coded):
    """Which law sets the rate of sigma_cmd (docs/controller.md, strategies)."""

    FUZZY = 0  #: paper Table 1: rate U(I, E)
    RAMP = 1  #: open-loop ramp, rate calibrated against the pedal opening
    PI = 2  #: the ramp's rate plus a PI correction on the engine-speed deviation


class ShiftProtection(Coded):
    """What the stall protection does to a shift under way (docs/controller.md)."""

    HOLD = 0  #: freeze the shift while the protection holds or backs off
    ABORT = 1  #: freeze it while the protection holds; abort it at the back-off threshold


class _Group(Validated):
    """A group of controller parameters (hmcvt_ports.Validated); refusals raise ParameterError."""

    _error = ParameterError


@dataclass(frozen=True)
class ControlParams(_Group):
    """Sampling, strategy and the scaling of the displacement-ratio-rate FIS."""

    _group = "control"

    sample_period: float = param(0.06, "s", "Control period T; the rate is per period", 0.001, 10.0)
    strategy: ControlStrategy = param(
        ControlStrategy.FUZZY, "1", "Rate law: 0 = fuzzy Table 1, 1 = open-loop ramp, 2 = ramp + PI"
    )
    lookup_mode: LookupMode = param(
        LookupMode.BILINEAR,
        "1",
        "Rate lookup: 0 = table nearest, 1 = table bilinear, 2 = inference",
    )
    quantization_factor: float = param(
        10.0, "1", "Deviation universe units per droop band of speed deviation", 0.001, 1e6
    )
    scale_factor: float = param(
        0.001, "1", "Displacement-ratio change per period per output-universe unit", 0.0, 1.0
    )
    max_step: float = param(
        600.0, "s", "Largest step accepted (bounds the samples one step runs)", 0.001, 1e6
    )


@dataclass(frozen=True)
class IntentionParams(_Group):
    """Driving-intention identification: pedal-rate filter and lookup."""

    _group = "intention"

    pedal_filter_time_constant: float = param(
        0.1, "s", "First-order low-pass time constant of the pedal before the rate", 0.0, 10.0
    )
    lookup_mode: LookupMode = param(
        LookupMode.BILINEAR,
        "1",
        "Intention lookup: 0 = table nearest, 1 = table bilinear, 2 = inference",
    )
    pedal_plateau_end: float = param(
        0.0,
        "1",
        "Pedal opening where the VS set's plateau ends (and VB's begins at 1 - this)",
        0.0,
        0.5,
    )
    pedal_small_peak: float = param(
        0.31,
        "1",
        "Pedal opening where the S set peaks (and B at 1 - this)",
        0.0,
        0.5,
    )

    def _check(self) -> None:
        if not 0.0 <= self.pedal_plateau_end < self.pedal_small_peak < 0.5:
            raise ParameterError(
                "the pedal sets need 0 <= intention_pedal_plateau_end < "
                "intention_pedal_small_peak < 0.5, got "
                f"{self.pedal_plateau_end!r} and {self.pedal_small_peak!r}"
            )


@dataclass(frozen=True)
class SetsParams(_Group):
    """Peaks of the inner fuzzy sets of the rate FIS's I, E and U (docs/controller.md).

    The sets are triangles reaching 0 at their neighbours' peaks, shoulders at the range
    ends (:func:`fuzzy_ctrl.rate.rate_fis`); the I sets are also the intention system's
    output. The defaults are tuned for a start time smooth in the pedal (docs/controller.md,
    the defaults' provenance); the paper's evenly spaced sets are ``rate_fis()``'s.
    """

    _group = "sets"

    intention_peaks: tuple[float, ...] = param(
        (2.1, 3.85, 5.54),
        "1",
        "Peak of an inner set of the intention I (universe 0..8; 1 2 3 = S M B), number",
        *INTENTION_RANGE,
    )
    deviation_peaks: tuple[float, ...] = param(
        DEVIATION_PEAKS[1:-1],
        "1",
        "Peak of an inner set of the speed deviation E (universe -5..5; 1..5 = S LS M LB B), "
        "number",
        *DEVIATION_RANGE,
    )
    rate_peaks: tuple[float, ...] = param(
        (1.15, *RATE_PEAKS[2:4], 6.63, 9.28),
        "1",
        "Peak of an inner set of the rate output U (universe 0..10; 1..5 = S LS M LB B), number",
        *RATE_RANGE,
    )

    def _check(self) -> None:
        problems = [
            f"sets_{name}_1..{len(inner)} must increase strictly inside {rng[0]:g}..{rng[1]:g}, "
            f"got {', '.join(repr(v) for v in inner)}"
            for name, inner, rng in (
                ("intention_peaks", self.intention_peaks, INTENTION_RANGE),
                ("deviation_peaks", self.deviation_peaks, DEVIATION_RANGE),
                ("rate_peaks", self.rate_peaks, RATE_RANGE),
            )
            if any(b <= a for a, b in zip((rng[0], *inner), (*inner, rng[1]), strict=True))
        ]
        if problems:
            raise ParameterError("; ".join(problems))

    def peaks(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """Return all the peaks of I, E and U, the range ends included (for ``rate_fis``)."""
        return (
            (INTENTION_RANGE[0], *self.intention_peaks, INTENTION_RANGE[1]),
            (DEVIATION_RANGE[0], *self.deviation_peaks, DEVIATION_RANGE[1]),
            (RATE_RANGE[0], *self.rate_peaks, RATE_RANGE[1]),
        )


@dataclass(frozen=True)
class ReferenceParams(_Group):
    """The controller's target speed n_t on the governor's droop line.

    n_t = n_set (1 - droop f(I)), f(I) = f_min + (f_max - f_min) I / 8: the speed at
    which the governor, at its set point n_set, delivers the fraction f(I) of the
    full-load torque (docs/controller.md, target speed).
    """

    _group = "reference"

    droop: float = param(
        0.105, "1", "Governor droop: (set point - full-torque speed) / set point", 0.01, 0.5
    )
    load_fraction_min: float = param(
        0.4, "1", "Governor torque fraction f at which n_t lies, at intention I = 0", 0.0, 1.0
    )
    load_fraction_max: float = param(
        0.7, "1", "Governor torque fraction f at which n_t lies, at intention I = 8", 0.0, 1.0
    )

    def _check(self) -> None:
        if self.load_fraction_min > self.load_fraction_max:
            raise ParameterError(
                "reference_load_fraction_min must be <= reference_load_fraction_max (f(I) "
                f"non-decreasing), got {self.load_fraction_min} > {self.load_fraction_max}"
            )


@dataclass(frozen=True)
class RampParams(_Group):
    """Open-loop ramp: rate of sigma_cmd against the pedal opening.

    Piecewise linear through the three study openings 25 / 50 / 75 %, extended
    linearly beyond them, clipped to the rate limits common to all strategies.
    """

    _group = "ramp"

    rate_pedal_25: float = param(0.0516, "1/s", "Ramp rate of sigma_cmd at 25 % pedal", 0.0, 100.0)
    rate_pedal_50: float = param(0.0964, "1/s", "Ramp rate of sigma_cmd at 50 % pedal", 0.0, 100.0)
    rate_pedal_75: float = param(0.1303, "1/s", "Ramp rate of sigma_cmd at 75 % pedal", 0.0, 100.0)


@dataclass(frozen=True)
class PiParams(_Group):
    """PI correction of the ramp rate on the relative engine-speed deviation.

    rate = ramp rate * (1 + K_p (dev + reset_rate * integral of dev dt)),
    dev = (n_e - n_t) / n_t; the integral frozen while the rate saturates further and held
    within +-``integral_limit`` (anti-windup).
    """

    _group = "pi"

    proportional_gain: float = param(
        2.5, "1", "Relative change of the ramp rate per unit (n_e - n_t)/n_t", 0.0, 1e3
    )
    reset_rate: float = param(
        0.11, "1/s", "Integral action: repeats of the proportional action per second", 0.0, 1e3
    )
    integral_limit: float = param(
        100.0,
        "s",
        "Anti-windup: the integral of the deviation is held within +-this (100 s never binds)",
        0.0,
        1e3,
        exclusive_min=True,
    )


@dataclass(frozen=True)
class ProtectionParams(_Group):
    """Stall protection outside the fuzzy table (on relative deviation)."""

    _group = "protection"

    hold_deviation: float = param(
        -0.3, "1", "Hold sigma_cmd when (n_e - n_t)/n_t falls below this", -1.0, 0.0
    )
    release_deviation: float = param(
        -0.25, "1", "End the hold when (n_e - n_t)/n_t rises above this", -1.0, 0.0
    )
    backoff_deviation: float = param(
        -0.4, "1", "Reduce sigma_cmd when (n_e - n_t)/n_t falls below this", -1.0, 0.0
    )
    backoff_rate: float = param(
        0.1, "1/s", "Rate at which sigma_cmd is reduced in back-off", 0.0, 100.0
    )

    def _check(self) -> None:
        if not self.backoff_deviation <= self.hold_deviation <= self.release_deviation:
            raise ParameterError(
                "protection thresholds must satisfy backoff_deviation <= hold_deviation <= "
                f"release_deviation, got {self.backoff_deviation}, {self.hold_deviation}, "
                f"{self.release_deviation}"
            )


@dataclass(frozen=True)
class ReleaseParams(_Group):
    """What happens when the driver lets the pedal go during the start."""

    _group = "release"

    pedal_threshold: float = param(0.02, "1", "Pedal below this counts as released", 0.0, 1.0)
    sigma_rate: float = param(
        0.5, "1/s", "Rate at which sigma_cmd returns to 0 when released", 0.0, 100.0
    )


@dataclass(frozen=True)
class ShiftParams(_Group):
    """Start-complete detection and the HM0 -> HM1 clutch-to-clutch shift.

    Times are rounded up to whole control periods (:mod:`fuzzy_ctrl.shift`); pressures
    are the commands to the plant's clutch valves (docs/controller.md, the shift).
    """

    _group = "shift"

    settle_window: float = param(
        0.3, "s", "Window over which speed ratio and engine speed must settle", 0.0, 10.0
    )
    settle_tolerance: float = param(
        0.02, "1", "Allowed spread of the speed ratio in the window, relative", 0.0, 1.0
    )
    engine_settle_tolerance: float = param(
        0.005, "1", "Allowed spread of the engine speed in the window, relative", 0.0, 1.0
    )
    min_speed_ratio: float = param(0.1, "1", "Least speed ratio for a complete start", 0.0, 10.0)
    fill_time: float = param(
        0.1,
        "s",
        "c1 fill phase (fast-fill pulse, then kiss pressure): c1_engage to c0_release",
        0.0,
        10.0,
    )
    fill_pulse_time: float = param(
        0.05,
        "s",
        "Fast-fill pulse of c1 at fill_pressure, at the start of the fill phase",
        0.0,
        10.0,
    )
    overlap: float = param(
        0.3,
        "s",
        "Torque phase: c0 ramps from apply pressure to 0, c1 from kiss to torque",
        0.0,
        10.0,
    )
    inertia_ramp_time: float = param(
        0.3,
        "s",
        "Inertia phase: rise of c1 from torque to apply pressure (0: a step)",
        0.0,
        10.0,
    )
    apply_pressure: float = param(
        2.0e6,
        "Pa",
        "Full apply pressure of c0 and c1 (locks either under the start load)",
        1.0e5,
        1.0e7,
    )
    fill_pressure: float = param(1.0e6, "Pa", "c1 command during the fast-fill pulse", 0.0, 1.0e7)
    kiss_pressure: float = param(
        2.5e5, "Pa", "c1 command after the pulse: plates touching, little torque", 0.0, 1.0e7
    )
    torque_pressure: float = param(
        1.4e6, "Pa", "c1 command at the end of the torque phase (c0 at 0)", 0.0, 1.0e7
    )
    sync_slip_speed: float = param(
        1.0, "rad/s", "c1 synchronised (HM1) when abs(c1_slip_speed) is at most this", 0.0, 100.0
    )
    protection: ShiftProtection = param(
        ShiftProtection.ABORT,
        "1",
        "Stall protection in the shift: 0 = hold (freeze), 1 = hold, abort at back-off",
    )

    def _check(self) -> None:
        problems = [
            f"shift_{a} must be <= shift_{b}, got {getattr(self, a)!r} > "
            f"{getattr(self, b)!r} {unit}"
            for a, b, unit in (
                ("kiss_pressure", "fill_pressure", "Pa"),
                ("fill_pressure", "apply_pressure", "Pa"),
                ("kiss_pressure", "torque_pressure", "Pa"),
                ("torque_pressure", "apply_pressure", "Pa"),
                ("fill_pulse_time", "fill_time", "s"),
            )
            if getattr(self, a) > getattr(self, b)
        ]
        if problems:
            raise ParameterError("; ".join(problems))


@dataclass(frozen=True)
class ControllerParams(_Group):
    """All parameters of :class:`~fuzzy_ctrl.controller.StartController`."""

    control: ControlParams = field(default_factory=ControlParams)
    intention: IntentionParams = field(default_factory=IntentionParams)
    sets: SetsParams = field(default_factory=SetsParams)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    ramp: RampParams = field(default_factory=RampParams)
    pi: PiParams = field(default_factory=PiParams)
    protection: ProtectionParams = field(default_factory=ProtectionParams)
    release: ReleaseParams = field(default_factory=ReleaseParams)
    shift: ShiftParams = field(default_factory=ShiftParams)


def default_controller_params() -> ControllerParams:
    """Return the documented default parameters (docs/controller.md)."""
    return ControllerParams()


PAPER_CALIBRATION: dict[str, float] = {
    "intention_pedal_plateau_end": 0.2422,
    "intention_pedal_small_peak": 1.0 / 3.0,
    **{f"sets_intention_peaks_{k}": v for k, v in enumerate(INTENTION_PEAKS[1:-1], 1)},
    **{f"sets_rate_peaks_{k}": v for k, v in enumerate(RATE_PEAKS[1:-1], 1)},
    "ramp_rate_pedal_25": 0.0467,
    "ramp_rate_pedal_50": 0.0938,
    "ramp_rate_pedal_75": 0.1353,
}
"""The hand calibration on the paper's evenly spaced sets that preceded the tuned defaults
(flat names; docs/controller.md, the defaults' provenance): the intention corners that give
I = 1.00 / 4.00 / 7.00 at a steady 25 / 50 / 75 % pedal, and the ramp rates matched to its
start times."""


def paper_calibration() -> ControllerParams:
    """Return the defaults with :data:`PAPER_CALIBRATION`: the paper's sets, hand-calibrated."""
    return params_from_flat(PAPER_CALIBRATION)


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
    return flatten(p)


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
    return unflatten(ControllerParams, flat, "controller")
