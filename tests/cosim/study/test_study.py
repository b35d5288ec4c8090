"""Integration tests of the study with the real FMUs: paper numbers, CLI, examples, peers.

The runs share the pytest process, which has built the FMUs and loads each of them many
times (``tests/fmus/test_reload.py`` covers the loading itself); only the test of a plain
script and the worker test start other processes.
"""

import contextlib
import importlib.util
import io
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from printed import assert_printed_in
from study_reference import REFERENCE, RTOL, column_differences, differences

from cosim.cli.main import main
from cosim.engine.recorder import read_csv
from cosim.errors import ConfigurationError
from cosim.study.report import run_file_name
from cosim.study.runs import run_study
from cosim.study.settings import PAPER_RESULTS, StudySettings
from fuzzy_ctrl import PAPER_CALIBRATION, default_controller_params

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"
EXPORT_5MS = ("export-ssp", "--step", "0.005")
"""The cross-checks compare at the study's 5 ms (the export's default is the coupling step)."""


def _example(name: str) -> ModuleType:
    """Import ``examples/<name>.py`` (not a package) as a module."""
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    """Folder holding the three FMUs built for the session."""
    folders = {Path(p).parent for p in built_fmus.values()}
    assert len(folders) == 1
    return folders.pop()


@pytest.fixture(scope="module")
def study(fmu_dir, tmp_path_factory):
    """``hmcvt simulate`` with the defaults: (results folder, metrics.json rows, stdout)."""
    out = tmp_path_factory.mktemp("results")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["simulate", "--fmu-dir", str(fmu_dir), "--out", str(out)]) == 0
    return out, json.loads((out / "metrics.json").read_text()), printed.getvalue()


def test_study_time_series_match_the_reference(fmi2_study):
    """Within RTOL (1e-12) of tests/cosim/data/study_reference.npz, on any CPU."""
    off = differences(fmi2_study)
    assert not off, f"off {REFERENCE.name} (rtol {RTOL:g}):\n" + "\n".join(off)


HM0_REFERENCE = REFERENCE.with_name("study_reference_hm0.npz")
"""The study before the shift was modelled (main cfb7f8e), every 100th row (every 0.5 s); the
controller then had the parameters of ``fuzzy_ctrl.PAPER_CALIBRATION``."""


def test_a_host_wiring_the_six_hm0_connections_gets_the_hm0_study(built_fmus):
    """docs/fmus.md: the first six connections alone give the HM0 start and no shift.

    The plant keeps c0 applied and c1 open (its inputs' start values) and the controller
    never sees c1 synchronise, so every column of the HM0-only study's stored run is
    reproduced over the whole 30 s (within RTOL), the three new connections left out.
    """
    import dataclasses

    from cosim.engine.master import simulate
    from cosim.engine.system import STUDY_CONNECTIONS
    from cosim.study.runs import scenario_system

    stored = np.load(HM0_REFERENCE)
    for pedal in (0.25, 0.5, 0.75):
        paper = {f"controller.{k}": v for k, v in PAPER_CALIBRATION.items()}  # as then
        system = scenario_system(built_fmus, pedal, StudySettings(), overrides=paper)
        hm0 = dataclasses.replace(system, connections=STUDY_CONNECTIONS[:6])
        assert {c.end_variable for c in STUDY_CONNECTIONS[6:]} == {
            "c1_slip_speed",
            "c0_pressure_cmd",
            "c1_pressure_cmd",
        }
        rec = simulate(hm0)
        off = column_differences(rec[::100], stored[f"{pedal:g}"], f"pedal {pedal}")
        assert not off, "\n".join(off)
        assert int(rec["plant.transmission_range"].max()) == 0


def test_study_table_in_readme_is_what_simulate_prints(study):
    table = study[2].split("\n(")[0].strip("\n")
    assert table.count("\n") == 4  # two header lines, three pedals
    assert_printed_in(table, (ROOT / "README.md").read_text(), "README.md")


def test_study_reproduces_paper_within_15_percent(study):
    _, rows, _ = study
    assert [r["pedal"] for r in rows] == [0.25, 0.5, 0.75]
    for row in rows:
        paper_time, paper_drop = PAPER_RESULTS[row["pedal"]]
        assert row["start_time_s"] == pytest.approx(paper_time, rel=0.15)
        assert row["engine_speed_drop_rpm"] == pytest.approx(paper_drop, rel=0.15)
    times = [r["start_time_s"] for r in rows]
    drops = [r["engine_speed_drop_rpm"] for r in rows]
    assert times == sorted(times, reverse=True)  # start time falls with pedal opening
    assert drops == sorted(drops)  # the drop grows with pedal opening


