"""The controller strategies by name: the override that selects one, the name of a run's."""

from __future__ import annotations

from collections.abc import Mapping

from cosim.errors import ConfigurationError

__all__ = [
    "STRATEGY_PARAMETER",
    "strategies",
    "strategy_name",
    "strategy_override",
]


STRATEGY_PARAMETER = "controller.control_strategy"
"""The controller FMU parameter that selects the strategy (``fuzzy_ctrl.ControlStrategy``)."""


def strategies() -> tuple[str, ...]:
    """Return the controller's strategy names: ``("fuzzy", "ramp", "pi")``."""
    from fuzzy_ctrl import ControlStrategy

    return tuple(m.name.lower() for m in ControlStrategy)


def strategy_override(name: str) -> dict[str, int]:
    """Return the override that selects a strategy by name, ``{STRATEGY_PARAMETER: code}``.

    Raises
    ------
    ConfigurationError
        For an unknown name (the known ones are named).
    """
    from fuzzy_ctrl import ControlStrategy

    if name not in strategies():
        raise ConfigurationError(
            [f"strategy must be one of {', '.join(strategies())}, got {name!r}"]
        )
    return {STRATEGY_PARAMETER: int(ControlStrategy[name.upper()])}


def strategy_name(overrides: Mapping[str, Mapping[str, object]]) -> str:
    """Return the strategy name that checked overrides select (the default if none)."""
    from fuzzy_ctrl import ControlStrategy, default_controller_params

    instance, _, name = STRATEGY_PARAMETER.partition(".")
    code = overrides.get(instance, {}).get(name, default_controller_params().control.strategy)
    return ControlStrategy(int(code)).name.lower()
