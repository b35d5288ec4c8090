"""Candidate model structures: 1 to 3 poles, 0 or 1 zero, with or without dead time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim.errors import IdentificationError
from cosim.identify.models import ContinuousModel

__all__ = ["PAPER_STRUCTURE", "Structure", "candidate_structures"]


@dataclass(frozen=True)
class Structure:
    """A candidate structure K (b1 s + 1) / (a_n s^n + ... + a1 s + 1) e^(-Td s).

    Parameters
    ----------
    n_poles : int within [1, 3]
    n_zeros : int within [0, 1]
    delay : bool
        True: the dead time Td is a fitted parameter.
    """

    n_poles: int
    n_zeros: int
    delay: bool

    def __post_init__(self) -> None:
        if self.n_poles not in (1, 2, 3) or self.n_zeros not in (0, 1):
            raise IdentificationError(
                f"structures have 1 to 3 poles and 0 or 1 zero, got {self.n_poles} poles and "
                f"{self.n_zeros} zeros"
            )

    @property
    def name(self) -> str:
        """Return e.g. ``P3`` (3 poles), ``P2Z1`` (2 poles, 1 zero), ``P1D`` (dead time)."""
        return f"P{self.n_poles}" + ("Z1" if self.n_zeros else "") + ("D" if self.delay else "")

    @property
    def n_params(self) -> int:
        """Return the number of fitted parameters: K, a1..an, b1, Td as present."""
        return 1 + self.n_poles + self.n_zeros + int(self.delay)

    def model(self, theta: np.ndarray) -> ContinuousModel:
        """Return the model of the parameter vector [K, a1..an, (b1), (Td)]."""
        k, n = theta[0], self.n_poles
        den = np.r_[theta[n:0:-1], 1.0]
        num = k * np.r_[theta[n + 1], 1.0] if self.n_zeros else np.array([k])
        return ContinuousModel(num, den, float(theta[-1]) if self.delay else 0.0)

    def theta(self, model: ContinuousModel) -> np.ndarray:
        """Return the parameter vector of a model of this structure."""
        k = model.dc_gain
        out = [k, *model.den[-2::-1]]
        if self.n_zeros:
            out.append(model.num[0] / k if model.num.size == 2 else 0.0)
        if self.delay:
            out.append(model.delay_s)
        return np.array(out, dtype=float)


PAPER_STRUCTURE = Structure(3, 0, False)
"""The structure of paper eq. 9: K / (a3 s^3 + a2 s^2 + a1 s + 1)."""


def candidate_structures() -> tuple[Structure, ...]:
    """Return the 12 candidates: 1-3 poles, 0 or 1 zero, without and with dead time."""
    return tuple(Structure(n, z, d) for d in (False, True) for n in (1, 2, 3) for z in (0, 1))
