"""``resources/start_values.json``: start values an FMU copy takes at instantiation."""

import json

import pytest

from fmus._core import START_VALUES_FILE
from fmus.models import adapter_class


def _instance(tmp_path, values, fmi=2):
    if values is not None:
        text = values if isinstance(values, str) else json.dumps(values)
        (tmp_path / START_VALUES_FILE).write_text(text)
    return adapter_class("PedalSource", fmi)(instance_name="copy", resources=str(tmp_path))


def _starts(fmu) -> dict[str, str]:
    """Start values of the modelDescription the instance writes (FMI 2.0 or 3.0 layout)."""
    variables = fmu.to_xml().find("ModelVariables")
    return {v.get("name"): (v[0] if len(v) else v).get("start") for v in variables}


def _pedal_after_one_step(fmu) -> float:
    vr = {v.get("name"): int(v.get("valueReference")) for v in fmu.to_xml().iter("ScalarVariable")}
    fmu.setup_experiment(0.0)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    assert fmu.do_step(0.0, 0.01) is True
    return fmu.get_real([vr["pedal"]])[0]


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_file_replaces_the_declared_start_values(tmp_path, fmi):
    fmu = _instance(tmp_path, {"step_opening": 0.25, "profile": 2, "step_time": 1.5}, fmi)
    starts, plain = _starts(fmu), _starts(adapter_class("PedalSource", fmi)(instance_name="p"))
    assert (starts["step_opening"], starts["profile"], starts["step_time"]) == ("0.25", "2", "1.5")
    changed = {n for n in starts if starts[n] != plain[n]}
    assert changed == {"step_opening", "profile", "step_time"} and fmu.log_queue == []


def test_the_fmu_runs_with_the_file_values(tmp_path):
    plain = adapter_class("PedalSource")(instance_name="plain")
    copy = _instance(tmp_path, {"step_opening": 0.25, "step_time": 0.0, "profile": 0})
    assert _pedal_after_one_step(copy) == 0.25 != _pedal_after_one_step(plain)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"nope": 1.0}, "start_values.json: nope: no such variable"),
        ({"step_opening": 2.0}, "step_opening"),
        ("[1, 2]", "start_values.json unreadable: not a JSON object"),
        ("{broken", "start_values.json unreadable: Expecting property name"),
    ],
)
def test_a_bad_file_is_logged_and_the_steps_are_discarded(tmp_path, values, message):
    fmu = _instance(tmp_path, values)
    assert any(message in m.msg for m in fmu.log_queue), [m.msg for m in fmu.log_queue]
    fmu.setup_experiment(0.0)
    fmu.enter_initialization_mode()
    fmu.exit_initialization_mode()
    assert fmu.do_step(0.0, 0.01) is False
