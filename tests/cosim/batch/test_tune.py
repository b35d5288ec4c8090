"""`hmcvt tune`: the objectives, the front, the compromise, a small study on Dask, resume."""

import json
import math
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from cosim.batch.tune import (
    DEFAULT_CASES,
    OBJECTIVES,
    TuneCase,
    TuneSpec,
    defaults,
    load_cases,
    objectives,
    suggest,
)
from cosim.batch.tune_report import compromise, pareto_front
from cosim.errors import ConfigurationError
from fuzzy_ctrl.params import default_controller_params, params_to_flat
from fuzzy_ctrl.strategies import STRATEGIES, Tunable

pd = pytest.importorskip("pandas")


def test_the_default_set_is_27_cases_with_the_papers_target():
    spec = TuneSpec("fuzzy")
    assert len(spec.cases) == len(DEFAULT_CASES) == 27
    assert sum(c.nominal for c in spec.cases) == 3
    assert spec.target_s(0.25) == 21.0 and spec.target_s(0.625) == pytest.approx(9.0)
    assert spec.settings.until == "complete" and spec.settings.step_size_s == "coupling"
    case = TuneCase(0.5, 1.1, 0.8).overrides()
    assert case["plant.vehicle_drawbar_force"] == pytest.approx(1.1 * 26500.0)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"strategy": "bang-bang"}, "strategy must be one of fuzzy, ramp, pi"),
        ({"cases": (TuneCase(0.5, 1.1),)}, r"nominal case .* missing: \[0.5\]"),
        ({"population": 1}, "population must be an integer >= 2"),
        ({"target": ((0.5, 0.0),)}, "target start times must be > 0 s"),
    ],
)
def test_a_bad_spec_is_refused_naming_the_value(change, match):
    with pytest.raises(ConfigurationError, match=match):
        TuneSpec(**{"strategy": "fuzzy", **change})


def test_scenario_file_sets_the_grid_target_and_limit(tmp_path):
    path = tmp_path / "cases.toml"
    path.write_text(
        "pedal = [0.3, 0.6]\nmass = [1.0, 1.2]\ntarget = [[0.3, 18.0], [0.6, 9.0]]\n"
        "stop_time = 45.0\npopulation = 4\n"
    )
    spec = TuneSpec("pi", **load_cases(path))
    assert [(c.pedal, c.mass_factor) for c in spec.cases] == [
        (0.3, 1.0),
        (0.3, 1.2),
        (0.6, 1.0),
        (0.6, 1.2),
    ]
    assert spec.target_s(0.45) == pytest.approx(13.5) and spec.settings.stop_time_s == 45.0
    path.write_text("pedals = [0.3]\n")
    with pytest.raises(ConfigurationError, match="unknown key 'pedals'"):
        load_cases(path)


def test_scenario_file_sets_parameters_every_case_runs_with(tmp_path):
    path = tmp_path / "cases.toml"
    path.write_text("[set.plant]\nvehicle_draft_rise_force = 6000.0\n")
    spec = TuneSpec("fuzzy", **load_cases(path))
    assert spec.overrides == (("plant.vehicle_draft_rise_force", 6000.0),)
    path.write_text("[set.plant]\nvehicle_draft_force = 6000.0\n")
    with pytest.raises(ConfigurationError, match="vehicle_draft_force"):
        TuneSpec("fuzzy", **load_cases(path))
    path.write_text("set = 3\n")
    with pytest.raises(ConfigurationError, match="set must hold a table per component"):
        load_cases(path)


class _Trial:
    """A stand-in for an optuna trial: draws the midpoint (a grid: the point below it)."""

    def suggest_float(self, name, low, high, *, log=False, step=None):
        mid = math.sqrt(low * high) if log else 0.5 * (low + high)
        return low + step * math.floor((mid - low) / step) if step else mid


def test_suggest_keeps_ordered_parameters_ordered_and_within_bounds():
    for law in STRATEGIES:
        values = suggest(_Trial(), law)
        assert set(values) == {t.name for t in law.tunable}
        for t in law.tunable:
            base = values[t.above] if t.above else 0.0
            assert t.low <= values[t.name] - base <= t.high, t.name
    fuzzy = suggest(_Trial(), STRATEGIES[0])
    assert fuzzy["reference_load_fraction_max"] >= fuzzy["reference_load_fraction_min"]
    assert round(fuzzy["control_sample_period"] / 0.005, 9).is_integer()
    assert Tunable("x", 1.0, 2.0).log is False


def test_the_hand_calibration_is_within_every_strategys_bounds():
    """The first trial of a new study is the defaults: they must be drawable."""
    for law in STRATEGIES:
        for t in law.tunable:
            value = defaults(law)[t.name]
            assert t.low <= value <= t.high, (law.name, t.name, value)
            if t.step:
                assert round((value - t.low) / t.step, 9).is_integer()


