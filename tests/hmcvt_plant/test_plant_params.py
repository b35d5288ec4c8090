"""Tests of hmcvt_plant.params and hmcvt_plant.units (basename unique across tests/)."""

import dataclasses
import math
import re
from pathlib import Path

import pytest

from hmcvt_plant import (
    EngineParams,
    HydraulicParams,
    InitialParams,
    ParameterError,
    PlantError,
    PlantParams,
    default_params,
    field_metadata,
    params_from_flat,
    params_to_flat,
    units,
)

FMI_UNITS = {
    "1", "s", "s2", "s3", "rad", "rad/s", "rad/s2", "Pa", "Pa.s", "m3", "m3/rad", "m3/s",
    "m3/(s.Pa)", "N.m", "N.m.s/rad", "kg.m2", "kg", "m", "m2", "m/s", "m/s2", "m/s3", "N", "W", "J",
    "1/s",
}  # fmt: skip


def test_params_flat_round_trip(params):
    flat = params_to_flat(params)
    assert flat["engine_inertia"] == 1.6
    assert params_from_flat(flat) == params
    meta = field_metadata()
    assert all(type(v) is meta[k]["kind"] for k, v in flat.items())


def test_params_metadata_complete_and_fmi_units():
    meta = field_metadata()
    assert set(meta) == set(params_to_flat(default_params()))
    for name, m in meta.items():
        assert m["unit"] in FMI_UNITS, name
        assert m["description"], name


def test_params_from_flat_partial_and_unknown():
    p = params_from_flat({"vehicle_mass": 7000.0})
    assert p.vehicle.mass == 7000.0 and p.engine == default_params().engine
    with pytest.raises(ParameterError, match=r"plant parameters: unknown \['vehicle_masss'\]"):
        params_from_flat({"vehicle_masss": 1.0})


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (
            lambda: EngineParams(inertia=-1.0),
            r"engine_inertia must be within \(0, inf\) \[kg.m2\], got -1.0",
        ),
        (lambda: EngineParams(inertia=math.nan), r"engine_inertia .* got nan"),
        (lambda: InitialParams(pedal=1.5), r"initial_pedal must be within \[0, 1\] \[1\], got 1.5"),
        (lambda: HydraulicParams(pump_efficiency=0.0), r"hydraulic_pump_efficiency .* \(0, 1\]"),
        (lambda: HydraulicParams(volume=math.inf), r"hydraulic_volume .* got inf"),
        (lambda: EngineParams(inertia="big"), r"engine_inertia must be a real number"),
        (lambda: EngineParams(idle_speed=200.0), r"engine_idle_speed must be below"),
    ],
)
def test_params_bad_value_names_value_and_range(factory, match):
    with pytest.raises(ParameterError, match=match):
        factory()


def test_params_errors_are_value_errors():
    assert issubclass(ParameterError, PlantError)
    assert issubclass(PlantError, ValueError)
    with pytest.raises(ParameterError, match=r"PlantParams\.engine must be an instance of"):
        PlantParams(engine=HydraulicParams())


def test_params_frozen(params):
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.engine.inertia = 2.0


def test_units_known_values():
    assert units.rpm_to_rad_s(60.0) == pytest.approx(2.0 * math.pi)
    assert units.rad_s_to_rpm(units.rpm_to_rad_s(1234.5)) == pytest.approx(1234.5)
    assert units.pa_to_mpa(units.mpa_to_pa(42.0)) == pytest.approx(42.0)
    assert units.bar_to_pa(1.0) == 1.0e5 and units.pa_to_bar(2.5e6) == pytest.approx(25.0)
    assert units.cc_rev_to_m3_rad(2.0e6 * math.pi) == pytest.approx(1.0)
    assert units.m3_rad_to_cc_rev(units.cc_rev_to_m3_rad(75.0)) == pytest.approx(75.0)
    assert units.kmh_to_m_s(36.0) == pytest.approx(10.0)
    assert units.m_s_to_kmh(10.0) == pytest.approx(36.0)


def test_params_every_default_is_documented_in_readme(params):
    """README's parameter table or docs/plant.md's assumptions name every FMU parameter.

    Rows may join ``a / b`` names; the shift's parameters (issue 19) are listed as
    assumptions in docs/plant.md section 11.6.
    """
    root = Path(__file__).resolve().parents[2]
    readme = (root / "README.md").read_text()
    section = readme.split("### Parameters and their sources")[1].split("\n## ")[0]
    plant = (root / "docs" / "plant.md").read_text()
    section += plant.split("### 11.6 Assumptions")[1].split("\n## ")[0]
    documented = set()
    for cell in re.findall(r"^\| ([a-z_0-9 /]+) \|", section, re.MULTILINE):
        first, *rest = (name.strip() for name in cell.split("/"))
        group = first.split("_")[0]
        documented |= {first} | {f"{group}_{name}" for name in rest}
    assert set(params_to_flat(params)) <= documented


def test_engine_params_peak_band_may_be_one_speed():
    w = EngineParams().peak_speed_low
    assert EngineParams(peak_speed_high=w).peak_speed_high == w
    with pytest.raises(
        ParameterError, match=r"engine_peak_speed_low must be below engine_peak_speed_high"
    ):
        EngineParams(peak_speed_high=w - 1.0)


def test_engine_bench_mode_is_a_validated_integer_parameter(params):
    flat = params_to_flat(params)
    assert flat["engine_bench_mode"] == 0 and type(flat["engine_bench_mode"]) is int
    assert field_metadata()["engine_bench_mode"]["kind"] is int
    assert EngineParams(bench_mode=1.0).bench_mode == 1
    assert type(params_from_flat({"engine_bench_mode": 1}).engine.bench_mode) is int
    with pytest.raises(
        ParameterError, match=r"engine_bench_mode must be an integer \[1\], got 0\.5"
    ):
        EngineParams(bench_mode=0.5)
    with pytest.raises(
        ParameterError, match=r"engine_bench_mode must be within \[0, 1\] \[1\], got 2"
    ):
        EngineParams(bench_mode=2)
    with pytest.raises(ParameterError, match="engine_bench_mode must be a real number"):
        EngineParams(bench_mode=True)
