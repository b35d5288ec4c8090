"""The five steps on prepared data: fit every candidate, check it, select one."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cosim.errors import IdentificationError
from cosim.identify.check import ResidualCheck, fit_percent, pooled_fit, residual_check
from cosim.identify.data import StepTest
from cosim.identify.estimate import fit_structure, require_ready
from cosim.identify.models import ContinuousModel, json_complex, json_float
from cosim.identify.structures import PAPER_STRUCTURE, Structure, candidate_structures

__all__ = ["BIC_FORMULA", "CandidateFit", "IdentificationResult", "identify"]

BIC_FORMULA = "BIC = N ln(V) + d ln(N), V = sum(e^2) / N on the validation data"
"""The information criterion used to compare the candidate structures."""


@dataclass(frozen=True, eq=False)
class CandidateFit:
    """One fitted candidate structure with its checks.

    Parameters
    ----------
    structure : Structure
    model : ContinuousModel
        The output-error fit.
    initial : ContinuousModel
        The start the fit was reached from: the ARX estimate or a nested fit.
    fit_percent : float
        NRMSE fit on the pooled estimation data [%].
    validation_fit_percent : float
        NRMSE fit on the pooled validation data [%].
    test_fit_percent : tuple of (str, float)
        NRMSE fit of every test, estimation then validation [%].
    bic, aic : float
        N ln(V) + d ln(N) and N ln(V) + 2 d on the validation data (N samples,
        V mean squared residual, d = ``structure.n_params``).
    residual_checks : tuple of ResidualCheck
        On every validation test.
    nfev : int
        Residual evaluations of the optimiser.
    optimizer_message : str
    """

    structure: Structure
    model: ContinuousModel
    initial: ContinuousModel
    fit_percent: float
    validation_fit_percent: float
    test_fit_percent: tuple[tuple[str, float], ...]
    bic: float
    aic: float
    residual_checks: tuple[ResidualCheck, ...]
    nfev: int
    optimizer_message: str

    @property
    def name(self) -> str:
        """Return the structure name, e.g. ``P3``."""
        return self.structure.name

    def as_dict(self) -> dict[str, object]:
        """Return a JSON-ready description (complex numbers as [re, im])."""
        m = self.model
        stable = m.is_stable
        return {
            "structure": self.name,
            "n_poles": self.structure.n_poles,
            "n_zeros": self.structure.n_zeros,
            "dead_time": self.structure.delay,
            "n_params": self.structure.n_params,
            "num": [float(v) for v in m.num],
            "den": [float(v) for v in m.den],
            "delay_s": m.delay_s,
            "dc_gain": m.dc_gain,
            "poles": json_complex(m.poles),
            "zeros": json_complex(m.zeros),
            "stable": stable,
            "step": m.step_metrics().as_dict() if stable else None,
            "fit_percent": json_float(self.fit_percent),
            "validation_fit_percent": json_float(self.validation_fit_percent),
            "test_fit_percent": [
                {"name": n, "fit_percent": json_float(f)} for n, f in self.test_fit_percent
            ],
            "bic": json_float(self.bic),
            "aic": json_float(self.aic),
            "residual_checks": [r.as_dict() for r in self.residual_checks],
            "nfev": self.nfev,
            "optimizer_message": self.optimizer_message,
        }


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """Result of :func:`identify`.

    The top-level numbers (K, a3, a2, a1, poles, fits) are those of the paper's
    structure K / (a3 s^3 + a2 s^2 + a1 s + 1), always fitted; ``structure`` names the
    selected candidate, whose own numbers are in ``selected``.

    Parameters
    ----------
    candidates : tuple of CandidateFit
        Every fitted candidate, by number of poles, then of parameters.
    selected : CandidateFit
        The candidate chosen by BIC with the parsimony rule of :func:`identify`.
    paper : CandidateFit
        The candidate of :data:`PAPER_STRUCTURE`.
    fit_tolerance_percent : float
        The parsimony tolerance used [percentage points].
    """

    candidates: tuple[CandidateFit, ...]
    selected: CandidateFit
    paper: CandidateFit
    fit_tolerance_percent: float

    @property
    def structure(self) -> str:
        """Return the name of the selected structure."""
        return self.selected.name

    @property
    def K(self) -> float:  # noqa: N802 (the paper's symbol)
        """Return K of the paper's structure [output unit / input unit]."""
        return self.paper.model.dc_gain

    @property
    def a3(self) -> float:
        """Return a3 of the paper's structure [s^3]."""
        return float(self.paper.model.den[0])

    @property
    def a2(self) -> float:
        """Return a2 of the paper's structure [s^2]."""
        return float(self.paper.model.den[1])

    @property
    def a1(self) -> float:
        """Return a1 of the paper's structure [s]."""
        return float(self.paper.model.den[2])

    @property
    def poles(self) -> np.ndarray:
        """Return the poles of the paper's structure [1/s]."""
        return self.paper.model.poles

    @property
    def fit_percent(self) -> float:
        """Return the estimation fit of the paper's structure [%]."""
        return self.paper.fit_percent

    @property
    def validation_fit_percent(self) -> float:
        """Return the validation fit of the paper's structure [%]."""
        return self.paper.validation_fit_percent

    def as_dict(self) -> dict[str, object]:
        """Return a JSON-ready dict: the paper's structure, the selection, the table."""
        return {
            "K": self.K,
            "a3": self.a3,
            "a2": self.a2,
            "a1": self.a1,
            "poles": json_complex(self.poles),
            "dc_gain": self.K,
            "fit_percent": json_float(self.fit_percent),
            "validation_fit_percent": json_float(self.validation_fit_percent),
            "structure": self.structure,
            "information_criterion": BIC_FORMULA,
            "fit_tolerance_percent": self.fit_tolerance_percent,
            "selected": self.selected.as_dict(),
            "candidates": [c.as_dict() for c in self.candidates],
        }


