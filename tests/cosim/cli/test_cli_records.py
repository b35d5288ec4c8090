"""What a result says about itself: provenance, schema_version, pedal profile, file modes."""

import json
import os
import re
import shutil
import stat
import subprocess
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.engine.system import CONTROLLER, STUDY_INSTANCES, Experiment, hmcvt_system
from cosim.study.metrics import StartMetrics
from cosim.study.profiles import profile_tag, study_step
from cosim.study.provenance import ENVIRONMENT_KEYS, _commit, environment, provenance
from cosim.study.report import run_file_name
from cosim.study.results import ResultsFolder
from cosim.study.tables import JSON_SCHEMA_VERSION, comparison_table, json_rows, summary_rows
from fmus.keys import BUILD_INFO_ARCNAME
from hmcvt_plant.driver import RAMP, TIP_IN, PedalParams, profile_parameters
from hmcvt_ports.files import new_temporary, replace_atomically

ROOT = Path(__file__).resolve().parents[3]
DOC = ROOT / "docs" / "cosim.md"
SHORT = ["--stop-time", "2", "--no-plots"]


def _system(folder: Path, period_s: float = 0.06):
    fmus = {model: folder / f"{model}.fmu" for model in STUDY_INSTANCES.values()}
    experiment = Experiment(stop_time_s=30.0, step_size_s=0.005)
    return hmcvt_system(fmus, experiment, parameters={}, step_sizes_s={CONTROLLER: period_s})


def _metrics(pedal: float, params: PedalParams) -> StartMetrics:
    from hmcvt_plant.driver import PROFILE_NAMES

    nan = dict.fromkeys(("start_time_s", "engine_speed_before_rad_s", "sigma_full_time_s"), 1.0)
    nan |= dict.fromkeys(("min_engine_speed_rad_s", "engine_speed_drop_rad_s"), 1.0)
    nan |= dict.fromkeys(("max_jerk_mps3", "max_pressure_difference_pa", "hm0_end_time_s"), 1.0)
    return StartMetrics(
        pedal=pedal,
        pedal_profile=PROFILE_NAMES[params.profile],
        pedal_profile_parameters=profile_parameters(params),
        **nan,
    )


# -- the keys of --json, one table in docs/cosim.md -------------------------------------


def test_json_keys_table_in_docs_lists_every_key_of_a_row_in_order(tmp_path):
    text = DOC.read_text()
    table = text[text.index("<!-- json-keys: begin -->") : text.index("<!-- json-keys: end -->")]
    documented = re.findall(r"^\| `([a-z_0-9.]+)` \|", table, flags=re.MULTILINE)
    recording = np.zeros(3, dtype=[("time", float), ("controller.intention", float)])
    recording["time"], recording["controller.intention"] = (0.0, 0.06, 0.12), (0.0, 4.0, 4.0)
    metrics, made = [_metrics(0.5, study_step(0.5))], [provenance(_system(tmp_path))]
    (row,) = json_rows(metrics, made, [recording])
    assert row["intention"] == {"time_s": [0.0, 0.06, 0.12], "value": [0.0, 4.0, 4.0]}
    assert list(row)[-2:] == ["intention", "provenance"]
    assert documented == [*row, *(f"provenance.{k}" for k in row["provenance"])]
    (plain,) = json_rows(metrics, made)  # without the recording: no series
    assert list(plain) == [k for k in row if k != "intention"]
    assert row["schema_version"] == JSON_SCHEMA_VERSION == 3
    assert f"now {JSON_SCHEMA_VERSION}" in table


# -- provenance -------------------------------------------------------------------------


def _fake_fmu(path: Path, key: str) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr(BUILD_INFO_ARCNAME, json.dumps({"build_key": key, "fmi_version": 2}))


