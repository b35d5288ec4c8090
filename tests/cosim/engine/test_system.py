"""Tests of cosim.engine.system: structure checks that need no FMU."""

from pathlib import Path

import pytest

from cosim.engine.system import (
    STUDY_CONNECTIONS,
    Component,
    Connection,
    Experiment,
    System,
    hmcvt_system,
    to_ticks,
)
from cosim.errors import ConfigurationError


def _system(tmp_path: Path, **kw) -> System:
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"")
    comps = kw.pop("components", (Component("a", fmu), Component("b", fmu)))
    cons = kw.pop("connections", (Connection("a", "y", "b", "u"),))
    exp = kw.pop("experiment", Experiment(stop_time_s=1.0, step_size_s=0.1))
    return System("s", comps, cons, exp)


def test_to_ticks_exact_nanoseconds():
    assert to_ticks(0.055) == 55_000_000
    assert to_ticks(0.005) * 11 == to_ticks(0.055)
    assert to_ticks(30.0) == 30 * 10**9


def test_to_ticks_rejects_fraction_of_nanosecond():
    with pytest.raises(ConfigurationError, match="whole number of nanoseconds"):
        to_ticks(1.5e-10)


def test_to_ticks_rejects_nan():
    with pytest.raises(ConfigurationError, match="finite"):
        to_ticks(float("nan"))


def test_connection_parse_and_str():
    con = Connection.parse("plant.engine_speed", "controller.engine_speed")
    assert con == Connection("plant", "engine_speed", "controller", "engine_speed")
    assert str(con) == "plant.engine_speed -> controller.engine_speed"


def test_connection_parse_rejects_missing_dot():
    with pytest.raises(ConfigurationError, match=r"instance\.variable"):
        Connection.parse("plant", "controller.u")


def test_system_consistent_has_no_problems(tmp_path):
    assert _system(tmp_path).problems() == []


def test_system_reports_unknown_component(tmp_path):
    sys_ = _system(tmp_path, connections=(Connection("a", "y", "nope", "u"),))
    (problem,) = sys_.problems()
    assert "unknown component 'nope'" in problem and "a, b" in problem


def test_system_reports_duplicate_names_and_double_input(tmp_path):
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"")
    sys_ = _system(
        tmp_path,
        components=(Component("a", fmu), Component("a", fmu), Component("b", fmu)),
        connections=(Connection("a", "y", "b", "u"), Connection("a", "z", "b", "u")),
    )
    problems = sys_.problems()
    assert any("used more than once" in p for p in problems)
    assert any("b.u has two connections" in p for p in problems)


def test_system_reports_missing_fmu(tmp_path):
    sys_ = _system(tmp_path, components=(Component("a", tmp_path / "gone.fmu"),), connections=())
    assert sys_.problems() == [f"component 'a': FMU file not found: {tmp_path / 'gone.fmu'}"]


@pytest.mark.parametrize("step", [0.0, -0.1])
def test_system_rejects_non_positive_macro_step(tmp_path, step):
    sys_ = _system(tmp_path, experiment=Experiment(stop_time_s=1.0, step_size_s=step))
    assert sys_.problems() == [f"macro step must be > 0 s, got {step} s"]


def test_system_rejects_component_step_not_dividing(tmp_path):
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"")
    sys_ = _system(tmp_path, components=(Component("a", fmu, step_size_s=0.03),), connections=())
    (problem,) = sys_.problems()
    assert "must divide the macro step 0.1 s or be a whole multiple" in problem


def test_system_accepts_divisor_and_multiple_steps(tmp_path):
    fmu = tmp_path / "a.fmu"
    fmu.write_bytes(b"")
    comps = (Component("a", fmu, step_size_s=0.025), Component("b", fmu, step_size_s=0.3))
    assert _system(tmp_path, components=comps).problems() == []


def test_system_rejects_stop_before_start(tmp_path):
    exp = Experiment(stop_time_s=1.0, step_size_s=0.1, start_time_s=2.0)
    assert (
        "stop time must be after the start time" in _system(tmp_path, experiment=exp).problems()[0]
    )


def test_system_rejects_run_not_whole_macro_steps(tmp_path):
    exp = Experiment(stop_time_s=1.05, step_size_s=0.1)
    (problem,) = _system(tmp_path, experiment=exp).problems()
    assert "must be a whole number of macro steps of 0.1 s" in problem


def test_system_check_raises_all_problems(tmp_path):
    sys_ = _system(tmp_path, connections=(Connection("x", "y", "z", "u"),))
    with pytest.raises(ConfigurationError) as info:
        sys_.check()
    assert len(info.value.problems) == 2


def test_hmcvt_system_wiring(tmp_path):
    fmus = {m: tmp_path / f"{m}.fmu" for m in ("HmcvtPlant", "FuzzyStartController", "PedalSource")}
    for p in fmus.values():
        p.write_bytes(b"")
    sys_ = hmcvt_system(
        fmus,
        Experiment(stop_time_s=1.0, step_size_s=0.005),
        parameters={"pedal": {"step_opening": 0.5}},
        step_sizes_s={"controller": 0.055},
    )
    assert [c.name for c in sys_.components] == ["pedal", "controller", "plant"]
    assert sys_.connections == STUDY_CONNECTIONS
    assert sys_.component("controller").step_size_s == 0.055
    assert sys_.component("pedal").parameters == {"step_opening": 0.5}
    assert sys_.problems() == []


def test_hmcvt_system_names_missing_fmu(tmp_path):
    with pytest.raises(ConfigurationError, match="no FMU given for HmcvtPlant"):
        hmcvt_system({}, Experiment(1.0, 0.1), parameters={}, step_sizes_s={})
