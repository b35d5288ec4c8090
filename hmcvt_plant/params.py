"""Validated, frozen parameter sets of the HM0 start-up plant and their flat FMU names."""

from dataclasses import dataclass, field
from typing import Any

from hmcvt_plant import units
from hmcvt_plant.errors import ParameterError
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN
from hmcvt_ports import Validated, flat_fields, flatten, param, unflatten

__all__ = [
    "C1ClutchParams",
    "ClutchParams",
    "DrivelineParams",
    "EngineParams",
    "GovernorParams",
    "HydraulicParams",
    "IdentifiedParams",
    "InitialParams",
    "NumericsParams",
    "PlanetaryParams",
    "PlantParams",
    "VehicleParams",
    "default_params",
    "field_metadata",
    "params_from_flat",
    "params_to_flat",
]


def _pos(default: float, unit: str, description: str) -> Any:
    """Return a parameter field that must be strictly positive."""
    return param(default, unit, description, 0.0, exclusive_min=True)


class _Group(Validated):
    """A group of plant parameters (hmcvt_ports.Validated); refusals raise ParameterError."""

    _error = ParameterError


def _order(obj: _Group, lower: str, upper: str, *, strict: bool = True) -> None:
    """Raise ParameterError unless field ``lower`` is below field ``upper``."""
    lo, hi, group = getattr(obj, lower), getattr(obj, upper), obj._group
    if not (lo < hi if strict else lo <= hi):
        raise ParameterError(f"{group}_{lower} must be below {group}_{upper} ({hi!r}), got {lo!r}")


@dataclass(frozen=True)
class EngineParams(_Group):
    """Diesel engine: full-load torque curve, inertia, torque lag, accessories.

    The full-load curve is piecewise linear through (idle, idle_torque),
    (peak_speed_low, peak_torque), (peak_speed_high, peak_torque) and
    (rated_speed, rated_torque), held flat outside; see docs/plant.md.
    ``bench_mode`` 1 holds the crankshaft at its initial governed speed, as a
    dynamometer would (docs/identify.md, bench conditions).
    """

    _group = "engine"
    inertia: float = _pos(1.6, "kg.m2", "engine, flywheel and pump-drive inertia")
    torque_lag: float = _pos(0.15, "s", "first-order lag of delivered torque")
    accessory_torque: float = param(15.0, "N.m", "constant accessory load torque", 0.0)
    stall_speed: float = _pos(units.rpm_to_rad_s(450.0), "rad/s", "speed below which it stalls")
    idle_speed: float = _pos(units.rpm_to_rad_s(800.0), "rad/s", "low idle speed")
    high_idle_speed: float = _pos(units.rpm_to_rad_s(2480.0), "rad/s", "high idle speed")
    idle_torque: float = _pos(420.0, "N.m", "full-load torque at low idle speed")
    peak_torque: float = _pos(452.0, "N.m", "peak full-load torque")
    peak_speed_low: float = _pos(units.rpm_to_rad_s(1300.0), "rad/s", "peak torque band start")
    peak_speed_high: float = _pos(units.rpm_to_rad_s(1400.0), "rad/s", "peak torque band end")
    rated_torque: float = _pos(365.0, "N.m", "full-load torque at rated speed")
    rated_speed: float = _pos(units.rpm_to_rad_s(2300.0), "rad/s", "rated speed")
    bench_mode: int = param(
        0, "1", "0: free on its governor, 1: speed held by a bench", 0, 1, kind=int
    )

    def _check(self) -> None:
        _order(self, "stall_speed", "idle_speed")
        _order(self, "idle_speed", "peak_speed_low")
        _order(self, "peak_speed_low", "peak_speed_high", strict=False)
        _order(self, "peak_speed_high", "rated_speed")
        _order(self, "idle_speed", "high_idle_speed")


@dataclass(frozen=True)
class GovernorParams(_Group):
    """All-speed governor: n_t = idle + pedal * (high idle - idle), linear droop."""

    _group = "governor"
    droop: float = param(
        0.105, "1", "speed droop at full governor torque / target", 0.0, 1.0, exclusive_min=True
    )


@dataclass(frozen=True)
class HydraulicParams(_Group):
    """Hydrostatic unit (pump, motor, loop, valves, displacement actuator)."""

    _group = "hydraulic"
    pump_displacement: float = _pos(units.cc_rev_to_m3_rad(75.0), "m3/rad", "max pump disp. q_pmax")
    motor_displacement: float = _pos(units.cc_rev_to_m3_rad(75.0), "m3/rad", "motor disp. q_m")
    pump_gear_ratio: float = _pos(1.0, "1", "engine to pump speed ratio i4")
    bulk_modulus: float = _pos(1.0e9, "Pa", "effective bulk modulus beta_e")
    volume: float = _pos(1.41e-3, "m3", "oil volume under compression V0")
    leakage_coefficient: float = param(5.0e-9, "1", "laminar leakage coefficient Cs", 0.0)
    viscosity: float = _pos(0.03, "Pa.s", "oil dynamic viscosity mu")
    bleed_coefficient: float = param(6.6e-12, "m3/(s.Pa)", "loop damping bleed conductance", 0.0)
    motor_torque_loss: float = param(0.03, "1", "motor torque-loss coefficient C_f", 0.0, 1.0)
    motor_damping: float = param(0.05, "N.m.s/rad", "motor viscous damping f_m", 0.0)
    motor_inertia: float = param(0.025, "kg.m2", "motor rotor inertia J_m", 0.0)
    pump_efficiency: float = param(
        0.97, "1", "pump mechanical efficiency", 0.0, 1.0, exclusive_min=True
    )
    relief_pressure: float = _pos(42.0e6, "Pa", "relief valve setting (limit of |dp|)")
    charge_pressure: float = param(2.5e6, "Pa", "charge pressure (low-side line)", 0.0)
    actuator_time_constant: float = _pos(0.1041, "s", "displacement actuator lag T (G2)")


