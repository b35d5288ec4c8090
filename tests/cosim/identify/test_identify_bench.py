"""``hmcvt identify`` on the plant FMU: bench through the master, report, files, round trips."""

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest
from printed import assert_printed_in

from cosim.cli.main import main
from cosim.engine.recorder import read_csv
from cosim.errors import ConfigurationError
from cosim.identify import (
    EQ9_MODEL,
    PAPER_STRUCTURE,
    BenchConditions,
    BenchStep,
    ContinuousModel,
    bench_params,
    bench_plant_parameters,
    identify_bench,
    run_bench,
)
from cosim.identify.workflow import report_text
from cosim.study.overrides import read_overrides
from hmcvt_plant import Plant, default_params
from hmcvt_plant.dynamics import ModelConstants
from hmcvt_plant.identified import EQ9_GAIN
from hmcvt_plant.linear import analytic_transfer
from hmcvt_plant.plant_ports import CLUTCH_START

README = Path(__file__).resolve().parents[3] / "README.md"
RATIO, SIGMA_CMD = Plant.ports.speed_ratio.name, Plant.ports.sigma_cmd.name


def _cli_json(argv: list[str]) -> dict:
    """Run ``hmcvt <argv> --json`` in process; return the parsed report."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main([*argv, "--json"]) == 0
    return json.loads(out.getvalue())


@pytest.fixture(scope="module")
def fmu_dir(built_fmus):
    return str(next(iter(built_fmus.values())).parent)


@pytest.fixture(scope="module")
def held(fmu_dir, tmp_path_factory):
    """``hmcvt identify --out DIR --json`` (engine held, the defaults): (report, DIR)."""
    out = tmp_path_factory.mktemp("identify_held")
    return _cli_json(["identify", "--fmu-dir", fmu_dir, "--out", str(out)]), out


@pytest.fixture(scope="module")
def free(fmu_dir):
    """``hmcvt identify --bench free --json``: the report."""
    return _cli_json(["identify", "--bench", "free", "--fmu-dir", fmu_dir])


# ------------------------------------------------------------------ bench conditions
def test_bench_params_keep_the_motor_shaft_inertia_and_load():
    p = default_params()
    on_bench = bench_params(p, "held", 0.5)
    c, cb = ModelConstants.from_params(p), ModelConstants.from_params(on_bench)
    assert cb.inertia == pytest.approx(c.inertia, rel=1e-12)
    assert cb.resistance == pytest.approx(c.resistance, rel=1e-12)
    assert on_bench.vehicle.drawbar_force == 0.0 and on_bench.engine.bench_mode == 1
    assert on_bench.vehicle.bench_torque == pytest.approx(1356.9, abs=0.1)  # N*m at the output
    assert on_bench.driveline.output_inertia == pytest.approx(10.63, abs=0.01)
    assert on_bench.initial.pedal == 0.5


def test_bench_plant_parameters_follow_the_tractor_and_refuse_what_the_bench_sets():
    cond = BenchConditions(engine="free", pedal=0.25)
    heavy = bench_plant_parameters(cond, {"vehicle_drawbar_force": 30000.0, "plant_model": 1})
    assert "engine_bench_mode" not in heavy and heavy["initial_pedal"] == 0.25  # free = default
    assert heavy["plant_model"] == 1 and heavy["vehicle_drawbar_force"] == 0.0
    assert heavy["vehicle_bench_torque"] > bench_plant_parameters(cond)["vehicle_bench_torque"]
    with pytest.raises(ConfigurationError, match=r"plant.engine_bench_mode is set by the bench"):
        bench_plant_parameters(cond, {"engine_bench_mode": 1})


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"engine": "loose"}, "bench engine must be one of held, free, got 'loose'"),
        ({"pedal": 1.2}, "bench pedal opening must be within [0, 1], got 1.2"),
        ({"sample_s": 0.0}, "bench sample_s must be a finite number > 0 s, got 0.0"),
        ({"ramp_s": 8.5}, "bench ramp_s + pre_s (9 s) must not exceed step_time_s (8.5 s)"),
        ({"estimation": (BenchStep(0.5, 0.6),)}, "at least two estimation steps"),
        ({"validation": (BenchStep(0.4, 0.4),)}, "sigma must change at the step"),
        ({"validation": (BenchStep(0.4, 1.5),)}, "sigma after the step must be within [0, 1]"),
        ({"validation": ((0.4, 0.5),)}, "bench steps must be BenchStep(sigma_before, sigma_after)"),
        ({"post_s": 0.0123}, "bench post_s (0.0123 s) must be a whole number of samples"),
    ],
)
def test_bench_conditions_refuse_bad_values(kwargs, message):
    with pytest.raises(ConfigurationError) as info:
        BenchConditions(**kwargs)
    assert any(message in p for p in info.value.problems), info.value.problems


# ------------------------------------------------------------------ acquisition
@pytest.mark.integration
def test_bench_records_pair_the_held_command_with_the_plant_library(built_fmus):
    """The FMU bench equals the plant library stepped with the command of the record.

    Truth: the library plant on the same bench, with sigma_cmd = the table's value at
    the end of each step (the Gauss-Seidel convention), and a record whose input is
    sigma_before up to the step instant and sigma_after from it on.
    """
    cond = BenchConditions(
        engine="free",
        pedal=0.6,
        estimation=(BenchStep(0.4, 0.5), BenchStep(0.3, 0.4)),
        validation=(BenchStep(0.35, 0.45),),
        ramp_s=1.0,
        step_time_s=2.0,
        pre_s=0.2,
        post_s=0.5,
    )
    run = run_bench(built_fmus, cond)[0]
    t, u, y = run.test.time_s, run.test.u, run.test.y
    np.testing.assert_allclose(t, 1.8 + 0.005 * np.arange(141), rtol=0, atol=1e-12)
    assert np.all(u[t < 2.0 - 1e-9] == 0.4) and np.all(u[t > 2.0 - 1e-9] == 0.5)
    plant = Plant(bench_params(default_params(), "free", 0.6))
    h, ratio = 0.005, {}
    for k in range(round(2.5 / h) + 1):
        tk = k * h
        ratio[k] = plant.outputs()[RATIO]
        command = 0.4 * min(1.0, (tk + h) / 1.0) if tk < 2.0 - 1e-9 else 0.5
        plant.step(tk, h, {"pedal": 0.6, SIGMA_CMD: command, **CLUTCH_START})
    np.testing.assert_allclose(y, [ratio[round(tk / h)] for tk in t], rtol=0, atol=1e-12)


# ------------------------------------------------------------------ identification
@pytest.mark.integration
def test_identify_engine_held_recovers_eq9_within_10_percent(held):
    """Issue 10: engine held, poles and DC gain within 10 % of eq. 9, validation fit >= 95 %."""
    report, _ = held
    assert report["eq9"]["max_pole_error"] < 0.10 and abs(report["eq9"]["dc_gain_error"]) < 0.10
    assert report["validation_fit_percent"] >= 95.0
    assert report["selected"]["n_poles"] == 3
    assert report["bench"]["engine"] == "held" and report["bench"]["engine_bench_mode"] == 1
    for key in ("K", "a3", "a2", "a1", "poles", "fit_percent", "structure", "bench"):
        assert key in report


@pytest.mark.integration
def test_identify_engine_held_is_the_analytic_linearisation(held):
    """With the engine held the plant is linear: the fit is G = G1 G2 of docs/plant.md 4."""
    report, _ = held
    num, den = analytic_transfer(default_params())
    got = [report["K"], report["a3"], report["a2"], report["a1"]]
    np.testing.assert_allclose(got, [num[0], *den[:3]], rtol=1e-3)


@pytest.mark.integration
def test_identify_engine_free_recovers_eq9_within_10_percent(free):
    """The default calibration (docs/identify.md 5): engine free, also within 10 % of eq. 9."""
    assert free["bench"]["engine"] == "free" and free["bench"]["engine_bench_mode"] == 0
    assert free["eq9"]["max_pole_error"] < 0.10 and abs(free["eq9"]["dc_gain_error"]) < 0.10
    assert free["validation_fit_percent"] > 95.0


@pytest.mark.integration
def test_identify_engine_free_is_better_damped_than_engine_held(held, free):
    """docs/identify.md 4: free on its governor the engine damps the step."""
    overshoot = {
        name: next(c for c in r["candidates"] if c["structure"] == "P3")["step"][
            "overshoot_percent"
        ]
        for name, r in (("held", held[0]), ("free", free))
    }
    assert overshoot["free"] < EQ9_MODEL.step_metrics().overshoot_percent < overshoot["held"]


@pytest.mark.integration
@pytest.mark.parametrize("which", ["held", "free"])
def test_readme_shows_the_identify_output(held, free, which):
    report = held[0] if which == "held" else free
    report = {**report, "files": None}
    assert_printed_in(report_text(report), README.read_text(), README.name)


@pytest.mark.integration
def test_identify_out_writes_data_model_parameters_and_figure(held):
    report, out = held
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "estimation_1.csv",
        "estimation_2.csv",
        "identified_model.json",
        "identified_model.txt",
        "identify.png",
        "validation_1.csv",
    ]
    saved = json.loads((out / "identified_model.json").read_text())
    assert saved["K"] == report["K"] and saved["files"]["figure"] == str(out / "identify.png")
    overrides = read_overrides(out / "identified_model.txt")
    assert overrides["plant.plant_model"] == "1"
    assert float(overrides["plant.identified_gain"]) == report["K"]  # exact (repr)
    assert [float(overrides[f"plant.identified_a{k}"]) for k in (3, 2, 1)] == [
        report["a3"],
        report["a2"],
        report["a1"],
    ]
    rec = read_csv(out / "validation_1.csv")
    assert rec.dtype.names[:3] == ("time", SIGMA_CMD, RATIO) and rec.size == 701


@pytest.mark.integration
def test_identify_data_on_the_written_bench_files_gives_the_same_model(held):
    """The bench's CSV files through ``--data`` (last file held out) give the bench's model."""
    report, out = held
    files = [str(out / f) for f in ("estimation_1.csv", "estimation_2.csv", "validation_1.csv")]
    args = ["identify", *[a for f in files for a in ("--data", f)]]
    again = _cli_json([*args, "--time", "time", "--input", SIGMA_CMD, "--output", RATIO])
    assert again["bench"] is None and again["data"]["validation"] == files[-1:]
    for key in ("K", "a3", "a2", "a1", "validation_fit_percent"):
        assert again[key] == pytest.approx(report[key], rel=1e-9), key
    assert again["structure"] == report["structure"]


@pytest.mark.integration
def test_identified_model_back_in_the_study_follows_the_model(held, fmu_dir, tmp_path):
    """identify -> parameter file -> ``hmcvt simulate --set-file``: the plant is the model."""
    _, out = held
    argv = ["simulate", "--set-file", str(out / "identified_model.txt"), "--pedal", "0.5"]
    argv += ["--stop-time", "3", "--no-plots", "--fmu-dir", fmu_dir, "--out", str(tmp_path)]
    assert main(argv) == 0
    rec = read_csv(tmp_path / "start_pedal50.csv")
    overrides = read_overrides(out / "identified_model.txt")
    k, a3, a2, a1 = (float(overrides[f"plant.identified_{n}"]) for n in ("gain", "a3", "a2", "a1"))
    u = rec[f"controller.{SIGMA_CMD}"][1:]  # the command held over [t, t + h)
    y = ContinuousModel([k], [a3, a2, a1, 1.0]).simulate(rec["time"][:-1], u)
    assert np.max(np.abs(u)) > 0.05  # the controller moved sigma_cmd
    np.testing.assert_allclose(rec[f"plant.{RATIO}"][:-1], y, rtol=0, atol=1e-9)
    assert np.all(rec["plant.hm0_end_speed_ratio"] == k)


@pytest.mark.integration
def test_identify_bench_recovers_the_identified_mode_exactly(held, fmu_dir):
    """The bench on the plant's identified mode returns its coefficients (a linear model)."""
    _, out = held
    overrides = read_overrides(out / "identified_model.txt")
    ident = identify_bench(fmu_dir=fmu_dir, overrides=overrides, structures=[PAPER_STRUCTURE])
    got = [ident.result.K, ident.result.a3, ident.result.a2, ident.result.a1]
    want = [float(overrides[f"plant.identified_{n}"]) for n in ("gain", "a3", "a2", "a1")]
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert "plant.plant_model=1" in ident.source_text()
    assert ident.result.K != pytest.approx(EQ9_GAIN, rel=0.01)  # not eq. 9: the held bench's
