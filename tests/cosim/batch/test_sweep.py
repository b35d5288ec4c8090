"""Batch studies: study definition, checks, and runs on a real two-worker Dask cluster."""

import os
import signal
import subprocess
import sys
import threading
import time
import types

import numpy as np
import pytest

pytest.importorskip("distributed")

from cosim.batch.cluster import FmuFiles
from cosim.batch.options import BatchOptions
from cosim.batch.scenarios import DEFAULT_PEDAL, METRICS, Scenario, scenario_row
from cosim.batch.sweep import Dimension, SweepSpec, load_study, parse_param, run_sweep
from cosim.batch.table import read_table
from cosim.cli.main import main
from cosim.errors import ConfigurationError, CosimError
from cosim.study.runs import run_start
from cosim.study.settings import StudySettings
from cosim.study.strategies import strategies
from cosim.study.tables import summary_rows
from fuzzy_ctrl.strategies import STRATEGIES

STALL = 600.0  # plant.engine_accessory_torque [N*m] that stalls the engine at t = 1.29 s
LIMIT, REFUSED = "plant.numerics_max_communication_step", 0.001  # every 5 ms step refused
SHORT = StudySettings(stop_time_s=2.0)
LAST, FIRST = STRATEGIES[-1], STRATEGIES[0]  # two strategies of the registry
NAMES = ", ".join(strategies())


# -- the study: dimensions, scenarios, files -------------------------------------------


def test_parse_param_reads_grid_range_list_and_fixed_value():
    grid = parse_param("plant.vehicle_drawbar_force=23000:30000:5")
    assert grid.values == (23000.0, 24750.0, 26500.0, 28250.0, 30000.0)
    sampled = parse_param("plant.vehicle_mass = 5000:7000")
    assert sampled.is_range and (sampled.low, sampled.high) == (5000.0, 7000.0)
    assert parse_param("controller.control_lookup_mode=nearest,bilinear").values == (
        "nearest",
        "bilinear",
    )
    assert parse_param("pedal=0.4") == Dimension("pedal", ("0.4",))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("plant.vehicle_mass", "NAME=LO:HI:N"),
        ("plant.vehicle_mass=5000:7000:1", "N >= 2"),
        ("plant.vehicle_mass=7000:5000:3", "LO < HI"),
        ("plant.vehicle_mass=a:7000", "must be numbers"),
        ("plant.vehicle_mass=7000:5000", "low < high"),
        ("plant.vehicle_mass=1,,2", "empty value"),
        ("vehicle_mass=1", "component.variable"),
    ],
)
def test_parse_param_names_the_bad_text(text, match):
    with pytest.raises(ConfigurationError, match=match):
        parse_param(text)


def test_grid_scenarios_are_every_combination_pedal_first():
    spec = SweepSpec.from_options(
        pedals=[0.3, 0.5], params=["plant.vehicle_mass=5000:7000:3", "plant.engine_inertia=1.5"]
    )
    scenarios = spec.scenarios()
    assert spec.names == ("pedal", "plant.vehicle_mass", "plant.engine_inertia")
    assert [s.parameters() for s in scenarios[:2]] == [
        {"pedal": 0.3, "plant.vehicle_mass": 5000.0, "plant.engine_inertia": 1.5},
        {"pedal": 0.3, "plant.vehicle_mass": 6000.0, "plant.engine_inertia": 1.5},
    ]
    assert [s.pedal for s in scenarios] == [0.3] * 3 + [0.5] * 3
    assert [s.index for s in scenarios] == list(range(6))
    assert isinstance(scenarios[0].overrides[1][1], float)  # "1.5" parsed as the FMU's Real


def test_latin_hypercube_fills_every_stratum_once_and_repeats_with_its_seed():
    ranges = ["plant.vehicle_mass=5000:7000", "plant.vehicle_drawbar_force=20000:30000"]
    spec = SweepSpec.from_options(params=ranges, samples=20, method="lhs", seed=3)
    scenarios = spec.scenarios()
    for name, low, high in (
        ("plant.vehicle_mass", 5000, 7000),
        ("plant.vehicle_drawbar_force", 20000, 30000),
    ):
        x = np.array([s.parameters()[name] for s in scenarios])
        strata = np.floor((x - low) / (high - low) * 20).astype(int)
        assert sorted(strata) == list(range(20))
    assert spec.scenarios() == scenarios
    assert SweepSpec.from_options(params=ranges, samples=20, seed=4).scenarios() != scenarios
    assert {s.pedal for s in scenarios} == {DEFAULT_PEDAL}


