"""`hmcvt compare --held-out N`: the drawn scenarios, the tuned laws, the summary."""

import json
import math

import numpy as np
import pytest

from cosim.batch.held_out import (
    HELD_OUT_SETTINGS,
    PROFILES,
    Law,
    held_out_points,
    held_out_report,
    held_out_summary,
    law_of_file,
    summary_table,
)
from cosim.errors import ConfigurationError
from cosim.study.overrides import write_overrides
from hmcvt_plant import default_params

pd = pytest.importorskip("pandas")


def test_the_draw_is_seeded_within_its_bounds_and_cycles_the_profiles():
    points = held_out_points(30, seed=4)
    assert points == held_out_points(30, seed=4) != held_out_points(30, seed=5)
    vehicle = default_params().vehicle
    for k, p in enumerate(points):
        assert 0.25 <= p["pedal"] <= 0.75
        assert 0.8 <= p["plant.vehicle_drawbar_force"] / vehicle.drawbar_force <= 1.2
        assert 0.8 <= p["plant.vehicle_mass"] / vehicle.mass <= 1.2
        assert 0.0 <= p["plant.vehicle_draft_rise_force"] <= 2000.0
        assert p["pedal.profile"] == (0, 1, 3)[k % 3]  # step, ramp, tip-in
        if PROFILES[k % 3] == "tipin":
            assert p["pedal.tipin_release_opening"] == p["pedal"] < p["pedal.tipin_opening"]
    # a Latin hypercube: each tenth of the pedal range holds three of the 30
    tenths = np.floor((np.array([p["pedal"] for p in points]) - 0.25) / 0.05).clip(0, 9)
    assert np.bincount(tenths.astype(int), minlength=10).tolist() == [3] * 10


@pytest.mark.parametrize("n", [2, 3.5, True])
def test_too_few_scenarios_are_refused(n):
    with pytest.raises(ConfigurationError, match="held-out scenarios must be an integer >= 3"):
        held_out_points(n)


def test_a_tuned_file_gives_its_strategy_and_parameters(tmp_path):
    path = write_overrides(
        tmp_path / "chosen.txt",
        {"controller.control_strategy": 2, "controller.pi_proportional_gain": 1.5},
        ["a test"],
    )
    law = law_of_file(path)
    assert (law.label, law.strategy) == ("pi tuned", "pi")
    assert law.overrides() == {
        "controller.control_strategy": 2,
        "controller.pi_proportional_gain": "1.5",
    }
    bare = write_overrides(tmp_path / "bare.txt", {"controller.pi_reset_rate": 0.2}, [])
    with pytest.raises(ConfigurationError, match="names its strategy"):
        law_of_file(bare)


def test_the_summary_counts_and_measures_by_law():
    stall_rpm = 450.0
    table = pd.DataFrame(
        {
            "law": ["a", "a", "a", "b"],
            "profile": ["step", "ramp", "step", "step"],
            "pedal": [0.5, 0.5, 0.25, 0.75],
            "start_complete": [1.0, 1.0, 0.0, 1.0],
            "stalled": [0.0, 0.0, 1.0, 0.0],
            "start_time_s": [12.0, 15.0, math.nan, 7.0],
            "engine_speed_drop_rpm": [100.0, 300.0, 900.0, 50.0],
            "min_engine_speed_rpm": [1500.0, 1300.0, 450.0, 1700.0],
            "max_jerk_mps3": [2.0, 3.0, 9.0, 1.0],
            "error": ["", "", "", ""],
        }
    )
    a, b = held_out_summary(table)
    assert (a["runs"], a["completed"], a["stalls"]) == (3, 2, 1)
    assert a["worst_drop_rpm"] == 300.0 and a["worst_jerk_mps3"] == 3.0  # the stall left out
    assert a["worst_drop_completed_rpm"] == 300.0 and b["worst_drop_completed_rpm"] == 50.0
    assert a["stall_margin"] == pytest.approx(450.0 / stall_rpm)
    # only the completed step start counts against the paper's curve (11 s at 50 %)
    assert a["start_time_error_rms"] == pytest.approx(1.0 / 11.0)
    assert b["start_time_error_worst"] == pytest.approx(0.0)
    assert b["stall_margin"] == pytest.approx(1700.0 / stall_rpm)


@pytest.mark.integration
def test_held_out_rows_equal_the_study_runs(built_fmus, dask_cluster, tmp_path):
    """Each row is the study's own run of that scenario (the serial path), law by law."""
    from cosim.batch.options import BatchOptions
    from cosim.study.runs import run_start

    tuned = law_of_file(
        write_overrides(
            tmp_path / "chosen.txt",
            {"controller.control_strategy": 1, "controller.ramp_rate_pedal_50": 0.12},
            [],
        )
    )
    laws = [Law("ramp", "ramp"), tuned]
    fmu_dir = built_fmus["HmcvtPlant"].parent
    options = BatchOptions(fmu_dir=fmu_dir, scheduler=dask_cluster)
    result = held_out_report(laws, 3, tmp_path / "out", seed=2, options=options)
    assert "ramp tuned" in summary_table(result["summary"]).splitlines()[3]
    assert result["errors"] == []
    table = pd.read_csv(tmp_path / "out" / "held_out.csv", keep_default_na=False)
    assert list(table["law"]) == ["ramp"] * 3 + ["ramp tuned"] * 3
    points = held_out_points(3, seed=2)
    for k, law in enumerate(laws):
        for j, point in enumerate(points):
            overrides = {n: v for n, v in point.items() if n != "pedal"} | law.overrides()
            ran = run_start(built_fmus, point["pedal"], HELD_OUT_SETTINGS, overrides=overrides)
            ran = ran.metrics.display()
            row = table.iloc[3 * k + j]
            for name in ("engine_speed_drop_rpm", "min_engine_speed_rpm", "max_jerk_mps3"):
                assert float(row[name]) == pytest.approx(ran[name], rel=1e-9)
    saved = json.loads((tmp_path / "out" / "held_out.json").read_text())
    assert saved == json.loads(json.dumps(result))
    assert [s["law"] for s in saved["summary"]] == ["ramp", "ramp tuned"]
    assert saved["scenarios"] == points


def test_the_readme_and_docs_show_the_stored_held_out_result():
    """The README's and docs/tune.md's table is `summary_table` of docs/data/held_out.json,
    whose laws are the parameter files in docs/data/tuned/ and the defaults."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    saved = json.loads((root / "docs" / "data" / "held_out.json").read_text())
    table = summary_table(saved["summary"])
    for doc in ("README.md", "docs/tune.md"):
        assert table in (root / doc).read_text(), doc
    drawn = held_out_points(60, seed=saved["seed"])  # the same draw, to the last bits kept
    assert [sorted(p) for p in saved["scenarios"]] == [sorted(p) for p in drawn]
    for kept, now in zip(saved["scenarios"], drawn, strict=True):
        assert kept == pytest.approx({k: float(v) for k, v in now.items()}, rel=1e-12)
    for law in saved["laws"][3:]:
        name = law["label"].split()[0]
        assert law_of_file(root / "docs" / "data" / "tuned" / f"{name}.txt").overrides() == {
            k: str(v) if k != "controller.control_strategy" else v
            for k, v in law["overrides"].items()
        }