def test_provenance_names_the_machine_the_fmus_and_every_step(tmp_path):
    import platform

    import numpy

    made = provenance(_system(tmp_path, period_s=0.05))
    assert made["fmu_build_key"] is None  # no FMU files there
    assert made["step_size_s"] == 0.005 and made["controller_step_size_s"] == 0.05
    assert made["pedal_step_size_s"] == made["plant_step_size_s"] == 0.005
    assert {k: made[k] for k in ENVIRONMENT_KEYS} == environment()
    assert made["python"] == platform.python_version() and made["numpy"] == numpy.__version__
    assert made["cpu"] and made["hmcvt_version"]
    for model in STUDY_INSTANCES.values():
        _fake_fmu(tmp_path / f"{model}.fmu", "k1")
    assert provenance(_system(tmp_path))["fmu_build_key"] == "k1"
    os.utime(tmp_path / "HmcvtPlant.fmu", ns=(0, 0))  # a new file version is read again
    _fake_fmu(tmp_path / "HmcvtPlant.fmu", "k2")
    assert provenance(_system(tmp_path))["fmu_build_key"] == "pedal=k1; controller=k1; plant=k2"


def _git(folder: Path, *argv: str) -> str:
    env = {
        **os.environ,
        "GIT_AUTHOR_NAME": "t",
        "GIT_AUTHOR_EMAIL": "t@t",
        "GIT_COMMITTER_NAME": "t",
    }
    env["GIT_COMMITTER_EMAIL"] = "t@t"
    done = subprocess.run(
        ["git", "-C", str(folder), *argv], capture_output=True, text=True, env=env, check=True
    )
    return done.stdout.strip()


def test_commit_is_git_describe_of_a_checkout_and_none_elsewhere(tmp_path, monkeypatch):
    if shutil.which("git") is None:
        pytest.fail("git is needed to test the commit of the provenance")
    repo = tmp_path / "repo"
    repo.mkdir()
    assert _commit(repo) is None  # not a checkout
    _git(repo, "init", "-q")
    (repo / "a.txt").write_text("1")
    _git(repo, "add", "a.txt")
    _git(repo, "commit", "-q", "-m", "one")
    head = _git(repo, "rev-parse", "--short", "HEAD")
    assert _commit(repo) == head
    (repo / "a.txt").write_text("2")
    assert _commit(repo) == f"{head}-dirty"
    _git(repo, "tag", "v9.9")
    assert _commit(repo) == "v9.9-dirty"
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # no git: unknown, not an error
    assert _commit(repo) is None


# -- files keep the user's umask ---------------------------------------------------------


@pytest.mark.parametrize(
    ("mask", "file_mode", "dir_mode"), [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)]
)
def test_written_files_have_the_mode_of_the_users_umask(tmp_path, umask, mask, file_mode, dir_mode):
    umask(mask)
    replace_atomically(tmp_path / "a.txt", lambda p: p.write_text("x"))
    folder = ResultsFolder(tmp_path / "results")
    folder.write_json("b.json", {})
    folder.commit()
    written = [tmp_path / "a.txt", folder.path / "b.json", folder.path / "manifest.json"]
    for path in written:
        assert stat.S_IMODE(path.stat().st_mode) == file_mode, path
    made = new_temporary(tmp_path, ".staging-", directory=True)
    assert made.is_dir() and stat.S_IMODE(made.stat().st_mode) == dir_mode
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([made.name, "a.txt", "results"])


# -- the pedal profile is named ---------------------------------------------------------


def test_profile_tag_names_every_profile_but_the_studys_step():
    ramp = PedalParams(profile=RAMP)
    assert profile_tag(0.5, "step", profile_parameters(study_step(0.5))) == ""
    assert profile_tag(0.5, "", {}) == ""  # unknown: as before
    assert profile_tag(0.5, "ramp", profile_parameters(ramp)) == "ramp0to60"
    tipin = profile_parameters(PedalParams(profile=TIP_IN))
    assert profile_tag(0.5, "tipin", tipin) == "tipin0to80to50"
    pwl = profile_parameters(PedalParams(profile=2, pwl_points=4))
    assert profile_tag(0.5, "pwl", pwl) == "pwl0to0to50to50"
    other = profile_parameters(replace(study_step(0.5), step_opening=0.6))
    assert profile_tag(0.5, "step", other) == "step0to60"
    later = profile_parameters(replace(study_step(0.5), step_time=1.0))
    assert profile_tag(0.5, "step", later) == "step0to50"  # not the study's step either
    assert run_file_name(0.5) == "start_pedal50.csv"
    assert run_file_name(0.331, "ramp0to60") == "start_pedal33.1_ramp0to60.csv"