def test_study_equals_the_library_loop(study):
    """The FMU study and tests/cosim/library_loop.py step the same objects in the same order."""
    from library_loop import held_pedal, run

    for row in study[1]:
        r = run(held_pedal(row["pedal"]))
        assert row["start_time_s"] == pytest.approx(r.start_time_s, abs=1e-9)
        assert row["engine_speed_drop_rpm"] == pytest.approx(r.drop_rad_s * 30 / np.pi, rel=1e-12)


def test_study_deviation_takes_both_signs_and_fires_12_rules(study):
    """Both halves of Table 1 act in every start; >= 12 distinct rules over the three."""
    from fuzzy_ctrl import rules_fired

    fired = set()
    for pedal in (25, 50, 75):
        rec = read_csv(study[0] / f"start_pedal{pedal}.csv")[1:]  # controller samples on
        e = rec["controller.speed_deviation"]
        assert e.min() <= -0.35 and e.max() >= 0.35
        fired |= set(rules_fired(rec["controller.intention"], e))
    assert len(fired) >= 12  # measured 35


def test_study_start_quality_metrics_are_plausible(study):
    _, rows, _ = study
    for row in rows:
        assert 0 < row["max_jerk_mps3"] < 17.64  # below the Chinese-practice limit
        assert 0 < row["max_pressure_difference_mpa"] <= 42.0 + 1e-6  # relief pressure
        assert row["min_engine_speed_rpm"] > 800.0  # never below idle, no stall
        assert row["sigma_full_time_s"] <= row["start_time_s"] + 1e-9


def test_study_writes_fmpy_csv_and_figures(study):
    out, _, _ = study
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
    assert _example("plain_fmpy").main(["plain_fmpy.py", str(fmu_dir), "0.5", str(csv)]) == 0
    plain = np.loadtxt(csv, delimiter=",", skiprows=1)
    (ours,) = run_study(dict(_fmus(fmu_dir)), [0.5])
    rec = ours.recording[1:]
    np.testing.assert_array_equal(plain[:, 0], rec["time"])
    for col, name in enumerate(
        ("plant.engine_speed", "plant.output_speed", "controller.sigma_cmd"), start=1
    ):
        np.testing.assert_array_equal(plain[:, col], rec[name])


def test_study_api_example_runs(fmu_dir, tmp_path, capsys):
    assert _example("study_api").main(["study_api.py", str(fmu_dir), str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "paper" in out and "pedal 0.75" in out
    assert (tmp_path / "start_pedal50.csv").is_file()
    assert (tmp_path / "fig4_output_speed.png").is_file()


def _fmus(fmu_dir: Path) -> dict[str, Path]:
    return {m: fmu_dir / f"{m}.fmu" for m in ("HmcvtPlant", "FuzzyStartController", "PedalSource")}


def test_libcosim_runs_exported_ssp_like_our_jacobi_master(fmu_dir, tmp_path):
    """libcosim's fixed-step algorithm is Jacobi; same step -> same answer within 1e-9.

    The controller (its default period, 60 ms) is a multiple of the 5 ms base step: libcosim
    shows its new output when its step completes, our master as soon as it is computed, so
    the controller is compared at its completion instants; the plant at every step.
    """
    pytest.importorskip("libcosimpy")
    ssp = tmp_path / "study.ssp"
    assert main([*EXPORT_5MS, "--out", str(ssp), "--fmu-dir", str(fmu_dir)]) == 0
    lib_csv = tmp_path / "libcosim.csv"
    assert _example("libcosim_ssp").main(["libcosim_ssp.py", str(ssp), str(lib_csv)]) == 0
    runs = {}
    for algorithm in ("jacobi", "gauss-seidel"):
        out = tmp_path / algorithm
        argv = ["simulate", "--ssp", str(ssp), "--out", str(out), "--algorithm", algorithm]
        assert main(argv) == 0
        runs[algorithm] = read_csv(out / "study.csv")[1:]  # libcosim starts after step 1
    theirs, ours = read_csv(lib_csv), runs["jacobi"]
    np.testing.assert_array_equal(theirs["time"], ours["time"])
    assert len(theirs) == 6000
    for name in ("engine_speed", "output_speed", "speed_ratio", "pressure_difference"):
        x, y = theirs[f"plant.{name}"], ours[f"plant.{name}"]
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-9 * np.max(np.abs(y)))
    ticks = np.round(theirs["time"] * 1e9).astype(np.int64)
    period_ns = round(default_controller_params().control.sample_period * 1e9)
    done = ticks % period_ns == 0
    assert done.sum() == 30_000_000_000 // period_ns
    np.testing.assert_allclose(
        theirs["controller.sigma_cmd"][done], ours["controller.sigma_cmd"][done], rtol=1e-9
    )
    # Gauss-Seidel differs by design: the plant sees sigma_cmd without delay.
    gs = runs["gauss-seidel"]["plant.output_speed"]
    assert np.max(np.abs(gs - ours["plant.output_speed"])) > 1e-3


def test_run_study_in_process_and_on_workers_agree(fmu_dir):
    settings = StudySettings(stop_time_s=2.0)
    pedals = [0.3, 0.6, 0.9]
    here = run_study(_fmus(fmu_dir), pedals, settings)
    there = run_study(_fmus(fmu_dir), pedals, settings, workers=2)
    assert [r.pedal for r in there] == pedals
    for a, b in zip(here, there, strict=True):
        assert a.recording.dtype == b.recording.dtype
        for name in a.recording.dtype.names:
            np.testing.assert_array_equal(a.recording[name], b.recording[name])


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, None])
def test_run_study_rejects_bad_worker_count(workers):
    with pytest.raises(ConfigurationError, match="workers must be an integer >= 1"):
        run_study({}, [0.5], workers=workers)


