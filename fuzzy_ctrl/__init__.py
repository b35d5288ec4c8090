"""Fuzzy start controller for the HMCVT (paper section 4), numpy + stdlib only."""

from fuzzy_ctrl import io_fcl, io_fis
from fuzzy_ctrl.controller import SIGMA_FULL, StartController
from fuzzy_ctrl.errors import ControllerError, FisFormatError, ParameterError
from fuzzy_ctrl.firing import firing_strengths, rules_fired
from fuzzy_ctrl.intention import intention_fis, intention_table
from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, MembershipFunction
from fuzzy_ctrl.params import (
    PAPER_CALIBRATION,
    ControllerParams,
    ControlParams,
    ControlStrategy,
    IntentionParams,
    LookupMode,
    PiParams,
    ProtectionParams,
    RampParams,
    ReferenceParams,
    ReleaseParams,
    ShiftParams,
    ShiftProtection,
    default_controller_params,
    paper_calibration,
    params_from_flat,
    params_to_flat,
)
from fuzzy_ctrl.query_table import (
    QueryTable,
    format_table,
    grid_points,
    grid_table,
    query_table,
    surface,
)
from fuzzy_ctrl.rate import rate_fis
from fuzzy_ctrl.reference import load_fraction, reference_speed
from fuzzy_ctrl.rules import Rule
from fuzzy_ctrl.shift import ShiftPhase
from fuzzy_ctrl.strategies import STRATEGIES, Strategy, ramp_rate, strategy
from fuzzy_ctrl.table_text import table_text

__all__ = [
    "PAPER_CALIBRATION",
    "SIGMA_FULL",
    "STRATEGIES",
    "ControlParams",
    "ControlStrategy",
    "ControllerError",
    "ControllerParams",
    "FisFormatError",
    "IntentionParams",
    "LinguisticVariable",
    "LookupMode",
    "MamdaniFis",
    "MembershipFunction",
    "ParameterError",
    "PiParams",
    "ProtectionParams",
    "QueryTable",
    "RampParams",
    "ReferenceParams",
    "ReleaseParams",
    "Rule",
    "ShiftParams",
    "ShiftPhase",
    "ShiftProtection",
    "StartController",
    "Strategy",
    "default_controller_params",
    "firing_strengths",
    "format_table",
    "grid_points",
    "grid_table",
    "intention_fis",
    "intention_table",
    "io_fcl",
    "io_fis",
    "load_fraction",
    "paper_calibration",
    "params_from_flat",
    "params_to_flat",
    "query_table",
    "ramp_rate",
    "rate_fis",
    "reference_speed",
    "rules_fired",
    "strategy",
    "surface",
    "table_text",
]
