"""Displacement-ratio-rate FIS of the paper (Table 1)."""

from fuzzy_ctrl.mamdani import MamdaniFis
from fuzzy_ctrl.mf import LinguisticVariable, evenly_spaced_terms
from fuzzy_ctrl.rules import rules_from_table

__all__ = [
    "DEVIATION_RANGE",
    "DEVIATION_TERMS",
    "INTENTION_RANGE",
    "INTENTION_TERMS",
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

#: Paper Table 1: ``RATE_TABLE[intention term][deviation term]`` -> rate term.
RATE_TABLE = (
    ("VS", "VS", "S", "LS", "LS", "LS", "M"),
    ("S", "LS", "LS", "LS", "LS", "LS", "M"),
    ("LS", "M", "M", "M", "LB", "LB", "LB"),
    ("M", "LB", "LB", "B", "B", "B", "B"),
    ("M", "LB", "B", "VB", "VB", "VB", "VB"),
)


def _evenly_spaced(
    name: str, rng: tuple[float, float], terms: tuple[str, ...]
) -> LinguisticVariable:
    """Return a variable of evenly spaced triangles over its whole range."""
    return LinguisticVariable(name, rng, evenly_spaced_terms(terms, *rng))


def intention_variable() -> LinguisticVariable:
    """Return the driving intention ``I`` on 0..8 with the sets VS S M B VB.

    Output of the intention FIS and first input of the rate FIS.

    Returns
    -------
    LinguisticVariable
    """
    return _evenly_spaced("I", INTENTION_RANGE, INTENTION_TERMS)


def rate_fis() -> MamdaniFis:
    """Return the displacement-ratio-rate controller of the paper.

    Inputs ``I`` (driving intention, 0..8) and ``E`` (engine-speed deviation in
    universe units, -5..5); output ``U`` (rate of the displacement ratio in universe
    units, 0..10, times the scale factor 0.001 per control period). All sets are
    evenly spaced triangles, half triangles (shoulders) at the range ends; the 35
    rules are Table 1.

    Returns
    -------
    MamdaniFis
    """
    i = intention_variable()
    e = _evenly_spaced("E", DEVIATION_RANGE, DEVIATION_TERMS)
    u = _evenly_spaced("U", RATE_RANGE, RATE_TERMS)
    return MamdaniFis("displacement_ratio_rate", (i, e), u, rules_from_table(RATE_TABLE, i, e, u))
