"""What ``hmcvt simulate`` and ``export-ssp`` write: units, one file per pedal, no stale files."""

import json
from pathlib import Path

import pytest
from fmpy.util import read_csv

from cosim.cli.main import main
from cosim.study.results import MANIFEST, ResultsFolder

pytestmark = pytest.mark.integration

SHORT = ["--stop-time", "2", "--no-plots"]


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    return Path(next(iter(built_fmus.values()))).parent


def _simulate(capsys, fmu_dir, out, *argv) -> tuple[str, str]:
    assert main(["simulate", "--fmu-dir", str(fmu_dir), "--out", str(out), *argv]) == 0
    captured = capsys.readouterr()
    return captured.out, captured.err


def test_csv_has_a_units_sidecar_and_reads_back_with_fmpy(capsys, fmu_dir, tmp_path):
    _simulate(capsys, fmu_dir, tmp_path, "--pedal", "0.5", *SHORT)
    rec = read_csv(tmp_path / "start_pedal50.csv")
    units = json.loads((tmp_path / "start_pedal50.units.json").read_text())
    assert list(units) == list(rec.dtype.names)
    assert units["plant.engine_speed"] == {
        "unit": "rad/s",
        "display_unit": "rpm",
        "display_factor": pytest.approx(30 / 3.141592653589793),
        "description": "Engine crankshaft speed [rad/s]",
    }
    assert units["controller.start_complete"]["unit"] == ""
    assert units["plant.pressure_difference"]["display_factor"] == 1e-6


def test_each_pedal_gets_its_own_file_and_a_rerun_replaces_the_last(capsys, fmu_dir, tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    _, err = _simulate(capsys, fmu_dir, tmp_path, "--pedal", "0.331", "0.334", *SHORT)
    assert "[1/2] pedal 33.1 %" in err and "[2/2] pedal 33.4 %" in err
    first = {p.name for p in tmp_path.iterdir()}
    assert {"start_pedal33.1.csv", "start_pedal33.4.csv", "metrics.json", MANIFEST} <= first
    _, err = _simulate(capsys, fmu_dir, tmp_path, "--pedal", "0.5", *SHORT)
    assert err == ""  # one start: no progress lines
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        MANIFEST,
        "metrics.json",
        "notes.txt",
        "provenance.json",
        "start_pedal50.csv",
        "start_pedal50.units.json",
    ]
    assert [r["pedal"] for r in json.loads((tmp_path / "metrics.json").read_text())] == [0.5]


def test_an_incomplete_start_is_reported_as_such(capsys, fmu_dir, tmp_path):
    out, _ = _simulate(capsys, fmu_dir, tmp_path, "--pedal", "0.25", *SHORT)
    row = out.splitlines()[2].split()
    assert row[2:4] == ["n/c", "n/c"] and row[6] == "n/c"  # start sim, start error, drop error
    assert "n/c: start not complete within the run" in out
    assert "(time series and metrics.json in" in out  # --no-plots: no figures announced
    assert json.loads((tmp_path / "metrics.json").read_text())[0]["start_complete"] is False


def test_a_stall_is_an_outcome_with_the_metrics_up_to_it(capsys, fmu_dir, tmp_path):
    stall = ["--pedal", "0.75", "--set", "plant.engine_accessory_torque=600", *SHORT]
    out, _ = _simulate(capsys, fmu_dir, tmp_path / "json", *stall, "--json")  # status 0
    (row,) = json.loads(out)
    assert row["stalled"] is True and row["stall_time_s"] == pytest.approx(1.29, abs=0.01)
    assert row["start_complete"] is False and row["start_time_s"] is None
    rec = read_csv(tmp_path / "json" / "start_pedal75.csv")
    step = rec["time"][1] - rec["time"][0]  # the run ends at the last whole step: the plant
    assert rec["time"][-1] < row["stall_time_s"] <= rec["time"][-1] + step  # located it inside
    lowest = rec["plant.engine_speed"].min() * 30 / 3.141592653589793  # [r/min]
    assert row["min_engine_speed_rpm"] == pytest.approx(lowest, rel=1e-12)
    assert row["engine_speed_drop_rpm"] == pytest.approx(row["engine_speed_before_rpm"] - lowest)
    table, _ = _simulate(capsys, fmu_dir, tmp_path / "table", *stall)
    lines = table.splitlines()
    assert lines[2].split()[2:4] == ["stall", "n/c"]
    assert f"stall: at pedal 75 % the engine stalled at {row['stall_time_s']:.2f} s" in table
    assert "n/c: start not complete" not in table  # the stall says why