def _evaluate(
    structure: Structure,
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    lags: int,
    max_delay_s: float | None,
    nested: Sequence[ContinuousModel],
) -> CandidateFit:
    model, initial, info = fit_structure(structure, estimation, max_delay_s, nested)
    sims_e = [model.simulate(t.time_s, t.u) for t in estimation]
    sims_v = [model.simulate(t.time_s, t.u) for t in validation]
    n = sum(t.y.size for t in validation)
    v = sum(float(np.sum((t.y - s) ** 2)) for t, s in zip(validation, sims_v, strict=True)) / n
    log_v = math.log(v) if v > 0.0 else -math.inf
    d = structure.n_params
    return CandidateFit(
        structure=structure,
        model=model,
        initial=initial,
        fit_percent=pooled_fit(estimation, sims_e),
        validation_fit_percent=pooled_fit(validation, sims_v),
        test_fit_percent=tuple(
            (t.name, fit_percent(t.y, s))
            for t, s in zip([*estimation, *validation], [*sims_e, *sims_v], strict=True)
        ),
        bic=n * log_v + d * math.log(n),
        aic=n * log_v + 2.0 * d,
        residual_checks=tuple(
            residual_check(t.y - s, t.u, min(lags, t.y.size - 1), t.name)
            for t, s in zip(validation, sims_v, strict=True)
        ),
        nfev=info.nfev,
        optimizer_message=info.message,
    )


def identify(
    estimation: Sequence[StepTest],
    validation: Sequence[StepTest],
    structures: Sequence[Structure] | None = None,
    lags: int = 25,
    fit_tolerance_percent: float = 0.1,
    max_delay_s: float | None = None,
) -> IdentificationResult:
    """Fit every candidate structure, check it, and select one.

    Each structure is fitted by :func:`fit_structure` on the estimation tests and
    judged on the held-out validation tests: NRMSE fit (:func:`fit_percent`), BIC
    (:data:`BIC_FORMULA`) and residual correlations (:func:`residual_check`).
    Selection: among the stable candidates, take the one with the lowest BIC; then
    prefer the candidate with the fewest parameters (ties: lower BIC) whose validation
    fit is within ``fit_tolerance_percent`` of that one's, because a smaller
    improvement is not a meaningful one (on noise-free data V is round-off and BIC
    alone would reward it). :data:`PAPER_STRUCTURE` is always fitted.

    Parameters
    ----------
    estimation, validation : sequence of StepTest
        At least one each; offset-free (:func:`remove_offsets`), uniform grid
        (:func:`resample`); the estimation tests share one sample interval.
    structures : sequence of Structure or None
        Candidates; None: :func:`candidate_structures`.
    lags : int, >= 1
        Largest lag of the residual checks [samples].
    fit_tolerance_percent : float, >= 0
        Parsimony tolerance [percentage points of validation fit].
    max_delay_s : float or None
        Largest dead time [s]; None: 20 % of the shortest estimation record.

    Returns
    -------
    IdentificationResult

    Raises
    ------
    IdentificationError
        For missing, non-uniform or offset data, bad settings, or no stable candidate.
    """
    require_ready(estimation, "estimation")
    require_ready(validation, "validation")
    if not (math.isfinite(fit_tolerance_percent) and fit_tolerance_percent >= 0.0):
        raise IdentificationError(
            f"fit_tolerance_percent must be finite and >= 0, got {fit_tolerance_percent!r}"
        )
    chosen = list(candidate_structures() if structures is None else structures)
    if PAPER_STRUCTURE not in chosen:
        chosen.append(PAPER_STRUCTURE)
    chosen.sort(key=lambda s: (s.n_poles, s.n_params, s.delay))
    fits: list[CandidateFit] = []
    for structure in chosen:
        nested = [
            f.model
            for f in fits
            if f.structure.n_poles == structure.n_poles
            and f.structure.n_zeros <= structure.n_zeros
            and f.structure.delay <= structure.delay
        ]
        fits.append(_evaluate(structure, estimation, validation, lags, max_delay_s, nested))
    stable = [f for f in fits if f.model.is_stable and math.isfinite(f.validation_fit_percent)]
    if not stable:
        raise IdentificationError(
            f"no candidate structure gave a stable model: {[f.name for f in fits]}"
        )
    best = min(stable, key=lambda f: f.bic)
    close = [
        f
        for f in stable
        if f.validation_fit_percent >= best.validation_fit_percent - fit_tolerance_percent
    ]
    selected = min(close, key=lambda f: (f.structure.n_params, f.bic))
    paper = next(f for f in fits if f.structure == PAPER_STRUCTURE)
    return IdentificationResult(tuple(fits), selected, paper, float(fit_tolerance_percent))
