"""What watches a run of the master: observers of every communication point, a stop test."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from cosim.errors import ConfigurationError

__all__ = ["Observer", "StopWhen"]


class Observer(Protocol):
    """Receives the recorded values at every communication point (as libcosim's observers)."""

    def observe(self, time_s: float, values: Sequence[float | int | bool]) -> None:
        """Take the values of :attr:`Master.record` at ``time_s`` [s], in that order."""


@dataclass(frozen=True)
class StopWhen:
    """End a run at the first communication point where recorded variables pass a test.

    As FMPy's ``step_finished`` callback: the run then terminates there, and its recording
    ends with that point.

    Parameters
    ----------
    variables : tuple of str
        Recorded variables, ``instance.variable``.
    test : callable
        (time [s], their values in that order) -> bool, true to end the run.
    """

    variables: tuple[str, ...]
    test: Callable[..., bool]

    def __post_init__(self) -> None:
        if isinstance(self.variables, str) or not all(isinstance(v, str) for v in self.variables):
            raise ConfigurationError(
                [
                    "until: variables must be a tuple of instance.variable names, got "
                    f"{self.variables!r}"
                ]
            )

    def columns(self, record: Sequence[str]) -> list[int]:
        """Return the positions of :attr:`variables` among the recorded ``record``."""
        missing = [v for v in self.variables if v not in record]
        if missing:
            raise ConfigurationError(
                [f"until: {', '.join(map(repr, missing))} not recorded; record them"]
            )
        return [list(record).index(v) for v in self.variables]
