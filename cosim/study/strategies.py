"""The controller strategies by name: the override that selects one, the name of a run's.

The names and codes are those of the registry :data:`fuzzy_ctrl.strategies.STRATEGIES`.
"""

from __future__ import annotations

from collections.abc import Mapping

from cosim.errors import ConfigurationError
from fuzzy_ctrl import default_controller_params
from fuzzy_ctrl.strategies import STRATEGIES, strategy

__all__ = [
    "STRATEGY_PARAMETER",
    "default_strategy",
    "strategies",
    "strategy_name",
    "strategy_override",
]


STRATEGY_PARAMETER = "controller.control_strategy"
"""The controller FMU parameter that selects the strategy (``fuzzy_ctrl.ControlStrategy``)."""


def strategies() -> tuple[str, ...]:
    """Return the controller's strategy names in code order: ``("fuzzy", "ramp", "pi")``."""
    return tuple(s.name for s in STRATEGIES)


def default_strategy() -> str:
    """Return the name of the controller FMU's default strategy."""
    return strategy(default_controller_params().control.strategy).name


def strategy_override(name: str) -> dict[str, int]:
    """Return the override that selects a strategy by name, ``{STRATEGY_PARAMETER: code}``.

    Raises
    ------
    ConfigurationError
        For an unknown name (the known ones are named).
    """
    for known in STRATEGIES:
        if known.name == name:
            return {STRATEGY_PARAMETER: int(known.code)}
    raise ConfigurationError([f"strategy must be one of {', '.join(strategies())}, got {name!r}"])


def strategy_name(overrides: Mapping[str, Mapping[str, object]]) -> str:
    """Return the strategy name that checked overrides select (the default if none)."""
    instance, _, name = STRATEGY_PARAMETER.partition(".")
    code = overrides.get(instance, {}).get(name, default_controller_params().control.strategy)
    return strategy(int(code)).name
