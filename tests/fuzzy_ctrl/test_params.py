import dataclasses
import pickle
from pathlib import Path

import pytest

from fuzzy_ctrl import (
    ControllerParams,
    ControlParams,
    ControlStrategy,
    IntentionParams,
    LookupMode,
    ParameterError,
    ProtectionParams,
    default_controller_params,
    params_from_flat,
    params_to_flat,
)
from hmcvt_ports import UNITS, flat_fields

FLAT_NAMES = {
    "control_sample_period",
    "control_strategy",
    "control_lookup_mode",
    "control_quantization_factor",
    "control_scale_factor",
    "control_max_step",
    "intention_pedal_filter_time_constant",
    "intention_lookup_mode",
    "intention_pedal_plateau_end",
    "intention_pedal_small_peak",
    *(f"sets_intention_peaks_{k}" for k in range(1, 4)),
    *(f"sets_{v}_peaks_{k}" for v in ("deviation", "rate") for k in range(1, 6)),
    "reference_droop",
    "reference_load_fraction_min",
    "reference_load_fraction_max",
    "ramp_rate_pedal_25",
    "ramp_rate_pedal_50",
    "ramp_rate_pedal_75",
    "pi_proportional_gain",
    "pi_reset_rate",
    "pi_integral_limit",
    "protection_hold_deviation",
    "protection_release_deviation",
    "protection_backoff_deviation",
    "protection_backoff_rate",
    "release_pedal_threshold",
    "release_sigma_rate",
    "shift_settle_window",
    "shift_settle_tolerance",
    "shift_engine_settle_tolerance",
    "shift_min_speed_ratio",
    "shift_fill_time",
    "shift_fill_pulse_time",
    "shift_overlap",
    "shift_inertia_ramp_time",
    "shift_apply_pressure",
    "shift_fill_pressure",
    "shift_kiss_pressure",
    "shift_torque_pressure",
    "shift_sync_slip_speed",
    "shift_protection",
}


def test_params_flat_names_and_round_trip():
    p = default_controller_params()
    flat = params_to_flat(p)
    assert set(flat) == FLAT_NAMES
    assert flat["control_sample_period"] == 0.06
    for name in ("control_strategy", "control_lookup_mode", "intention_lookup_mode"):
        assert type(flat[name]) is int
    assert (flat["control_strategy"], flat["control_lookup_mode"]) == (0, 1)
    assert flat["intention_lookup_mode"] == 1
    assert params_from_flat(flat) == p
    assert pickle.loads(pickle.dumps(p)) == p


def test_params_every_field_has_unit_and_description():
    for group in dataclasses.fields(ControllerParams):
        for f in dataclasses.fields(group.default_factory):
            assert f.metadata["unit"] in UNITS  # units the FMU base knows
            assert f.metadata["description"]
            assert f.metadata["min"] <= f.metadata["max"]


@pytest.mark.parametrize(
    ("value", "mode"), [(1, LookupMode.BILINEAR), ("inference", LookupMode.INFERENCE), (0.0, 0)]
)
def test_lookup_mode_accepts_int_and_name(value, mode):
    assert params_from_flat({"control_lookup_mode": value}).control.lookup_mode is LookupMode(mode)


@pytest.mark.parametrize("value", [3, "cubic", 1.5, None])
def test_lookup_mode_rejects_unknown(value):
    with pytest.raises(ParameterError, match="control_lookup_mode must be one of 0 = nearest"):
        ControlParams(lookup_mode=value)
    with pytest.raises(ParameterError, match="intention_lookup_mode must be one of 0 = near"):
        IntentionParams(lookup_mode=value)


@pytest.mark.parametrize(("value", "strategy"), [(2, "PI"), ("ramp", "RAMP"), (" Fuzzy ", "FUZZY")])
def test_strategy_accepts_int_and_name(value, strategy):
    p = params_from_flat({"control_strategy": value})
    assert p.control.strategy is ControlStrategy[strategy]


def test_strategy_rejects_unknown():
    with pytest.raises(
        ParameterError, match="control_strategy must be one of 0 = fuzzy, 1 = ramp, 2 = pi; got 3"
    ):
        params_from_flat({"control_strategy": 3})


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("control_sample_period", 0.0, r"control_sample_period must be within \[0.001, 10\] \[s\]"),
        ("control_sample_period", float("nan"), "got nan"),
        ("shift_settle_tolerance", -0.1, "shift_settle_tolerance must be within"),
        ("release_sigma_rate", "fast", "must be a real number"),
        ("no_such_name", 1.0, "controller parameters: unknown"),
    ],
)
def test_params_reject_bad_values(name, value, match):
    with pytest.raises(ParameterError, match=match):
        params_from_flat({name: value})


def test_protection_thresholds_must_be_ordered():
    with pytest.raises(ParameterError, match="backoff_deviation <= hold_deviation"):
        ProtectionParams(hold_deviation=-0.5, backoff_deviation=-0.4)


def test_controller_params_rejects_wrong_group_type():
    with pytest.raises(
        ParameterError, match=r"ControllerParams\.control must be an instance of ControlParams"
    ):
        ControllerParams(control=ProtectionParams())


def test_params_table_in_docs_lists_every_default():
    """docs/controller.md "Parameters (FMU names)": one row per flat parameter and metadata."""
    doc = (Path(__file__).resolve().parents[2] / "docs" / "controller.md").read_text()
    flat = params_to_flat(default_controller_params())
    for name, f, _, item in flat_fields(default_controller_params()):
        m = f.metadata
        text = m["description"] + (f" {item}" if item else "")
        row = f"| `{name}` | {flat[name]} | {m['unit']} | [{m['min']:g}, {m['max']:g}] | {text} |"
        assert row in doc, row