def _rows(times, drops, jerks, complete=None):
    n = len(times)
    return pd.DataFrame(
        {
            "start_time_s": times,
            "engine_speed_drop_rpm": drops,
            "max_jerk_mps3": jerks,
            "start_complete": [1.0] * n if complete is None else complete,
            "stalled": [0.0] * n,
            "error": [""] * n,
        }
    )


def test_objectives_against_hand_computed_values():
    cases = (TuneCase(0.25), TuneCase(0.25, 1.1), TuneCase(0.75), TuneCase(0.75, 1.1))
    spec = TuneSpec("ramp", cases=cases)
    rows = _rows([23.1, 25.41, 7.0, 7.7], [100.0, 120.0, 200.0, 250.0], [1.0, 2.0, 3.0, 4.0])
    values, failed = objectives(rows, spec)
    errors = [(23.1 - 21.0) / 21.0, 0.0]
    assert values[0] == pytest.approx(math.sqrt(np.mean(np.square(errors))))
    assert values[1] == pytest.approx(0.1)  # (25.41 - 23.1) / 23.1 and (7.7 - 7) / 7
    assert values[2:] == (250.0, 4.0) and failed == 0
    values, failed = objectives(
        _rows([23.1, None, 7.0, 7.7], [1, 2, 3, 4], [1, 1, 1, 1], complete=[1.0, 0.0, 1.0, 1.0]),
        spec,
    )
    assert failed == 1 and values[1] == pytest.approx((60.0 - 23.1) / 23.1)  # the limit counts


def test_pareto_front_and_compromise_against_brute_force():
    rng = np.random.default_rng(3)
    scores = rng.random((40, 4))
    front = set(pareto_front(scores))
    for i, row in enumerate(scores):
        dominated = any(
            np.all(other <= row) and np.any(other < row) for j, other in enumerate(scores) if j != i
        )
        assert (i in front) == (not dominated)
    pts = np.array([[0.0, 1.0], [1.0, 0.0], [0.4, 0.4]])
    assert compromise(pts) == 2 and len(OBJECTIVES) == 4


def test_the_compromise_meets_the_start_time_target_first():
    """A 2 % better drop does not buy a 32 % start-time error (the fuzzy front measured)."""
    front = np.array(
        [[0.038, 0.10, 351.7, 6.5], [0.322, 0.05, 343.8, 5.3], [0.11, 0.03, 357.1, 7.2]]
    )
    assert compromise(front) == 1  # closest to the ideal point with every objective scaled
    assert compromise(front, max_start_error=0.05) == 0
    assert compromise(front, max_start_error=0.2) == 0  # of rows 0 and 2, scaled between them
    assert compromise(front, max_start_error=0.01) == 1  # none meets it: the whole front
    with pytest.raises(ConfigurationError, match="max_start_error must be a number >= 0"):
        TuneSpec("fuzzy", max_start_error=-1.0)