def test_duplicate_pedals_and_a_file_as_folder_are_refused(capsys, fmu_dir, tmp_path):
    argv = ["simulate", "--fmu-dir", str(fmu_dir), *SHORT]
    assert main([*argv, "--out", str(tmp_path), "--pedal", "0.5", "0.5"]) == 2
    assert "each pedal opening once: start_pedal50.csv twice" in capsys.readouterr().err
    (tmp_path / "file").write_text("x")
    assert main([*argv, "--out", str(tmp_path / "file"), "--pedal", "0.5"]) == 2
    assert (
        f"results folder {tmp_path / 'file'} exists and is not a folder" in capsys.readouterr().err
    )


def test_ssp_honours_or_refuses_every_option_and_reports_a_study_archive(capsys, fmu_dir, tmp_path):
    ssp = tmp_path / "new" / "sub" / "study.ssp"  # export-ssp creates the folders
    assert (
        main(["export-ssp", "--out", str(ssp), "--fmu-dir", str(fmu_dir), "--pedal", "0.75"]) == 0
    )
    capsys.readouterr()
    for extra in (
        ["--fmu-dir", str(fmu_dir)],
        ["--pedal", "0.5"],
        ["--set", "plant.vehicle_mass=1"],
    ):
        assert main(["simulate", "--ssp", str(ssp), *extra]) == 2
        assert "exclude each other" in capsys.readouterr().err
    out = tmp_path / "r"
    assert (
        main(["simulate", "--ssp", str(ssp), "--out", str(out), "--stop-time", "1.2", "--json"])
        == 0
    )
    rows = json.loads(capsys.readouterr().out)
    assert [r["pedal"] for r in rows] == [0.75] and rows[0]["paper_start_time_s"] == 7.0
    # 1.2 s of the archive's 60 ms steps (the coupling step): --stop-time honoured
    assert len(read_csv(out / "study.csv")) == 21
    assert (out / "study.units.json").is_file() and (out / "fig5_engine_speed.png").is_file()
    assert main(["simulate", "--ssp", str(tmp_path), "--out", str(out)]) == 2
    assert (
        f"{tmp_path} is a folder; give an .ssp archive or an .ssd file" in capsys.readouterr().err
    )


def test_version_and_os_errors_are_one_line(capsys, fmu_dir, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.startswith("hmcvt ")
    folder = tmp_path / "x.ssp"
    folder.mkdir()
    # --fmu-dir: without it the FMUs may first be built into the user cache (one more line)
    code = main(["export-ssp", "--out", str(folder), "--fmu-dir", str(fmu_dir)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Errno" not in err and "Traceback" not in err


def _visible(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_results_folder_replaces_the_last_runs_files_as_a_set(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")  # another command's file
    first = ResultsFolder(tmp_path)
    first.write_json("a.json", 1)
    first.write_json("old.json", 1)
    with pytest.raises(ValueError, match="written twice"):
        first.write_json("a.json", {})
    staged = [p for p in tmp_path.iterdir() if p.name.startswith(".hmcvt-run-")]
    assert len(staged) == 1 and sorted(p.name for p in staged[0].iterdir()) == [
        "a.json",
        "old.json",
    ]
    assert first.commit() == [tmp_path / "a.json", tmp_path / "old.json"]
    assert _visible(tmp_path) == ["a.json", MANIFEST, "mine.txt", "old.json"]

    class Broken:
        def savefig(self, path, **kwargs):
            Path(path).write_bytes(b"half")
            raise OSError("disk full")

    failed = ResultsFolder(tmp_path)
    failed.write_json("a.json", 2)
    with pytest.raises(OSError, match="disk full"):
        failed.save_figure("b.png", Broken())
    del failed  # a run that stops before its commit leaves the folder as it was
    assert _visible(tmp_path) == ["a.json", MANIFEST, "mine.txt", "old.json"]
    assert json.loads((tmp_path / "a.json").read_text()) == 1

    third = ResultsFolder(tmp_path)
    third.write_json("a.json", 3)
    third.commit()
    assert _visible(tmp_path) == ["a.json", MANIFEST, "mine.txt"]
    assert json.loads((tmp_path / "a.json").read_text()) == 3
    assert (tmp_path / "mine.txt").read_text() == "keep"