@dataclass(frozen=True)
class DrivelineParams(_Group):
    """Gear chain i = i5*i6*i11*i13 (motor to output shaft), final drive, wheels."""

    _group = "driveline"
    gear_ratio: float = _pos(3.75, "1", "motor to output shaft ratio i = i5*i6*i11*i13")
    final_drive_ratio: float = _pos(20.0, "1", "output shaft to wheel ratio")
    efficiency: float = param(
        0.92, "1", "output shaft to wheel efficiency", 0.0, 1.0, exclusive_min=True
    )
    output_inertia: float = param(0.2, "kg.m2", "rotating inertia at the output shaft", 0.0)


@dataclass(frozen=True)
class PlanetaryParams(_Group):
    """Planetary train and gears of the HM1 power path (docs/plant.md section 11).

    Engine -> ``ring_gear_ratio`` -> ring; motor -> reversing ``sun_gear_ratio`` -> sun;
    carrier -> clutch c1 -> ``carrier_gear_ratio`` -> output shaft; Willis
    w_sun + k w_ring = (1 + k) w_carrier. The defaults make the shift at sigma = 1
    synchronous for the leak-free hydrostatic unit and put the HM1 end (sigma = -1) at
    3 times the HM0 end speed ratio.
    """

    _group = "planetary"
    ring_sun_ratio: float = param(2.0, "1", "planetary ring/sun tooth ratio k (Willis)", 1.2, 6.0)
    ring_gear_ratio: float = _pos(1.0, "1", "engine to ring gear speed ratio i_r")
    sun_gear_ratio: float = _pos(1.0, "1", "motor to sun speed ratio i_s (reversing)")
    carrier_gear_ratio: float = _pos(1.25, "1", "carrier (c1) to output shaft speed ratio i_1")


@dataclass(frozen=True)
class ClutchParams(_Group):
    """Wet multi-plate clutch c0 (motor side of gear i): geometry, friction, fill.

    T_cap = mu(slip) max(0, p A - F_spring) n_faces r_mean at the clutch shaft;
    mu = mu_k + (mu_s - mu_k) exp(-|slip| / w_mu); the piston pressure follows the
    command through a dead time and a first-order fill lag (docs/plant.md section 11).
    """

    _group = "c0"
    piston_area: float = _pos(4.5e-3, "m2", "apply piston area A")
    spring_force: float = param(900.0, "N", "return spring force F_spring (kiss point)", 0.0)
    friction_faces: int = param(8, "1", "number of friction faces n", 1, 40, kind=int)
    mean_radius: float = _pos(0.10, "m", "mean friction radius r_mean")
    static_friction: float = param(0.13, "1", "static friction coefficient mu_s", 0.0, 1.0)
    kinetic_friction: float = param(0.10, "1", "kinetic friction coefficient mu_k", 0.0, 1.0)
    friction_decay_speed: float = _pos(2.0, "rad/s", "slip speed of the mu_s to mu_k decay")
    fill_time_constant: float = _pos(0.08, "s", "first-order pressure (fill) lag")
    dead_time: float = param(0.05, "s", "dead time from command to pressure", 0.0, 1.0)

    def _check(self) -> None:
        _order(self, "kinetic_friction", "static_friction", strict=False)


@dataclass(frozen=True)
class C1ClutchParams(ClutchParams):
    """Wet multi-plate clutch c1 (carrier side of gear i_1): a larger clutch."""

    _group = "c1"
    piston_area: float = _pos(7.5e-3, "m2", "apply piston area A")
    spring_force: float = param(1500.0, "N", "return spring force F_spring (kiss point)", 0.0)
    friction_faces: int = param(10, "1", "number of friction faces n", 1, 40, kind=int)
    mean_radius: float = _pos(0.12, "m", "mean friction radius r_mean")