SCRIPT = """
import sys
from cosim.study.locate import find_fmus
from cosim.study.runs import run_study
from cosim.study.settings import StudySettings

for r in run_study(find_fmus(sys.argv[1]), [0.4, 0.7], StudySettings(stop_time_s=1.0)):
    print(r.pedal, len(r.recording))
"""  # returns normally: the wrapper binaries are patched (docs/fmus.md, "Exit of a host")


def test_run_study_works_from_a_script_without_main_guard(fmu_dir, tmp_path):
    script = tmp_path / "plain_script.py"
    script.write_text(SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script), str(fmu_dir)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=Path(__file__).resolve().parents[3],
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0.4", "201", "0.7", "201"]


def test_overrides_take_effect_through_the_fmus(fmu_dir):
    settings = StudySettings(stop_time_s=12.0)
    (nominal,) = run_study(_fmus(fmu_dir), [0.5], settings)
    heavier = {"plant.vehicle_drawbar_force": 1.1 * 26500.0}
    (loaded,) = run_study(_fmus(fmu_dir), [0.5], settings, overrides=heavier)
    assert loaded.label == "pedal 50 %, plant.vehicle_drawbar_force=29150"
    assert loaded.overrides == heavier and nominal.overrides == {}
    assert loaded.metrics.engine_speed_drop_rad_s > nominal.metrics.engine_speed_drop_rad_s
    np.testing.assert_array_equal(loaded.recording["time"], nominal.recording["time"])


def test_the_closed_loop_reference_is_what_the_study_computes(fmu_dir):
    from fmpy.util import validate_result

    from cosim.study.reference import closed_loop_reference_columns
    from cosim.study.settings import CLOSED_LOOP_PEDAL
    from fmus.references import REFERENCE_DIR

    reference = read_csv(REFERENCE_DIR / "HmcvtStart" / "HmcvtStart_out.csv")
    assert list(reference.dtype.names) == closed_loop_reference_columns()
    assert len(reference) == 6001  # 30 s of 5 ms steps and t = 0
    (run,) = run_study(_fmus(fmu_dir), [CLOSED_LOOP_PEDAL])
    ours = run.recording[closed_loop_reference_columns()].astype(reference.dtype)
    assert validate_result(ours, reference) == 0
    assert column_differences(ours, reference, "HmcvtStart_out.csv") == []  # rtol 1e-12


def _doc_table_rows(path: Path, heading: str) -> list[list[str]]:
    """Return the body rows of the first Markdown table after ``heading`` in ``path``."""
    text = path.read_text(encoding="utf-8")
    lines = text[text.index(heading) :].splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


