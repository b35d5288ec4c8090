"""Tests of cosim.engine.master: ordering, loop detection, and runs of toy FMUs."""

import numpy as np
import pytest

from cosim.engine.master import Master, simulate
from cosim.engine.schedule import find_algebraic_loop, step_order
from cosim.engine.system import STUDY_CONNECTIONS, Component, Connection, Experiment, System
from cosim.errors import AlgebraicLoopError, ConfigurationError, CosimStepError

pytest.importorskip("fmpy")

NO_FEEDTHROUGH = {
    "pedal": {"pedal": set()},
    "controller": {"sigma_cmd": set()},
    "plant": {n: set() for n in ("engine_speed", "engine_speed_target", "speed_ratio")},
}


def test_step_order_study_is_pedal_controller_plant():
    steps = {"pedal": 5_000_000, "controller": 55_000_000, "plant": 5_000_000}
    order = step_order(["plant", "controller", "pedal"], STUDY_CONNECTIONS, NO_FEEDTHROUGH, steps)
    assert order == ["pedal", "controller", "plant"]


def test_step_order_feedthrough_inside_cycle_goes_after_source():
    cons = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    feed = {"a": {"y": set()}, "b": {"y": {"u"}}}
    assert step_order(["b", "a"], cons, feed, {"a": 1, "b": 1}) == ["a", "b"]


def test_step_order_chain_follows_signal_flow():
    cons = [Connection("b", "y", "c", "u"), Connection("a", "y", "b", "u")]
    feed = {"a": {"y": set()}, "b": {"y": set()}, "c": {"y": set()}}
    assert step_order(["c", "b", "a"], cons, feed, dict.fromkeys("abc", 1)) == ["a", "b", "c"]


def test_find_algebraic_loop_reports_cycle():
    cons = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    loop = find_algebraic_loop(cons, {"a": {"y": {"u"}}, "b": {"y": {"u"}}})
    assert loop is not None and set(loop) == {"a.y", "b.u", "b.y", "a.u"}
    assert find_algebraic_loop(cons, {"a": {"y": set()}, "b": {"y": {"u"}}}) is None


def _exp(stop=0.5, step=0.1):
    return Experiment(stop_time_s=stop, step_size_s=step)


@pytest.mark.integration
def test_master_source_to_integrator_gauss_seidel_and_jacobi(toys):
    system = System(
        "s",
        (
            Component("src", toys["CosimToyStep"], {"value": 2.0, "t_step": 0.1}),
            Component("int", toys["CosimToyIntegrator"], {"y0": 1.0}),
        ),
        (Connection("src", "y", "int", "u"),),
        _exp(),
    )
    gs = simulate(system)
    jac = simulate(system, algorithm="jacobi")
    assert gs.dtype.names == ("time", "src.y", "int.y", "int.steps")
    np.testing.assert_allclose(gs["time"], [0, 0.1, 0.2, 0.3, 0.4, 0.5])
    # Gauss-Seidel: the integrator sees src after its step (value at t + h).
    np.testing.assert_allclose(gs["int.y"], [1.0, 1.2, 1.4, 1.6, 1.8, 2.0])
    # Jacobi: it sees src from the start of the step - one step later.
    np.testing.assert_allclose(jac["int.y"], [1.0, 1.0, 1.2, 1.4, 1.6, 1.8])


@pytest.mark.integration
def test_master_substeps_and_slow_components(toys):
    system = System(
        "s",
        (
            Component("src", toys["CosimToyStep"], {"value": 1.0}),
            Component("fast", toys["CosimToyIntegrator"], step_size_s=0.025),
            Component("slow", toys["CosimToyIntegrator"], step_size_s=0.2),
        ),
        (Connection("src", "y", "fast", "u"), Connection("src", "y", "slow", "u")),
        _exp(stop=0.6),
    )
    rec = simulate(system, record=["fast.y", "fast.steps", "slow.y", "slow.steps"])
    np.testing.assert_array_equal(rec["fast.steps"], [0, 4, 8, 12, 16, 20, 24])
    np.testing.assert_allclose(rec["fast.y"], rec["time"], atol=1e-15)
    # the slow component steps every 2nd macro step, over 0.2 s
    np.testing.assert_array_equal(rec["slow.steps"], [0, 1, 1, 2, 2, 3, 3])
    np.testing.assert_allclose(rec["slow.y"], [0, 0.2, 0.2, 0.4, 0.4, 0.6, 0.6])


