"""The strategy registry: one class per code; its declared parameters are the ones it reads."""

import dataclasses
import math
import re

import pytest

from fuzzy_ctrl import (
    STRATEGIES,
    ControlParams,
    ControlStrategy,
    StartController,
    default_controller_params,
    params_from_flat,
    params_to_flat,
    strategy,
)

N_SET = 1640 * math.pi / 30  # governor set point at 50 % pedal [rad/s]
FLAT = params_to_flat(default_controller_params())


def test_registry_holds_one_strategy_per_code_in_code_order():
    assert [s.code for s in STRATEGIES] == list(ControlStrategy)
    assert [s.name for s in STRATEGIES] == list(ControlStrategy.names())
    assert all(strategy(s.code) is s and strategy(int(s.code)) is s for s in STRATEGIES)
    with pytest.raises(ValueError, match="is not a valid ControlStrategy"):
        strategy(len(STRATEGIES))


def test_each_strategy_declares_a_summary_a_law_and_existing_parameters():
    for s in STRATEGIES:
        assert s.summary and "\n" not in s.summary and s.law
        assert set(s.parameters) <= set(FLAT), s.name
    own = [key for s in STRATEGIES for key in s.state]
    assert len(own) == len(set(own))  # no two strategies share a state entry


def test_the_fmu_parameter_description_names_every_code():
    field = next(f for f in dataclasses.fields(ControlParams) if f.name == "strategy")
    codes = [int(c) for c in re.findall(r"(\d+) = ", field.metadata["description"])]
    assert codes == [int(s.code) for s in STRATEGIES]


def _sigma(flat: dict) -> list[float]:
    """sigma_cmd over 60 samples: the pedal rising 0.3 -> 0.7, n_e swinging about n_t."""
    c = StartController(params_from_flat(flat))
    period, out = c.sample_time_s, []
    for k in range(60):
        pedal = 0.3 + 0.4 * k / 59
        n_e = N_SET * (0.84 + 0.06 * math.sin(0.3 * k))  # dev within about +-0.07
        inputs = {"pedal": pedal, "engine_speed": n_e, "engine_speed_target": N_SET}
        c.step(k * period, period, {**inputs, "speed_ratio": 0.0})
        out.append(c.outputs()["sigma_cmd"])
    return out


def _changed(name: str) -> object:
    value = FLAT[name]
    if name == "pi_integral_limit":  # 100 s never binds: a limit that does
        return 1.0e-4 * value
    return 0 if name.endswith("lookup_mode") and value != 0 else 1.5 * value


@pytest.mark.parametrize("s", STRATEGIES, ids=lambda s: s.name)
def test_a_strategy_depends_on_its_declared_parameters_not_on_the_others(s):
    """Changing one of its parameters changes sigma_cmd; another strategy's leaves it alone.

    (Unclipped here: the rate limits, from ``control_scale_factor``, bound every strategy.)
    """
    base = {"control_strategy": int(s.code)}
    reference = _sigma(base)
    for name in sorted({p for other in STRATEGIES for p in other.parameters}):
        moved = _sigma({**base, name: _changed(name)})
        assert (moved != reference) == (name in s.parameters), (s.name, name)


def test_reset_restores_each_strategy_state():
    c = StartController(params_from_flat({"control_strategy": "pi"}))
    initial = c.get_state()
    c.step(
        0.0,
        1.0,
        {
            "pedal": 0.5,
            "engine_speed": 0.8 * N_SET,
            "engine_speed_target": N_SET,
            "speed_ratio": 0.0,
        },
    )
    assert c.get_state()["pi_integral"] != 0.0
    c.reset()
    assert c.get_state() == initial
    assert all(initial[k] == v for s in STRATEGIES for k, v in s.state.items())
