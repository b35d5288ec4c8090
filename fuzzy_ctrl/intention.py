"""Driving-intention FIS: pedal opening and pedal rate to intention."""

import functools

from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, MembershipFunction
from fuzzy_ctrl.query_table import QueryTable, grid_table
from fuzzy_ctrl.rate import INTENTION_PEAKS, intention_variable
from fuzzy_ctrl.rules import rules_from_table

__all__ = [
    "INTENTION_GRID_STEPS",
    "INTENTION_TABLE",
    "PEDAL_RATE_RANGE",
    "PEDAL_RATE_TERMS",
    "PEDAL_TERMS",
    "S_PEAK",
    "VS_PLATEAU_END",
    "intention_fis",
    "intention_table",
]

PEDAL_TERMS = ("VS", "S", "M", "B", "VB")
#: Filtered pedal rate universe [1/s]: releasing, steady, pressing.
PEDAL_RATE_RANGE = (-2.0, 2.0)
PEDAL_RATE_TERMS = ("N", "Z", "P")
#: End of the VS plateau of the pedal opening [1]; calibrated so that a steady
#: 25 % pedal gives I = 1.00 (and, by symmetry, 75 % gives I = 7.00).
VS_PLATEAU_END = 0.2422
#: Peak of the S set of the pedal opening [1] (the default).
S_PEAK = 1.0 / 3.0
#: Even-grid spacing of the intention query table: pedal [1], pedal rate [1/s]. The
#: corners of the pedal sets off that grid (by default 0.2422, 1/3, 2/3, 0.7578) are
#: added (105 x 41 points).
INTENTION_GRID_STEPS = (0.01, 0.1)

#: ``INTENTION_TABLE[pedal term][rate term]`` -> intention term: the opening sets
#: the level, a fast press raises it one level, a fast release lowers it one level.
INTENTION_TABLE = (
    ("VS", "VS", "S"),
    ("VS", "S", "M"),
    ("S", "M", "B"),
    ("M", "B", "VB"),
    ("B", "VB", "VB"),
)


def intention_fis(
    plateau_end: float = VS_PLATEAU_END,
    small_peak: float = S_PEAK,
    intention_peaks: tuple[float, ...] = INTENTION_PEAKS,
) -> MamdaniFis:
    """Return the driving-intention identification FIS.

    Inputs ``pedal`` (accelerator opening, 0..1) and ``pedal_rate`` (filtered
    opening rate, -2..2 1/s); output ``I`` on 0..8 with the paper's sets VS S M B
    VB (evenly spaced triangles, shoulders at the ends). The pedal sets peak at
    0, ``small_peak``, 1/2, 1 - ``small_peak`` and 1 with plateaus up to
    ``plateau_end`` at both ends, symmetric about 1/2; by default (0.2422, 1/3) a
    steady pedal of 25 / 50 / 75 % gives I = 1.00 / 4.00 / 7.00 (the levels that
    reproduce the paper's start times, see docs/controller.md).

    Parameters
    ----------
    plateau_end, small_peak : float, 0 <= plateau_end < small_peak < 0.5
        The corners of the pedal sets [1] (``intention_pedal_plateau_end``,
        ``intention_pedal_small_peak``, checked by ``IntentionParams``).
    intention_peaks : tuple of 5 float
        Peaks of the output sets (:func:`fuzzy_ctrl.rate.intention_variable`; the
        controller's ``sets_intention_peaks_*``).

    Returns
    -------
    MamdaniFis
    """
    p1, p2 = plateau_end, small_peak
    pedal = LinguisticVariable(
        "pedal",
        (0.0, 1.0),
        (
            MembershipFunction("VS", "trapmf", (0.0, 0.0, p1, p2)),
            MembershipFunction("S", "trimf", (p1, p2, 0.5)),
            MembershipFunction("M", "trimf", (p2, 0.5, 1.0 - p2)),
            MembershipFunction("B", "trimf", (0.5, 1.0 - p2, 1.0 - p1)),
            MembershipFunction("VB", "trapmf", (1.0 - p2, 1.0 - p1, 1.0, 1.0)),
        ),
    )
    rate = LinguisticVariable(
        "pedal_rate",
        PEDAL_RATE_RANGE,
        (
            MembershipFunction("N", "trapmf", (-2.0, -2.0, -1.0, 0.0)),
            MembershipFunction("Z", "trimf", (-1.0, 0.0, 1.0)),
            MembershipFunction("P", "trapmf", (0.0, 1.0, 2.0, 2.0)),
        ),
    )
    out = intention_variable(intention_peaks)
    rules = rules_from_table(INTENTION_TABLE, pedal, rate, out)
    return MamdaniFis("driving_intention", (pedal, rate), out, rules)


@functools.lru_cache(maxsize=16)
def intention_table(
    plateau_end: float = VS_PLATEAU_END,
    small_peak: float = S_PEAK,
    intention_peaks: tuple[float, ...] = INTENTION_PEAKS,
) -> QueryTable:
    """Return the query table of :func:`intention_fis` (read on line; kept per set shape).

    Rows: pedal opening 0..1 in steps of 0.01 plus the corners of the pedal sets;
    columns: pedal rate -2..2 1/s in steps of 0.1 (:data:`INTENTION_GRID_STEPS`,
    :func:`~fuzzy_ctrl.query_table.grid_table`), exact centroid.

    Returns
    -------
    QueryTable
    """
    return grid_table(intention_fis(plateau_end, small_peak, intention_peaks), INTENTION_GRID_STEPS)