def test_samples_are_crossed_with_the_listed_values():
    spec = SweepSpec.from_options(
        pedals=[0.3, 0.6], params=["plant.vehicle_mass=5000:7000"], samples=4, method="random"
    )
    scenarios = spec.scenarios()
    assert len(scenarios) == 8
    masses = [s.parameters()["plant.vehicle_mass"] for s in scenarios]
    assert masses[:4] == masses[4:]  # the same draws at each pedal


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"params": ["plant.vehicle_mass=5000:7000"]}, "give the number of samples"),
        ({"params": ["plant.vehicle_mass=5000:7000:3"], "samples": 5}, "at least one range"),
        ({"params": ["plant.vehicle_mass=1:2"], "samples": 0}, "samples must be"),
    ],
)
def test_spec_refuses_inconsistent_samples(options, match):
    with pytest.raises(ConfigurationError, match=match):
        SweepSpec.from_options(**options)


def test_every_scenario_is_checked_as_the_fmus_check_it():
    spec = SweepSpec.from_options(params=["plant.vehicle_mass=-1000:7000:3"])
    with pytest.raises(ConfigurationError) as err:
        spec.scenarios()
    assert "scenario 0 (pedal=0.5, plant.vehicle_mass=-1000.0)" in str(err.value)
    assert "vehicle_mass" in str(err.value)
    assert "scenario 1" not in str(err.value)  # 3000 kg is a valid mass


STUDY = """
pedal = [0.3, 0.5]
stop_time = 12.0
samples = 3
method = "random"
seed = 7

[parameters]
"plant.vehicle_drawbar_force" = {low = 23000, high = 30000, points = 3}
"plant.vehicle_mass" = {low = 5000, high = 7000}
"controller.control_sample_period" = [0.05, 0.055]
"plant.engine_inertia" = 1.5
"""