@dataclass(frozen=True)
class VehicleParams(_Group):
    """Tractor mass, wheel radius and the start-up load."""

    _group = "vehicle"
    mass: float = _pos(6000.0, "kg", "tractor mass")
    wheel_radius: float = _pos(0.80, "m", "rolling radius")
    rolling_resistance: float = param(0.08, "1", "rolling resistance coefficient", 0.0, 1.0)
    drawbar_force: float = param(26500.0, "N", "drawbar pull resisting motion", 0.0)
    bench_torque: float = param(0.0, "N.m", "bench load torque at the output shaft", 0.0)
    gravity: float = _pos(9.81, "m/s2", "gravitational acceleration")
    draft_rise_force: float = param(
        0.0, "N", "draft an implement adds to drawbar_force as it enters the soil (0 = none)", 0.0
    )
    draft_rise_start: float = param(
        0.0, "m", "travelled distance at which the implement starts to enter the soil", 0.0
    )
    draft_rise_distance: float = _pos(
        5.0, "m", "travelled distance over which the added draft rises linearly to its full value"
    )


@dataclass(frozen=True)
class InitialParams(_Group):
    """Initial condition: pedal whose no-load governed speed starts the engine."""

    _group = "initial"
    pedal: float = param(
        0.6,
        "1",
        "pedal whose no-load governed engine speed starts the run (= the pedal input's start)",
        0.0,
        1.0,
    )


@dataclass(frozen=True)
class NumericsParams(_Group):
    """Fixed-step integrator settings."""

    _group = "numerics"
    max_step: float = param(5.0e-3, "s", "largest internal RK4 sub-step", 1.0e-6, 0.05)
    max_communication_step: float = param(
        600.0, "s", "largest step accepted (bounds the time one step takes)", 1.0e-3, 1.0e6
    )


@dataclass(frozen=True)
class IdentifiedParams(_Group):
    """Identified model G(s) = gain / (a3 s^3 + a2 s^2 + a1 s + 1) of ``plant_model`` 1.

    From sigma_cmd to the speed ratio; the defaults are paper eq. 9. The denominator must
    be stable: every coefficient positive and, by the Hurwitz criterion for a cubic with
    constant term 1, a2 a1 > a3 (docs/plant.md section 7). ``hmcvt identify --out DIR``
    writes these values for a user's identified model.
    """

    _group = "identified"
    gain: float = param(EQ9_GAIN, "1", "identified model: DC gain K (speed ratio per sigma_cmd)")
    a3: float = _pos(EQ9_DENOMINATOR[0], "s3", "identified model: denominator coefficient of s^3")
    a2: float = _pos(EQ9_DENOMINATOR[1], "s2", "identified model: denominator coefficient of s^2")
    a1: float = _pos(EQ9_DENOMINATOR[2], "s", "identified model: denominator coefficient of s")

    def _check(self) -> None:
        if not self.a2 * self.a1 > self.a3:
            raise ParameterError(
                "identified model a3 s^3 + a2 s^2 + a1 s + 1 is unstable: the Hurwitz "
                "criterion needs identified_a2 * identified_a1 > identified_a3, got "
                f"identified_a2 = {self.a2!r} s^2, identified_a1 = {self.a1!r} s "
                f"(product {self.a2 * self.a1!r} s^3), identified_a3 = {self.a3!r} s^3"
            )


@dataclass(frozen=True)
class PlantParams(_Group):
    """All parameter groups of the plant (SI units)."""

    engine: EngineParams = field(default_factory=EngineParams)
    governor: GovernorParams = field(default_factory=GovernorParams)
    hydraulic: HydraulicParams = field(default_factory=HydraulicParams)
    driveline: DrivelineParams = field(default_factory=DrivelineParams)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    planetary: PlanetaryParams = field(default_factory=PlanetaryParams)
    c0: ClutchParams = field(default_factory=ClutchParams)
    c1: C1ClutchParams = field(default_factory=C1ClutchParams)
    initial: InitialParams = field(default_factory=InitialParams)
    numerics: NumericsParams = field(default_factory=NumericsParams)
    identified: IdentifiedParams = field(default_factory=IdentifiedParams)


def default_params() -> PlantParams:
    """Return the default (calibrated) parameter set.

    Values and their sources: docs/plant.md section 8.

    Returns
    -------
    PlantParams
    """
    return PlantParams()


def params_to_flat(p: PlantParams) -> dict[str, float]:
    """Return the flat FMU parameters of a parameter set.

    Parameters
    ----------
    p : PlantParams

    Returns
    -------
    dict of str to float
        ``{"<group>_<field>": value}`` in SI units (e.g. ``engine_inertia``).
    """
    return flatten(p)


def params_from_flat(flat: dict[str, float]) -> PlantParams:
    """Build a PlantParams from flat FMU parameter names.

    Missing names keep their defaults.

    Parameters
    ----------
    flat : dict of str to float
        ``{"<group>_<field>": value}`` in SI units.

    Returns
    -------
    PlantParams

    Raises
    ------
    ParameterError
        For an unknown name or a value outside its range.
    """
    return unflatten(PlantParams, flat, "plant")


def field_metadata() -> dict[str, dict[str, Any]]:
    """Return the metadata of every flat parameter name.

    Returns
    -------
    dict of str to dict
        ``{flat name: {"unit", "description", "kind", optional "min", "max",
        "exclusive_min"}}`` (:func:`hmcvt_ports.param`).
    """
    return {name: dict(f.metadata) for name, f, _, _ in flat_fields(default_params())}
