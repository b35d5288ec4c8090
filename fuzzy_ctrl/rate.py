"""Displacement-ratio-rate FIS of the paper (Table 1)."""

import numpy as np

from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, triangle_terms
from fuzzy_ctrl.rules import rules_from_table

__all__ = [
    "DEVIATION_PEAKS",
    "DEVIATION_RANGE",
    "DEVIATION_TERMS",
    "INTENTION_PEAKS",
    "INTENTION_RANGE",
    "INTENTION_TERMS",
    "RATE_PEAKS",
    "RATE_RANGE",
    "RATE_TABLE",
    "RATE_TERMS",
    "intention_variable",
    "rate_fis",
]

#: Driving-intention universe and sets (input 1).
INTENTION_RANGE = (0.0, 8.0)
INTENTION_TERMS = ("VS", "S", "M", "B", "VB")
#: Engine-speed-deviation universe and sets (input 2), after the quantization factor.
DEVIATION_RANGE = (-5.0, 5.0)
DEVIATION_TERMS = ("VS", "S", "LS", "M", "LB", "B", "VB")
#: Output universe of the rate, before the scale factor.
RATE_RANGE = (0.0, 10.0)
RATE_TERMS = ("VS", "S", "LS", "M", "LB", "B", "VB")
#: The paper's sets: evenly spaced peaks over each universe (the defaults of the
#: ``sets_*_peak`` controller parameters, which move the inner ones).
INTENTION_PEAKS = tuple(np.linspace(*INTENTION_RANGE, len(INTENTION_TERMS)).tolist())
DEVIATION_PEAKS = tuple(np.linspace(*DEVIATION_RANGE, len(DEVIATION_TERMS)).tolist())
RATE_PEAKS = tuple(np.linspace(*RATE_RANGE, len(RATE_TERMS)).tolist())

#: Paper Table 1: ``RATE_TABLE[intention term][deviation term]`` -> rate term.
RATE_TABLE = (
    ("VS", "VS", "S", "LS", "LS", "LS", "M"),
    ("S", "LS", "LS", "LS", "LS", "LS", "M"),
    ("LS", "M", "M", "M", "LB", "LB", "LB"),
    ("M", "LB", "LB", "B", "B", "B", "B"),
    ("M", "LB", "B", "VB", "VB", "VB", "VB"),
)


def _variable(
    name: str, terms: tuple[str, ...], peaks: tuple[float, ...], rng: tuple[float, float]
) -> LinguisticVariable:
    """Return a variable of triangles peaking at `peaks` (from one range end to the other)."""
    if (peaks[0], peaks[-1]) != rng:
        raise ControllerError(
            f"the peaks of {name!r} must start and end at its range {rng}, got {peaks}"
        )
    return LinguisticVariable(name, rng, triangle_terms(terms, peaks))


def intention_variable(peaks: tuple[float, ...] = INTENTION_PEAKS) -> LinguisticVariable:
    """Return the driving intention ``I`` on 0..8 with the sets VS S M B VB.

    Output of the intention FIS and first input of the rate FIS.

    Parameters
    ----------
    peaks : tuple of 5 float
        Peaks of VS..VB, 0 first and 8 last (default: evenly spaced, the paper's).

    Returns
    -------
    LinguisticVariable
    """
    return _variable("I", INTENTION_TERMS, peaks, INTENTION_RANGE)


def rate_fis(
    intention_peaks: tuple[float, ...] = INTENTION_PEAKS,
    deviation_peaks: tuple[float, ...] = DEVIATION_PEAKS,
    rate_peaks: tuple[float, ...] = RATE_PEAKS,
) -> MamdaniFis:
    """Return the displacement-ratio-rate controller of the paper.

    Inputs ``I`` (driving intention, 0..8) and ``E`` (engine-speed deviation in
    universe units, -5..5); output ``U`` (rate of the displacement ratio in universe
    units, 0..10, times the scale factor 0.001 per control period). All sets are
    triangles reaching 0 at their neighbours' peaks, half triangles (shoulders) at the
    range ends; by default evenly spaced (the paper's). The 35 rules are Table 1.

    Parameters
    ----------
    intention_peaks, deviation_peaks, rate_peaks : tuple of float
        Peaks of the sets of I (5), E (7) and U (7), strictly increasing from one range
        end to the other (the controller's ``sets_*_peak`` parameters move the inner ones).

    Returns
    -------
    MamdaniFis
    """
    i = intention_variable(intention_peaks)
    e = _variable("E", DEVIATION_TERMS, deviation_peaks, DEVIATION_RANGE)
    u = _variable("U", RATE_TERMS, rate_peaks, RATE_RANGE)
    return MamdaniFis("displacement_ratio_rate", (i, e), u, rules_from_table(RATE_TABLE, i, e, u))