def test_study_file_gives_the_scenarios_of_the_same_options(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(STUDY)
    from_file = load_study(path)
    from_options = SweepSpec.from_options(
        pedals=[0.3, 0.5],
        params=[
            "plant.vehicle_drawbar_force=23000:30000:3",
            "plant.vehicle_mass=5000:7000",
            "controller.control_sample_period=0.05,0.055",
            "plant.engine_inertia=1.5",
        ],
        samples=3,
        method="random",
        seed=7,
        stop_time_s=12.0,
    )
    expected = StudySettings.coupled(stop_time_s=12.0)  # batch work: the coupling step
    assert from_file.settings == from_options.settings == expected
    assert from_file.scenarios() == from_options.scenarios()
    assert len(from_file.scenarios()) == 2 * 3 * 2 * 3
    mixed = SweepSpec.from_options(path, pedals=[0.7], samples=2)  # options win
    assert {s.pedal for s in mixed.scenarios()} == {0.7}
    assert len(mixed.scenarios()) == 3 * 2 * 2


def test_strategies_by_name_are_the_dimension_of_the_controller_parameter(tmp_path):
    names = [LAST.name, FIRST.name, LAST.name]
    by_name = SweepSpec.from_options(pedals=[0.4], strategies=names)
    codes = f"controller.control_strategy={int(LAST.code)},{int(FIRST.code)}"
    by_code = SweepSpec.from_options(pedals=[0.4], params=[codes])
    assert by_name.scenarios() == by_code.scenarios()
    assert [dict(s.overrides) for s in by_name.scenarios()] == [
        {"controller.control_strategy": int(LAST.code)},
        {"controller.control_strategy": int(FIRST.code)},
    ]
    path = tmp_path / "study.toml"
    path.write_text(f'pedal = [0.4]\nstrategy = ["{LAST.name}", "{FIRST.name}"]\n')
    assert load_study(path).scenarios() == by_name.scenarios()
    with pytest.raises(ConfigurationError, match="give the strategy once"):
        SweepSpec.from_options(strategies=[LAST.name], params=["controller.control_strategy=1"])


def test_unknown_strategy_option_exits_2_naming_the_choices(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["sweep", "--strategy", FIRST.name, "bang-bang"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    choices = ", ".join(repr(name) for name in strategies())
    assert f"invalid choice: 'bang-bang' (choose from {choices})" in err


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("pedal = [0.3\n", "not valid TOML"),
        (f'strategy = ["{FIRST.name}", "bang-bang"]\n', f"strategy must be one of {NAMES}"),
        (
            f'strategy = ["{LAST.name}"]\n[parameters]\n"controller.control_strategy" = [1]\n',
            "give the strategy once",
        ),
        ("pedals = [0.3]\n", "unknown key 'pedals'"),
        ('[parameters]\n"plant.vehicle_mass" = {low = 1}\n', "takes low, high"),
        ('[parameters]\n"plant.vehicle_mass" = []\n', "empty list"),
        ('[parameters]\n"plant.nothing" = 3.0\n', "has no parameter 'nothing'"),
        ('method = "sobol"\n', "method must be one of random, lhs"),
        ("stop_time = -1.0\n", "stop time must be"),
    ],
)
def test_bad_study_file_exits_2_naming_the_problem(tmp_path, capsys, text, match):
    path = tmp_path / "study.toml"
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "s.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt sweep: error: ") and len(err.splitlines()) == 1
    assert match in err
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--param", "plant.no_such=1:2:3"], "plant has no parameter 'no_such'"),
        (["--param", "plant.vehicle_mass=heavy"], "vehicle_mass takes a number [kg], got 'heavy'"),
        (["--param", "plant.vehicle_mass=-5:10:3"], "vehicle_mass must be within"),
        (["--param", "plant.vehicle_mass=5:10"], "give the number of samples"),
        (["--param", "pedal=0.5:1.5:3"], "pedal opening must be within [0, 1], got 1.5"),
        (["--param", "pedal=0.5", "--pedal", "0.3"], "give the pedal once"),
        (["--pedal", "0.5", "--out", "x.txt"], "must end in .csv or .parquet"),
        (["--pedal", "0.5", "--workers", "0"], "workers must be an integer >= 1"),
        (["--samples", "3"], "at least one range"),
    ],
)
def test_bad_param_exits_2_naming_the_value(tmp_path, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    assert main(["sweep", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt sweep: error: ") and len(err.splitlines()) == 1
    assert match in err
    assert not (tmp_path / "results").exists()


def test_an_error_of_many_scenarios_is_reported_once_with_their_count(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["sweep", "--param", "plant.vehicle_mas=5000:9000:10", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.count("has no parameter 'vehicle_mas'") == 1, err
    assert err.rstrip().endswith("(10 scenarios: 0-9)") and len(err) < 200
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--stop-time", "0.0123", "--step", "0.005"], "whole number of macro steps"),
        (
            ["--param", "controller.control_sample_period=0.05,0.0523", "--step", "0.005"],
            "must divide the macro",
        ),
        (["--param", "controller.control_sample_period=0.05,0.0523"], "no coupling step"),
    ],
)
def test_runs_the_master_would_refuse_exit_2_before_any_run(
    built_fmus, tmp_path, capsys, args, match
):
    fmu_dir = str(built_fmus["HmcvtPlant"].parent)
    out = tmp_path / "s.csv"
    assert main(["sweep", *args, "--fmu-dir", fmu_dir, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt sweep: error: ") and match in err
    assert not out.exists()


EXTRAS = ("dask", "distributed", "pandas", "SALib", "tqdm", "pyarrow", "optuna")


def test_the_help_and_the_other_commands_import_no_optional_extra():
    code = (
        "import sys\nfrom cosim.cli.main import main\n"
        "for argv in (['--help'], ['table', '--csv']):\n"
        "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
        f"print(sorted(m for m in {EXTRAS!r} if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.splitlines()[-1] == "[]"


@pytest.mark.parametrize(
    ("argv", "missing"),
    [
        (["sweep", "--pedal", "0.5"], "distributed"),
        (["sensitivity", "--param", "pedal=0.3:0.7", "--samples", "4"], "distributed"),
        (["sensitivity", "--param", "pedal=0.3:0.7", "--samples", "4"], "SALib"),
    ],
)
def test_without_the_sweep_extra_a_batch_exits_2_saying_what_to_install(tmp_path, argv, missing):
    code = (
        f"import sys; sys.modules[{missing!r}] = None  # as if not installed\n"
        "from cosim.cli.main import main; sys.exit(main(sys.argv[1:]))"
    )
    command = [sys.executable, "-c", code, *argv, "--out", str(tmp_path / "s.csv")]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, check=False)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        f"hmcvt {argv[0]}: error: this needs the sweep extra (missing: {missing}): "
        "pip install 'hmcvt-cosim[sweep]'"
    ]
    assert list(tmp_path.iterdir()) == []


# -- runs on a real two-worker LocalCluster -------------------------------------------


def _serial_metrics(fmus, scenario, settings):
    result = run_start(fmus, scenario.pedal, settings, overrides=dict(scenario.overrides))
    row = summary_rows([result.metrics])[0]
    return [np.nan if row[k] is None else row[k] for k in METRICS]


@pytest.mark.integration
def test_sweep_on_two_workers_equals_serial_runs_and_records_failures(
    built_fmus, dask_cluster, tmp_path
):
    fmu_dir = built_fmus["HmcvtPlant"].parent
    spec = SweepSpec.from_options(
        pedals=[0.5, 0.75],
        params=[f"plant.engine_accessory_torque=15,{STALL}", f"{LIMIT}=600,{REFUSED}"],
        stop_time_s=SHORT.stop_time_s,
    )
    out = tmp_path / "sweep.parquet"
    table = run_sweep(spec, BatchOptions(fmu_dir=fmu_dir, scheduler=dask_cluster, out=out))
    assert list(table["scenario"]) == list(range(8))
    failed = table[LIMIT] == REFUSED
    assert table.loc[failed, "error"].str.contains(f"exceeds {LIMIT.partition('.')[2]}").all()
    assert table.loc[failed, list(METRICS)].isna().all().all()
    assert (table.loc[~failed, "error"] == "").all()
    stalled = ~failed & (table["plant.engine_accessory_torque"] == STALL)
    assert (table.loc[stalled, "stalled"] == 1.0).all()  # an outcome: a row with metrics
    assert table.loc[stalled, "stall_time_s"].between(0.0, SHORT.stop_time_s).all()
    assert (table.loc[~failed & ~stalled, "stalled"] == 0.0).all()
    for scenario in spec.scenarios():
        if dict(scenario.overrides)[LIMIT] == REFUSED:
            continue
        got = table.loc[scenario.index, list(METRICS)].to_numpy(dtype=float)
        np.testing.assert_array_equal(got, _serial_metrics(built_fmus, scenario, spec.settings))
    import pandas as pd

    pd.testing.assert_frame_equal(read_table(out), table)
    pd.testing.assert_frame_equal(read_table(out.with_suffix(".csv")), table)
    fresh = run_sweep(spec, BatchOptions(fmu_dir=fmu_dir, scheduler=dask_cluster, reuse=False))
    from distributed import Client

    with Client(dask_cluster) as client:  # the study's FMUs and instances are gone after it
        left = client.run(lambda dask_worker: [n for n in dask_worker.plugins if "hmcvt" in n])
    assert all(names == [] for names in left.values())
    pd.testing.assert_frame_equal(
        fresh.drop(columns="wall_time_s"), table.drop(columns="wall_time_s")
    )


@pytest.mark.integration
def test_failed_scenarios_exit_1_each_error_once_unless_failures_are_allowed(
    built_fmus, dask_cluster, tmp_path, capsys
):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--pedal", "0.3", "0.5", "0.7", "--param", f"{LIMIT}=600,{REFUSED}"]
    argv += ["--stop-time", "0.5", "--scheduler", dask_cluster, "--no-progress"]
    argv += ["--fmu-dir", str(built_fmus["HmcvtPlant"].parent), "--out", str(out)]
    assert main(argv) == 1
    captured = capsys.readouterr()
    summary = captured.out.splitlines()[-1]
    assert summary.startswith("6 scenarios: 6 run") and ", 3 failed (see the error" in summary
    (line,) = captured.err.splitlines()  # the same error of three scenarios: once
    assert line.startswith("hmcvt sweep: 3 scenarios failed: CosimStepError: component 'plant'")
    assert f"exceeds {LIMIT.partition('.')[2]} = {REFUSED} s" in line
    assert main([*argv, "--resume", "--allow-failures"]) == 0
    assert ", 3 failed" in capsys.readouterr().out


@pytest.mark.integration
def test_killing_a_worker_mid_sweep_loses_no_scenario(built_fmus, dask_cluster, tmp_path):
    from distributed import Client

    spec = SweepSpec.from_options(params=["plant.vehicle_mass=5000:7000:8"], stop_time_s=4.0)
    out = tmp_path / "sweep.csv"
    with Client(dask_cluster) as client:
        before = client.run(os.getpid)

        def kill_one_worker_after_the_first_row():
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                if out.exists() and out.read_text().count("\n") >= 2:
                    os.kill(min(before.values()), signal.SIGKILL)
                    return
                time.sleep(0.01)

        killer = threading.Thread(target=kill_one_worker_after_the_first_row)
        killer.start()
        fmu_dir = built_fmus["HmcvtPlant"].parent
        table = run_sweep(spec, BatchOptions(fmu_dir=fmu_dir, scheduler=dask_cluster, out=out))
        killer.join()
        client.wait_for_workers(2, timeout=60)
        after = client.run(os.getpid)
    assert min(before.values()) not in after.values()  # that worker did die
    assert list(table["scenario"]) == list(range(8))
    assert (table["error"] == "").all()
    drops = table["engine_speed_drop_rpm"].to_numpy()
    assert np.all(np.diff(drops) > 0)  # heavier, larger drop: every run is a real run
    assert len(out.read_text().splitlines()) == 1 + 8


def test_worker_files_outlive_a_teardown_until_the_run_on_loan_ends(built_fmus, tmp_path):
    # Dask cancels a running scenario without stopping its thread; the study's unregister
    # then tears the plugin down: the run must keep its FMU instances and files
    files = FmuFiles(built_fmus)
    files.setup(types.SimpleNamespace(local_directory=str(tmp_path)))
    with files.lease(reuse=True) as pool:
        first = scenario_row(Scenario(0, 0.5), SHORT, files.paths, pool)
        files.teardown(None)
        assert files.folder.is_dir()
        again = scenario_row(Scenario(1, 0.5), SHORT, files.paths, pool)
    assert first["error"] == again["error"] == "" and pool.resets == 3
    assert not files.folder.exists()
    with pytest.raises(CosimError, match="closed"):
        pool.simulate(None)
    with pytest.raises(CosimError, match="removed from this worker"):
        files.lease(reuse=True).__enter__()


@pytest.mark.integration
def test_resume_after_ctrl_c_completes_without_repeating_work(built_fmus, tmp_path):
    out = tmp_path / "sweep.csv"
    command = [
        *(sys.executable, "-c", "import sys; from cosim.cli.main import main; sys.exit(main())"),
        *("sweep", "--param", "plant.vehicle_mass=5000:7000:10", "--stop-time", "4"),
        *("--workers", "2", "--fmu-dir", str(built_fmus["HmcvtPlant"].parent), "--out", str(out)),
    ]
    first = subprocess.Popen(
        command, start_new_session=True, stderr=subprocess.PIPE, text=True, cwd=tmp_path
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and first.poll() is None:
        if out.exists() and out.read_text().count("\n") >= 3:
            break
        time.sleep(0.01)
    os.killpg(first.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = first.communicate(timeout=60)
    assert first.returncode == 130, err
    assert "interrupted:" in err and "--resume" in err
    assert "Traceback" not in err  # neither this process nor its workers
    kept = out.read_text()
    done = len(kept.splitlines()) - 1
    assert 2 <= done < 10
    second = subprocess.run([*command, "--resume"], capture_output=True, text=True, cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert f"{10 - done} run" in second.stdout and f"{done} found in the output" in second.stdout
    text = out.read_text()
    assert text.startswith(kept)  # the finished rows are kept as they were
    table = read_table(out)
    assert sorted(table["scenario"]) == list(range(10))  # each once: nothing repeated
    assert (table["error"] == "").all()


@pytest.mark.integration
def test_sweep_example_writes_its_table_and_figures(built_fmus, dask_cluster, tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[3] / "examples" / "sweep_drawbar.py"
    spec = importlib.util.spec_from_file_location("example_sweep_drawbar", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    fmu_dir = str(built_fmus["HmcvtPlant"].parent)
    argv = ["--fmu-dir", fmu_dir, "--out", str(tmp_path), "--stop-time", "1"]
    assert example.main([*argv, "--scheduler", dask_cluster]) == 0
    assert "21 starts, 0 failed" in capsys.readouterr().out
    assert len(read_table(tmp_path / "sweep_drawbar.csv")) == 21
    for stem in ("drop", "start"):
        assert (tmp_path / f"sweep_drawbar_{stem}.png").stat().st_size > 0