@pytest.mark.integration
def test_master_feedback_with_feedthrough_gain_is_forward_euler(toys):
    k, h = -2.0, 0.1
    system = System(
        "fb",
        (
            Component("gain", toys["CosimToyGain"], {"k": k}),
            Component("x", toys["CosimToyIntegrator"], {"y0": 1.0}),
        ),
        (Connection("gain", "y", "x", "u"), Connection("x", "y", "gain", "u")),
        _exp(stop=1.0, step=h),
    )
    master = Master(system)
    assert master.order == ["x", "gain"]
    rec = master.run()
    n = np.arange(len(rec))
    np.testing.assert_allclose(rec["x.y"], (1 + k * h) ** n, rtol=1e-14)
    np.testing.assert_allclose(rec["gain.y"], k * (1 + k * h) ** n, rtol=1e-14)


@pytest.mark.integration
def test_master_controller_sees_plant_one_step_late(toys):
    """Study step order: the 'controller' samples the 'plant' output from t.

    plant: y' = u + v with u = 1 (pedal) and v = controller.y; controller.y = plant.y
    sampled before the plant's step. Then y[n+1] = y[n] + h (1 + y[n]), y[n] = (1+h)^n - 1,
    and controller.y at t[n+1] equals y[n].
    """
    h = 0.1
    system = System(
        "delay",
        (
            Component("pedal", toys["CosimToyStep"], {"value": 1.0}),
            Component("controller", toys["CosimToySampler"]),
            Component("plant", toys["CosimToyIntegrator"]),
        ),
        (
            Connection("pedal", "y", "plant", "u"),
            Connection("plant", "y", "controller", "u"),
            Connection("controller", "y", "plant", "v"),
        ),
        _exp(stop=0.5, step=h),
    )
    master = Master(system, record=["plant.y", "controller.y"])
    assert master.order == ["pedal", "controller", "plant"]
    rec = master.run()
    n = np.arange(len(rec))
    np.testing.assert_allclose(rec["plant.y"], (1 + h) ** n - 1, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(rec["controller.y"][1:], rec["plant.y"][:-1], atol=1e-15)


@pytest.mark.integration
def test_master_rejects_algebraic_loop(toys):
    system = System(
        "loop",
        (Component("g1", toys["CosimToyGain"]), Component("g2", toys["CosimToyGain"])),
        (Connection("g1", "y", "g2", "u"), Connection("g2", "y", "g1", "u")),
        _exp(),
    )
    with pytest.raises(AlgebraicLoopError, match=r"algebraic loop: .*g1\.y"):
        Master(system)


@pytest.mark.integration
def test_master_reports_bad_connections_and_parameters(toys):
    system = System(
        "bad",
        (
            Component("s", toys["CosimToySampler"]),
            Component("i", toys["CosimToyIntegrator"], {"y0": "one", "nope": 1.0, "y": 2.0}),
        ),
        (
            Connection("s", "flag", "i", "u"),
            Connection("s", "yy", "i", "u0"),
            Connection("i", "u", "s", "y"),
        ),
        _exp(),
    )
    with pytest.raises(ConfigurationError) as info:
        Master(system)
    text = "\n".join(info.value.problems)
    assert "type mismatch, s.flag is Boolean but i.u is Real" in text
    assert "s (CosimToySampler) has no variable 'yy'" in text
    assert "i (CosimToyIntegrator) has no variable 'u0'" in text
    assert "must start at an output" in text and "must end at an input" in text
    assert "y0 is Real, got str 'one'" in text
    assert "has no variable 'nope'" in text
    assert "only parameters and inputs take start values" in text


@pytest.mark.integration
def test_master_rejects_unknown_record_and_algorithm(toys):
    system = System("s", (Component("i", toys["CosimToyIntegrator"]),), (), _exp())
    with pytest.raises(ConfigurationError, match="unknown component 'q'"):
        Master(system, record=["q.y"])
    with pytest.raises(ConfigurationError, match="algorithm must be one of gauss-seidel, jacobi"):
        Master(system, algorithm="newton")


@pytest.mark.integration
def test_master_rejects_file_that_is_not_an_fmu(tmp_path):
    bad = tmp_path / "bad.fmu"
    bad.write_text("not a zip")
    system = System("s", (Component("x", bad),), (), _exp())
    with pytest.raises(ConfigurationError, match=r"'x'.*not a valid FMI 2\.0 or 3\.0 FMU"):
        Master(system)


@pytest.mark.integration
def test_master_step_error_names_component_time_and_log(toys):
    system = System(
        "f",
        (Component("boiler", toys["CosimToyFail"], {"t_fail": 0.3}),),
        (),
        _exp(stop=1.0),
    )
    with pytest.raises(CosimStepError) as info:
        simulate(system)
    err = info.value
    assert err.instance == "boiler"
    assert err.time_s == pytest.approx(0.3)
    assert err.function == "fmi2DoStep"
    assert any("overheated at t=0.300" in line for line in err.log)
    assert "component 'boiler': fmi2DoStep failed at t = 0.3 s" in str(err)
