"""Ctrl-C at any moment: one line, exit status 130, a results folder holding one run's set.

Each test starts ``hmcvt`` in its own session and sends SIGINT to its process group (as a
terminal's Ctrl-C reaches the command and its workers) at one moment: while the command line
is imported, while FMUs are built, while a local cluster starts, during the runs, while the
results are written.
"""

import json
import time
import zipfile
from pathlib import Path

import pytest
from hmcvt_process import HmcvtProcess

from cosim.batch.table import read_table
from cosim.cli.main import main
from cosim.study.results import MANIFEST

pytestmark = pytest.mark.integration
FMUS = ("HmcvtPlant.fmu", "FuzzyStartController.fmu", "PedalSource.fmu")


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    return Path(built_fmus["HmcvtPlant"]).parent


def _interrupted(run: HmcvtProcess, command: str, before: int = 0) -> None:
    """Check the end: status 130, the lines printed before, then one line, no traceback."""
    status = run.finish()
    assert status == 130, run.err
    assert len(run.err) == before + 1, run.err
    assert run.err[-1].startswith(f"hmcvt {command}: interrupted"), run.err


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _folder_with_other_commands(tmp_path: Path, fmu_dir: Path) -> tuple[Path, dict[str, bytes]]:
    """A results folder after a finished simulate, with files of other commands beside it."""
    out = tmp_path / "results"
    argv = ["simulate", "--pedal", "0.3", "--stop-time", "1", "--no-plots", "--out", str(out)]
    assert main([*argv, "--fmu-dir", str(fmu_dir)]) == 0
    (out / "sweep.csv").write_text("scenario,pedal\n0,0.5\n")  # a sweep's rows
    (out / "identified_model.txt").write_text("plant.vehicle_mass=6500.0\n")  # identify --out
    (out / "compare").mkdir()
    (out / "compare" / "compare.json").write_text("[]\n")
    return out, _snapshot(out)


def _one_set(out: Path, before: dict[str, bytes], pedals: list[float]) -> str:
    """Return which run's set the folder holds ("previous" or "new"); fail on a mix."""
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no staging left
    assert (out / "compare" / "compare.json").read_text() == "[]\n"
    now = _snapshot(out)
    if now == before:
        return "previous"
    listed = json.loads(now[MANIFEST])["files"]
    foreign = {"sweep.csv", "identified_model.txt"}
    assert set(now) == {*listed, MANIFEST, *foreign}
    assert all(now[name] == before[name] for name in foreign)
    assert [row["pedal"] for row in json.loads(now["metrics.json"])] == pedals
    return "new"


def test_ctrl_c_while_the_command_line_is_imported(tmp_path):
    run = HmcvtProcess(["simulate", "--out", str(tmp_path / "r")], tmp_path)
    assert run.wait_for(run.importing)
    run.ctrl_c()
    _interrupted(run, "simulate")
    assert not (tmp_path / "r").exists()


def test_ctrl_c_during_the_runs_keeps_the_previous_set_and_other_files(fmu_dir, tmp_path):
    out, before = _folder_with_other_commands(tmp_path, fmu_dir)
    pedals = ["--pedal", "0.25", "0.5", "0.75", "--stop-time", "3", "--fmu-dir", str(fmu_dir)]
    run = HmcvtProcess(["simulate", *pedals, "--out", str(out)], tmp_path)
    assert run.wait_for(lambda: any(line.startswith("[1/3]") for line in run.err))
    run.ctrl_c()
    _interrupted(run, "simulate", before=len(run.err))
    assert _one_set(out, before, [0.25, 0.5, 0.75]) == "previous"


def test_ctrl_c_while_the_results_are_written_leaves_one_whole_set(fmu_dir, tmp_path):
    out, before = _folder_with_other_commands(tmp_path, fmu_dir)
    pedals = ["--pedal", "0.25", "0.5", "--stop-time", "2", "--fmu-dir", str(fmu_dir)]
    run = HmcvtProcess(["simulate", *pedals, "--out", str(out)], tmp_path)
    staging = lambda: any(p.name.startswith(".hmcvt-run-") for p in out.iterdir())  # noqa: E731
    assert run.wait_for(staging)
    run.ctrl_c()
    status = run.finish()
    if status == 0:  # the whole set was written before the signal came: the new set
        assert _one_set(out, before, [0.25, 0.5]) == "new"
        return
    assert status == 130 and run.err[-1] == "hmcvt simulate: interrupted", run.err
    assert _one_set(out, before, [0.25, 0.5]) in ("previous", "new")


def test_ctrl_c_while_the_fmus_are_built_leaves_no_partial_fmu(tmp_path):
    temp, out = tmp_path / "tmp", tmp_path / "fmus"
    temp.mkdir()
    run = HmcvtProcess(["build-fmus", "--out", str(out)], tmp_path, env={"TMPDIR": str(temp)})
    assert run.wait_for(lambda: any(temp.glob("hmcvt_fmu_*")))
    run.ctrl_c()
    _interrupted(run, "build-fmus")
    for fmu in out.glob("*") if out.exists() else []:
        assert fmu.name in FMUS and zipfile.ZipFile(fmu).testzip() is None, fmu.name


def test_ctrl_c_while_the_user_cache_is_built_leaves_no_half_built_cache(tmp_path):
    cache = tmp_path / "cache"
    argv = ["simulate", "--pedal", "0.5", "--out", str(tmp_path / "r")]
    run = HmcvtProcess(argv, tmp_path, env={"XDG_CACHE_HOME": str(cache)})
    assert run.wait_for(lambda: any((cache / "hmcvt-cosim").glob(".build-*")))
    run.ctrl_c()
    _interrupted(run, "simulate", before=1)
    assert run.err[0].startswith("building the FMI 2.0 FMUs once into")
    assert list((cache / "hmcvt-cosim").iterdir()) == []


def test_ctrl_c_while_the_cluster_starts_stops_the_sweep_and_resume_completes(fmu_dir, tmp_path):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--pedal", "0.3", "0.5", "--stop-time", "1", "--workers", "1"]
    argv += ["--fmu-dir", str(fmu_dir), "--out", str(out), "--no-progress"]
    run = HmcvtProcess(argv, tmp_path)
    assert run.wait_for(lambda: len(run.children()) >= 2)  # the resource tracker, a worker
    run.ctrl_c()
    _interrupted(run, "sweep")
    assert "0 of 2 scenarios are in" in run.err[-1] and "--resume" in run.err[-1]
    deadline = time.monotonic() + 30
    while run.session_left() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert run.session_left() == []  # no worker outlives the command
    again = HmcvtProcess([*argv, "--resume"], tmp_path)
    assert again.finish() == 0, again.err
    assert sorted(read_table(out)["scenario"]) == [0, 1]