@pytest.mark.integration
def test_a_small_tuning_writes_its_front_and_the_chosen_parameters_reproduce(
    built_fmus, dask_cluster, tmp_path, capsys
):
    pytest.importorskip("optuna")
    from cosim.cli.main import main
    from cosim.study.overrides import read_overrides
    from cosim.study.runs import run_start

    fmu_dir = str(built_fmus["HmcvtPlant"].parent)
    cases = tmp_path / "cases.toml"
    cases.write_text("pedal = [0.5, 0.75]\ndrawbar = [1.0, 1.1]\npopulation = 2\nseed = 5\n")
    argv = ["tune", "--strategy", "ramp", "--trials", "4", "--out", str(tmp_path / "t")]
    argv += ["--cases", str(cases), "--scheduler", dask_cluster, "--fmu-dir", fmu_dir, "--json"]
    assert main(argv) == 0
    got = json.loads(capsys.readouterr().out)
    assert set(got) == {
        "schema_version",
        "strategy",
        "pareto",
        "chosen",
        "parameter_file",
        "trials",
        "seconds",
    }
    assert got["trials"] == 4 and got["pareto"] and got["chosen"] in got["pareto"]
    parameter_file = Path(got["parameter_file"])
    assert parameter_file.is_absolute() and parameter_file.is_file()
    values = read_overrides(parameter_file)
    assert values["controller.control_strategy"] == "1"
    # the independent check: the chosen parameters, run again on their own, give its objectives
    spec = TuneSpec("ramp", **load_cases(cases))
    rows = []
    for case in spec.cases:
        m = run_start(
            built_fmus, case.pedal, spec.settings, overrides={**values, **case.overrides()}
        )
        rows.append(
            {
                "start_time_s": m.metrics.start_time_s,
                "engine_speed_drop_rpm": m.metrics.display()["engine_speed_drop_rpm"],
                "max_jerk_mps3": m.metrics.max_jerk_mps3,
                "start_complete": float(m.metrics.start_complete),
                "stalled": float(m.metrics.stalled),
                "error": "",
            }
        )
    again, failed = objectives(pd.DataFrame(rows), spec)
    assert failed == 0
    assert list(again) == pytest.approx(
        [got["chosen"]["objectives"][k] for k in OBJECTIVES], rel=1e-12
    )
    ssv = ET.parse(tmp_path / "t" / "chosen.ssv").getroot()
    names = [p.get("name") for p in ssv.iter() if p.tag.endswith("}Parameter")]
    assert names == list(values)
    assert (tmp_path / "t" / "pareto.png").stat().st_size > 1000
    # resume: 2 more trials, the first 4 kept
    assert main([*argv[:4], "6", *argv[5:]]) == 0
    more = json.loads(capsys.readouterr().out)
    assert more["trials"] == 6
    lines = (tmp_path / "t" / "trials.csv").read_text().splitlines()
    assert len(lines) == 1 + 6 and lines[0].startswith("trial,ramp_rate_pedal_25,")
    first = [float(x) for x in lines[1].split(",")[1:4]]  # trial 0: the defaults
    flat = params_to_flat(default_controller_params())
    assert first == pytest.approx([flat[f"ramp_rate_pedal_{p}"] for p in (25, 50, 75)], rel=1e-12)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('pedal = "half"\n', "pedal must be a list"),
        ("pedal = [1.5]\n", r"pedal must be within \[0, 1\], got 1.5"),
        ("drawbar = [0.0]\n", "drawbar_factor must be a number > 0, got 0.0"),
        ('mass = ["x"]\n', "mass_factor must be a number > 0, got 'x'"),
        ("target = [[0.5]]\n", r"target must be a list of \[pedal, start time s\] pairs"),
        ("pedal = [0.5\n", "not valid TOML"),
    ],
)
def test_a_bad_scenario_file_is_one_clear_error(tmp_path, text, match):
    path = tmp_path / "cases.toml"
    path.write_text(text)
    with pytest.raises(ConfigurationError, match=match):
        TuneSpec("fuzzy", **load_cases(path))
    with pytest.raises(ConfigurationError, match="cannot read the scenario file"):
        load_cases(tmp_path / "missing.toml")


@pytest.mark.integration
def test_a_tuning_interrupted_mid_generation_resumes_to_the_trials_asked(
    built_fmus, dask_cluster, tmp_path
):
    """Trials asked but never told (Ctrl-C during a generation) are failed, not counted."""
    optuna = pytest.importorskip("optuna")
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    from cosim.batch.options import BatchOptions
    from cosim.batch.tune import run_tuning

    out = tmp_path / "t"
    out.mkdir()
    storage = JournalStorage(JournalFileBackend(str(out / "study.journal")))
    study = optuna.create_study(
        study_name="hmcvt-tune-ramp", storage=storage, directions=["minimize"] * 4
    )
    study.ask()  # the interrupted run's trial: RUNNING forever
    spec = TuneSpec("ramp", cases=(TuneCase(0.75),), population=2)
    options = BatchOptions(fmu_dir=built_fmus["HmcvtPlant"].parent, scheduler=dask_cluster)
    result = run_tuning(spec, 2, out, options)
    assert len(result.trials) == 2 and result.chosen is not None
    states = [
        t.state for t in optuna.load_study(study_name="hmcvt-tune-ramp", storage=storage).trials
    ]
    assert states.count(optuna.trial.TrialState.FAIL) == 1
    assert result.trials[0]["parameters"]["ramp_rate_pedal_25"] == 0.0516  # the defaults
    other = TuneSpec("ramp", cases=(TuneCase(0.5),), population=2)
    with pytest.raises(ConfigurationError, match="trials scored on other cases"):
        run_tuning(other, 4, out, options)


def test_a_folder_another_process_tunes_is_refused(tmp_path):
    """Two tuners on one journal fail each other's trials: the second is refused at once."""
    pytest.importorskip("optuna")
    from cosim.batch.tune import run_tuning
    from hmcvt_ports.files import held_lock

    out = tmp_path / "t"
    out.mkdir()
    with held_lock(out / "study.lock") as mine:  # as the other process holds it
        assert mine
        with pytest.raises(ConfigurationError, match=r"t is being tuned by another process"):
            run_tuning(TuneSpec("ramp", cases=(TuneCase(0.5),), population=2), 2, out)
    assert not (out / "study.journal").exists()
    with held_lock(out / "study.lock") as again:  # released
        assert again
