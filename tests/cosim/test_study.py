"""Integration tests of the study with the real FMUs: paper numbers, CLI, examples, libcosim.

Every run of the real FMUs happens in a fresh process (``run_study`` workers or a
subprocess): pythonfmu FMUs embed Python modules that are not safe to load twice in
one process, and the session fixture has already imported them while building.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.recorder import read_csv
from cosim.study import PAPER_RESULTS, run_study

pytestmark = pytest.mark.integration

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PYTHON = sys.executable


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    """Folder holding the three FMUs built for the session."""
    folders = {Path(p).parent for p in built_fmus.values()}
    assert len(folders) == 1
    return folders.pop()


@pytest.fixture(scope="module")
def study(fmu_dir, tmp_path_factory):
    """``hmcvt simulate`` with the defaults: (results folder, metrics.json rows)."""
    out = tmp_path_factory.mktemp("results")
    assert main(["simulate", "--fmu-dir", str(fmu_dir), "--out", str(out)]) == 0
    return out, json.loads((out / "metrics.json").read_text())


def test_study_reproduces_paper_within_15_percent(study):
    _, rows = study
    assert [r["pedal"] for r in rows] == [0.25, 0.5, 0.75]
    for row in rows:
        paper_time, paper_drop = PAPER_RESULTS[row["pedal"]]
        assert row["start_time_s"] == pytest.approx(paper_time, rel=0.15)
        assert row["engine_speed_drop_rpm"] == pytest.approx(paper_drop, rel=0.15)
    times = [r["start_time_s"] for r in rows]
    drops = [r["engine_speed_drop_rpm"] for r in rows]
    assert times == sorted(times, reverse=True)  # start time falls with pedal opening
    assert drops == sorted(drops)  # the drop grows with pedal opening


def test_study_start_quality_metrics_are_plausible(study):
    _, rows = study
    for row in rows:
        assert 0 < row["max_jerk_mps3"] < 17.64  # below the Chinese-practice limit
        assert 0 < row["max_pressure_difference_mpa"] <= 42.0 + 1e-6  # relief pressure
        assert row["min_engine_speed_rpm"] > 800.0  # never below idle, no stall
        assert row["sigma_full_time_s"] <= row["start_time_s"] + 1e-9


def test_study_writes_fmpy_csv_and_figures(study):
    out, _ = study
    for pedal in (25, 50, 75):
        path = out / f"start_pedal{pedal}.csv"
        header = path.read_text().split("\n", 1)[0]
        assert header.startswith('"time","pedal.pedal","controller.sigma_cmd"')
        rec = read_csv(path)
        assert rec["time"][0] == 0.0 and rec["time"][-1] == pytest.approx(30.0)
        assert np.all(np.diff(rec["time"]) > 0)
    for stem in ("fig4_output_speed", "fig5_engine_speed", "sigma", "pressure_difference"):
        assert (out / f"{stem}.png").stat().st_size > 10_000
    assert (out / "vehicle_speed.png").is_file()


def test_simulate_json_has_required_keys(fmu_dir, tmp_path, capsys):
    argv = ["simulate", "--fmu-dir", str(fmu_dir), "--out", str(tmp_path), "--json"]
    assert main([*argv, "--pedal", "0.4", "0.6", "--no-plots", "--stop-time", "20"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["pedal"] for r in rows] == [0.4, 0.6]
    for row in rows:
        assert {"pedal", "start_time_s", "engine_speed_drop_rpm", "max_jerk_mps3"} <= set(row)
        assert row["paper_start_time_s"] is None
    assert not list(tmp_path.glob("*.png"))


def test_plain_fmpy_example_matches_master_exactly(fmu_dir, tmp_path):
    csv = tmp_path / "plain.csv"
    subprocess.run(
        [PYTHON, str(EXAMPLES / "plain_fmpy.py"), str(fmu_dir), "0.5", str(csv)],
        check=True,
        capture_output=True,
        timeout=120,
    )
    plain = np.loadtxt(csv, delimiter=",", skiprows=1)
    (ours,) = run_study(dict(_fmus(fmu_dir)), [0.5])
    rec = ours.recording[1:]
    np.testing.assert_array_equal(plain[:, 0], rec["time"])
    for col, name in enumerate(
        ("plant.engine_speed", "plant.output_speed", "controller.sigma_cmd"), start=1
    ):
        np.testing.assert_array_equal(plain[:, col], rec[name])


def test_study_api_example_runs(fmu_dir, tmp_path):
    done = subprocess.run(
        [PYTHON, str(EXAMPLES / "study_api.py"), str(fmu_dir), str(tmp_path)],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert "paper" in done.stdout and "pedal 0.75" in done.stdout
    assert (tmp_path / "start_pedal50.csv").is_file()
    assert (tmp_path / "fig4_output_speed.png").is_file()


def _fmus(fmu_dir: Path) -> dict[str, Path]:
    return {m: fmu_dir / f"{m}.fmu" for m in ("HmcvtPlant", "FuzzyStartController", "PedalSource")}


def test_libcosim_runs_exported_ssp_like_our_jacobi_master(fmu_dir, tmp_path):
    """libcosim's fixed-step algorithm is Jacobi; same step -> same answer within 1e-9.

    The controller (55 ms) is a multiple of the 5 ms base step: libcosim shows its new
    output when its step completes, our master as soon as it is computed, so the
    controller is compared at its completion instants; the plant at every step.
    """
    pytest.importorskip("libcosimpy")
    ssp = tmp_path / "study.ssp"
    assert main(["export-ssp", "--out", str(ssp), "--fmu-dir", str(fmu_dir)]) == 0
    lib_csv = tmp_path / "libcosim.csv"
    subprocess.run(
        [PYTHON, str(EXAMPLES / "libcosim_ssp.py"), str(ssp), str(lib_csv)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    runs = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        out = tmp_path / algorithm
        cmd = [PYTHON, "-m", "cosim", "simulate", "--ssp", str(ssp), "--out", str(out)]
        subprocess.run([*cmd, "--algorithm", algorithm], check=True, capture_output=True)
        runs[algorithm] = read_csv(out / "study.csv")[1:]  # libcosim starts after step 1
    theirs, ours = read_csv(lib_csv), runs["jacobi"]
    np.testing.assert_array_equal(theirs["time"], ours["time"])
    assert len(theirs) == 6000
    for name in ("engine_speed", "output_speed", "speed_ratio", "pressure_difference"):
        x, y = theirs[f"plant.{name}"], ours[f"plant.{name}"]
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * np.max(np.abs(y)))
    ticks = np.round(theirs["time"] * 1e9).astype(np.int64)
    done = ticks % 55_000_000 == 0
    assert done.sum() == 545
    np.testing.assert_allclose(
        theirs["controller.sigma_cmd"][done], ours["controller.sigma_cmd"][done], rtol=1e-9
    )
    # Gauss-Seidel differs by design: the plant sees sigma_cmd without delay.
    gs = runs["gauss-seidel"]["plant.output_speed"]
    assert np.max(np.abs(gs - ours["plant.output_speed"])) > 1e-3