def test_table_and_paper_values_name_a_profile_that_is_not_the_studys_step():
    rows = summary_rows([_metrics(0.5, study_step(0.5)), _metrics(0.5, PedalParams(profile=1))])
    assert [r["paper_start_time_s"] for r in rows] == [11.0, None]  # the paper's are steps
    assert [r["pedal_profile"] for r in rows] == ["step", "ramp"]
    lines = comparison_table([_metrics(0.5, study_step(0.5)), _metrics(0.5, PedalParams())])
    cells = [re.split(r"\s{2,}", line.strip()) for line in lines.splitlines()[2:4]]
    assert cells[0][:2] == ["50", "11.0"] and cells[1][:2] == ["50 ramp0to60", "-"]
    assert len({len(line) for line in lines.splitlines()[:4]}) == 1  # still aligned


# -- through the command line, with the real FMUs ---------------------------------------


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    return Path(next(iter(built_fmus.values()))).parent


@pytest.mark.integration
def test_simulate_names_the_ramp_it_ran_in_table_json_and_files(fmu_dir, tmp_path, capsys, umask):
    umask(0o022)
    argv = ["simulate", "--fmu-dir", str(fmu_dir), "--out", str(tmp_path), *SHORT]
    ramp = ["--pedal", "0.5", "--set", "pedal.profile=1"]
    assert main([*argv, *ramp]) == 0
    table = capsys.readouterr().out
    assert table.splitlines()[2].split()[:2] == ["50", "ramp0to60"]
    assert main([*argv, *ramp, "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert (row["pedal"], row["pedal_profile"]) == (0.5, "ramp")
    assert row["pedal_profile_parameters"] == {
        "initial_opening": 0.0,
        "ramp_opening": 0.6,
        "ramp_start_time": 1.0,
        "ramp_rise_time": 2.0,
    }
    assert row["paper_start_time_s"] is None
    from fmpy.util import read_csv

    rec = read_csv(tmp_path / "start_pedal50_ramp0to60.csv")  # what the pedal really did
    assert rec["pedal.pedal"][rec["time"] >= 1.5][0] == pytest.approx(0.15)
    assert rec["time"][-1] == 2.0 and rec["pedal.pedal"][-1] == pytest.approx(0.3)  # halfway
    for path in tmp_path.iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o644, path.name


@pytest.mark.integration
def test_results_json_and_metrics_carry_schema_version_and_provenance(
    fmu_dir, tmp_path, capsys, umask
):
    from fmus.keys import build_key

    umask(0o077)
    out = tmp_path / "r"
    assert (
        main(
            [
                "simulate",
                "--fmu-dir",
                str(fmu_dir),
                "--out",
                str(out),
                "--pedal",
                "0.5",
                *SHORT,
                "--json",
            ]
        )
        == 0
    )
    (printed,) = json.loads(capsys.readouterr().out)
    assert json.loads((out / "metrics.json").read_text()) == [printed]
    made = json.loads((out / "provenance.json").read_text())
    assert printed["provenance"] == made and printed["schema_version"] == JSON_SCHEMA_VERSION
    assert made["fmu_build_key"] == build_key(fmu_dir / "HmcvtPlant.fmu") is not None
    assert made["controller_step_size_s"] == 0.06 and made["step_size_s"] == 0.005
    assert {stat.S_IMODE(p.stat().st_mode) for p in out.iterdir()} == {0o600}
    ssp = tmp_path / "study.ssp"
    argv = ["export-ssp", "--step", "0.005", "--out", str(ssp), "--fmu-dir", str(fmu_dir)]
    assert main(argv) == 0  # the archive at the run's 5 ms: the same provenance
    assert stat.S_IMODE(ssp.stat().st_mode) == 0o600
    capsys.readouterr()
    assert (
        main(["simulate", "--ssp", str(ssp), "--out", str(out), "--stop-time", "1", "--json"]) == 0
    )
    (archived,) = json.loads(capsys.readouterr().out)
    assert archived["provenance"] == made  # the FMUs inside the archive are the same build
    assert archived["pedal_profile"] == "step" and archived["paper_start_time_s"] == 11.0


@pytest.mark.integration
def test_export_fmu_writes_the_container_with_the_users_mode(fmu_dir, tmp_path, capsys, umask):
    umask(0o027)
    path = tmp_path / "HmcvtStart.fmu"
    assert main(["export-fmu", "--out", str(path), "--fmu-dir", str(fmu_dir)]) == 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["HmcvtStart.fmu"]


@pytest.mark.integration
def test_sweep_rows_carry_the_provenance_of_their_run(built_fmus, fmu_dir, dask_cluster, tmp_path):
    from cosim.batch.options import BatchOptions
    from cosim.batch.scenarios import PROVENANCE_COLUMNS
    from cosim.batch.sweep import SweepSpec, run_sweep
    from cosim.batch.table import read_table
    from cosim.study.runs import run_start
    from cosim.study.settings import StudySettings

    spec = SweepSpec.from_options(pedals=[0.5], stop_time_s=2.0)
    out = tmp_path / "sweep.csv"
    table = run_sweep(spec, BatchOptions(fmu_dir=fmu_dir, scheduler=dask_cluster, out=out))
    ran = run_start(built_fmus, 0.5, StudySettings.coupled(stop_time_s=2.0)).provenance
    assert list(table["error"]) == [""]
    assert {k: table.loc[0, k] for k in PROVENANCE_COLUMNS} == {
        k: "" if ran[k] is None else ran[k] for k in PROVENANCE_COLUMNS
    }
    import pandas as pd

    pd.testing.assert_frame_equal(read_table(out), table)


def test_a_failed_sweep_row_names_the_machine_that_ran_it(tmp_path):
    from cosim.batch.scenarios import PROVENANCE_COLUMNS, Scenario, scenario_row
    from cosim.study.settings import StudySettings

    missing = {model: tmp_path / f"{model}.fmu" for model in STUDY_INSTANCES.values()}
    row = scenario_row(Scenario(0, 0.5), StudySettings(stop_time_s=2.0), missing)
    assert row["error"] and row["start_time_s"] is None
    known = {k: row[k] for k in PROVENANCE_COLUMNS if row[k] is not None}
    assert known == {k: v for k, v in environment().items() if v is not None}


def test_a_commit_of_digits_stays_text_in_a_sweep_table(tmp_path):
    from cosim.batch.journal import Journal
    from cosim.batch.scenarios import PROVENANCE_COLUMNS, table_columns
    from cosim.batch.table import read_table

    columns = table_columns(["pedal"])
    row = {"scenario": 0, "pedal": 0.5, "stop_time_s": 2.0, "step_size_s": 0.005}
    row |= {"algorithm": "gauss-seidel", "error": "", "wall_time_s": 1.0}
    row |= dict.fromkeys(PROVENANCE_COLUMNS, "0012345") | {"controller_step_size_s": 0.06}
    journal, _ = Journal.open(tmp_path / "s.csv", columns)
    with journal:
        journal.write(row)
    table = read_table(tmp_path / "s.csv")
    assert table.loc[0, "commit"] == "0012345" and table.loc[0, "cpu"] == "0012345"
    assert table.loc[0, "controller_step_size_s"] == 0.06
