"""The master's error reports with the real plant FMU, in the pytest process."""

import gc

import numpy as np
import pytest

from cosim.engine.master import simulate
from cosim.engine.system import Component, Connection, Experiment, System
from cosim.errors import CosimStepError

pytest.importorskip("fmpy")

pytestmark = pytest.mark.integration

DISCARD = 2


def _plant_alone(plant_fmu, stop_s: float, **inputs: float) -> System:
    return System(
        "alone",
        (Component("plant", plant_fmu, inputs),),
        (),
        Experiment(stop_time_s=stop_s, step_size_s=0.01),
    )


def _stalling_plant(plant_fmu) -> System:
    """The plant at idle, the pump at full displacement: the engine stalls within 5 s."""
    return _plant_alone(plant_fmu, 5.0, pedal=0.0, sigma_cmd=1.0, initial_pedal=0.0)


def test_master_plant_stall_is_discard_naming_plant_time_and_log(built_fmus):
    system = _stalling_plant(built_fmus["HmcvtPlant"])
    with pytest.raises(CosimStepError) as info:
        simulate(system)
    err = info.value
    assert (err.instance, err.function, err.status) == ("plant", "fmi2DoStep", DISCARD)
    assert 0.0 < err.time_s < 5.0
    assert any("stalled" in line and "[DISCARD]" not in line for line in err.log)
    assert f"component 'plant': fmi2DoStep failed at t = {err.time_s:.9g} s" in str(err)
    assert "stalled" in str(err)


def test_master_nan_from_a_source_is_rejected_by_the_plant(toys, built_fmus):
    system = System(
        "nan",
        (
            Component("sensor", toys["CosimToyNan"], {"t_nan": 0.5}),
            Component("plant", built_fmus["HmcvtPlant"]),
        ),
        (Connection("sensor", "y", "plant", "sigma_cmd"),),
        Experiment(stop_time_s=2.0, step_size_s=0.01),
    )
    with pytest.raises(CosimStepError) as info:
        simulate(system, record=["plant.engine_speed"])
    err = info.value
    assert (err.instance, err.function, err.status) == ("plant", "fmi2DoStep", DISCARD)
    # Gauss-Seidel: the sensor steps 0.49 -> 0.5 to nan, then the plant refuses its step
    assert err.time_s == pytest.approx(0.49)
    assert any(
        "sigma_cmd must be a finite number within [-1, 1] [1], got nan" in line for line in err.log
    )
    assert "component 'plant'" in str(err) and "got nan" in str(err)


def test_master_runs_again_after_fatal_and_discarded_runs(toys, built_fmus):
    def fatal() -> None:
        boiler = Component("boiler", toys["CosimToyFail"], {"t_fail": 0.1})
        with pytest.raises(CosimStepError, match="status fatal"):
            simulate(System("f", (boiler,), (), Experiment(stop_time_s=1.0, step_size_s=0.05)))

    plant = _plant_alone(built_fmus["HmcvtPlant"], 1.0, pedal=0.6, sigma_cmd=0.5)
    first = simulate(plant)
    for _ in range(3):
        fatal()
        with pytest.raises(CosimStepError, match="stalled"):
            simulate(_stalling_plant(built_fmus["HmcvtPlant"]))
        gc.collect()
        again = simulate(plant)
        for name in first.dtype.names:
            np.testing.assert_array_equal(again[name], first[name])


def test_a_start_makes_the_fmi_calls_docs_cosim_md_counts(built_fmus, monkeypatch):
    """Every FMI call goes through FmuInstance.call; unchanged inputs are not set again.

    At the study's 5 ms and at the coupling step (60 ms): docs/cosim.md states both counts.
    """
    from pathlib import Path

    from cosim.engine.instance import FmuInstance
    from cosim.study.runs import run_start
    from cosim.study.settings import COUPLING, StudySettings

    docs = " ".join((Path(__file__).parents[3] / "docs" / "cosim.md").read_text().split())
    original = FmuInstance.call
    for step in (0.005, COUPLING):
        calls = {"all": 0}

        def counting(self, t, fn, *args, calls=calls):
            calls["all"] += 1
            calls[self.name, fn.__qualname__] = calls.get((self.name, fn.__qualname__), 0) + 1
            return original(self, t, fn, *args)

        monkeypatch.setattr(FmuInstance, "call", counting)
        result = run_start(built_fmus, 0.5, StudySettings(step_size_s=step))
        steps = len(result.recording) - 1
        setter = "FmuInstance._writer.<locals>.write"
        if step != COUPLING:
            assert calls["plant", setter] < steps / 10  # sigma_cmd moves at most every 12th step
        claim = f"makes {calls['all']} FMI calls for its {steps} macro steps"
        assert claim in docs, claim


def test_master_refuses_values_the_fmi_types_cannot_hold(built_fmus):
    """An Integer beyond 32 bits would wrap silently in the C call; a huge int is no Real."""
    from cosim.engine.master import Master
    from cosim.errors import ConfigurationError

    bad = {"engine_bench_mode": 2**32 + 1, "vehicle_mass": 10**400, "vehicle_gravity": -(2**31)}
    with pytest.raises(ConfigurationError) as info:
        Master(_plant_alone(built_fmus["HmcvtPlant"], 1.0, **bad))
    text = "\n".join(info.value.problems)
    assert "engine_bench_mode must be within [-2147483648, 2147483647] (FMI Integer)" in text
    assert "vehicle_mass must be finite" in text
    assert "vehicle_gravity" not in text  # an int is a valid Real value (the FMU checks range)
