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
    """End a run at the first communication point where a recorded variable passes a test.

    As FMPy's ``step_finished`` callback: the run then terminates there, and its recording
    ends with that point.

    Parameters
    ----------
    variable : str
        A recorded variable, ``instance.variable``.
    test : callable
        value -> bool, true to end the run.
    """

    variable: str
    test: Callable[[float | int | bool], bool]

    def column(self, record: Sequence[str]) -> int:
        """Return the position of :attr:`variable` among the recorded ``record``."""
        if self.variable not in record:
            raise ConfigurationError(
                [f"until: {self.variable!r} is not recorded; record it (instance.variable)"]
            )
        return list(record).index(self.variable)