@pytest.mark.slow
def test_fmpy_ssp_runner_agrees_with_the_study_as_documented(study, fmu_dir, tmp_path):
    """FMPy's own SSP runner (Jacobi, one step size, connectors from 0.0) on our archives.

    It loses the controller's t = 0 sample, so the start and the shift come up to one period
    later (at 25 % pedal the start is 5 ms earlier: it counts from its first row); the engine
    speed drop agrees within 0.5 r/min; docs/cosim.md's table is what this measures (the
    output speeds compared before the shift).
    """
    from cosim.study.metrics import start_metrics

    run_ssp = _example("fmpy_ssp").run_ssp
    out, rows, _ = study
    period_s = default_controller_params().control.sample_period
    documented = _doc_table_rows(ROOT / "docs" / "cosim.md", "## Cross-check with FMPy's SSP")
    assert len(documented) == len(rows) == 3
    for row, doc in zip(rows, documented, strict=True):
        pedal = row["pedal"]
        ssp = tmp_path / f"pedal{pedal}.ssp"
        argv = [*EXPORT_5MS, "--out", str(ssp), "--fmu-dir", str(fmu_dir), "--pedal", str(pedal)]
        assert main(argv) == 0
        theirs = run_ssp(ssp)
        assert len(theirs) == 6000 and theirs["time"][-1] == pytest.approx(30.0)
        step_s = float(theirs["time"][0])
        metrics = start_metrics(theirs, pedal, step_s)  # their first row ends the first step
        start = metrics.start_time_s
        drop = metrics.engine_speed_drop_rad_s * 30.0 / np.pi
        assert -step_s - 1e-9 <= start - row["start_time_s"] <= period_s + step_s
        assert abs(drop - row["engine_speed_drop_rpm"]) < 0.5  # measured 0.22 at 25 %
        ours = read_csv(out / run_file_name(pedal))[1:]
        np.testing.assert_allclose(theirs["time"], ours["time"], rtol=1e-12)
        start_window = ours["time"] <= row["shift_start_s"]  # before the shift (one period apart)
        y = ours["plant.output_speed"][start_window]
        gap = np.max(np.abs(theirs["plant.output_speed"][start_window] - y)) / np.max(np.abs(y))
        gap *= 100.0
        assert gap < 3.0
        assert metrics.end_mode == "HM1"
        assert 0.0 < metrics.shift_start_s - row["shift_start_s"] <= period_s + step_s
        computed = [
            f"{round(100 * pedal)} %",
            f"{start:.3f} / {row['start_time_s']:.3f}",
            f"{drop:.3f} / {row['engine_speed_drop_rpm']:.3f}",
            f"{gap:.1f}",
        ]
        assert_printed_in(" | ".join(computed), " | ".join(doc), "docs/cosim.md")


@pytest.mark.slow
def test_ecos_runs_exported_ssp_like_our_jacobi_master_at_the_base_step(fmu_dir, tmp_path):
    """ecos (ecospy 0.7.2) applies the "parameters" set; Jacobi, everything at 5 ms: equal.

    Run in a subprocess (ecos unloads the FMU binaries when it is freed).
    """
    import dataclasses

    from cosim.engine.master import simulate
    from cosim.exchange.ssp import read_ssp

    try:
        import ecospy  # noqa: F401  (loads libecos, which needs Debian's libtbb12)
    except (ImportError, OSError) as err:
        pytest.skip(f"ecospy or libtbb12 is not installable here: {err}")
    ssp, csv = tmp_path / "study.ssp", tmp_path / "ecos.csv"
    assert main([*EXPORT_5MS, "--out", str(ssp), "--fmu-dir", str(fmu_dir)]) == 0
    script = [sys.executable, str(EXAMPLES / "ecos_ssp.py"), str(ssp), str(csv)]
    subprocess.run(script, check=True, capture_output=True, timeout=300)
    theirs = read_csv(csv)
    names = [n for n in theirs.dtype.names if n != "time"]
    system = read_ssp(ssp, tmp_path / "unpacked")
    base_step = dataclasses.replace(
        system,
        components=tuple(dataclasses.replace(c, step_size_s=None) for c in system.components),
    )
    runs = {
        algorithm: simulate(base_step, algorithm=algorithm, record=names)[1:]
        for algorithm in ("jacobi", "gauss-seidel")
    }
    assert len(theirs) == 6000
    np.testing.assert_allclose(theirs["time"], runs["jacobi"]["time"], rtol=1e-12)
    for name in names:
        np.testing.assert_array_equal(theirs[name], runs["jacobi"][name], err_msg=name)
    gap = np.abs(theirs["plant.output_speed"] - runs["gauss-seidel"]["plant.output_speed"])
    assert gap.max() > 1e-3  # Gauss-Seidel differs by design: no step of delay
