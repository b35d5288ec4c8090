"""Global sensitivity: Sobol and Morris against analytic truths, and on the toolkit's FMUs."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("SALib")

from cosim.batch.sensitivity import sensitivity_design, sensitivity_indices, sensitivity_table
from cosim.batch.sweep import Dimension
from cosim.cli.main import main
from cosim.errors import ConfigurationError

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1


def _ishigami(x: np.ndarray) -> np.ndarray:
    return (
        np.sin(x[:, 0])
        + ISHIGAMI_A * np.sin(x[:, 1]) ** 2
        + ISHIGAMI_B * x[:, 2] ** 4 * np.sin(x[:, 0])
    )


def _ishigami_indices() -> tuple[list[float], list[float]]:
    """Analytic first- and total-order indices of the Ishigami function (Sobol' 1999)."""
    a, b, pi4 = ISHIGAMI_A, ISHIGAMI_B, math.pi**4
    v1 = 0.5 * (1 + b * pi4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * (1 / 18 - 1 / 50)
    total = v1 + v2 + v13
    return [v1 / total, v2 / total, 0.0], [(v1 + v13) / total, v2 / total, v13 / total]


def test_sobol_indices_of_the_ishigami_function_match_the_published_values():
    names = ("ishigami.x1", "ishigami.x2", "ishigami.x3")
    dims = [Dimension(n, low=-math.pi, high=math.pi) for n in names]
    design = sensitivity_design(dims, 1024, "sobol", seed=1)
    assert design.samples.shape == (1024 * (3 + 2), 3)
    found = sensitivity_indices(design, _ishigami(design.samples))
    first, total = _ishigami_indices()
    assert np.allclose(first, [0.3139, 0.4424, 0.0], atol=5e-4)  # the published values
    # SALib's own Ishigami test tolerance: atol 0.05
    np.testing.assert_allclose([found[n]["S1"] for n in names], first, atol=0.05)
    np.testing.assert_allclose([found[n]["ST"] for n in names], total, atol=0.05)


def test_morris_elementary_effects_of_a_linear_function_are_its_slopes():
    dims = [Dimension(f"lin.x{i}", low=0.0, high=1.0) for i in range(3)]
    design = sensitivity_design(dims, 10, "morris", seed=2)
    assert design.samples.shape == (10 * (3 + 1), 3)
    y = design.samples @ np.array([3.0, 0.5, 0.0])
    found = sensitivity_indices(design, y)
    np.testing.assert_allclose([found[f"lin.x{i}"]["mu_star"] for i in range(3)], [3, 0.5, 0])
    np.testing.assert_allclose([found[f"lin.x{i}"]["sigma"] for i in range(3)], 0, atol=1e-12)


def test_listed_values_are_a_uniform_choice_and_single_values_are_fixed():
    dims = [
        Dimension("pedal", (0.6,)),
        Dimension("controller.control_sample_period", (0.05, 0.055, 0.06)),
        Dimension("plant.vehicle_mass", low=5000.0, high=7000.0),
    ]
    design = sensitivity_design(dims, 64, "sobol")
    points = design.points()
    assert len(points) == 64 * 4 and design.problem["names"] == [d.name for d in dims[1:]]
    assert {p["pedal"] for p in points} == {0.6}
    periods = [p["controller.control_sample_period"] for p in points]
    counts = [periods.count(v) for v in (0.05, 0.055, 0.06)]
    assert sum(counts) == len(points) and min(counts) > len(points) / 4
    masses = np.array([p["plant.vehicle_mass"] for p in points])
    assert 5000 <= masses.min() and masses.max() <= 7000


@pytest.mark.parametrize(
    ("samples", "method", "dims", "match"),
    [
        (50, "sobol", [Dimension("a.b", low=0.0, high=1.0)], "power of 2, e.g. 64"),
        (8, "fast", [Dimension("a.b", low=0.0, high=1.0)], "method must be one of"),
        (8, "sobol", [Dimension("a.b", (1.0,))], "at least one dimension"),
        (1, "morris", [Dimension("a.b", low=0.0, high=1.0)], "integer >= 2"),
    ],
)
def test_sensitivity_design_refuses_bad_settings(samples, method, dims, match):
    with pytest.raises(ConfigurationError, match=match):
        sensitivity_design(dims, samples, method)


def test_sensitivity_table_has_a_row_per_parameter_and_two_columns_per_metric():
    indices = {
        "engine_speed_drop_rpm": {
            "plant.vehicle_drawbar_force": {"S1": 0.8, "S1_conf": 0.1, "ST": 0.9, "ST_conf": 0.12},
            "plant.vehicle_mass": {"S1": 0.0, "S1_conf": 0.01, "ST": None, "ST_conf": None},
        }
    }
    lines = sensitivity_table(indices).splitlines()
    assert lines[0] == "| parameter | engine speed drop S1 | engine speed drop ST |"
    assert lines[2] == "| `plant.vehicle_drawbar_force` | 0.80 ± 0.10 | 0.90 ± 0.12 |"
    assert lines[3] == "| `plant.vehicle_mass` | 0.00 ± 0.01 | - |"


def test_cli_sensitivity_refuses_bad_input(capsys):
    args = ["sensitivity", "--param", "plant.vehicle_mass=5000:7000", "--samples", "12"]
    assert main(args) == 2
    assert "sobol needs samples a power of 2" in capsys.readouterr().err


@pytest.mark.integration
def test_drawbar_pull_sets_the_engine_speed_drop_an_inert_parameter_does_not(
    built_fmus, dask_cluster, tmp_path, capsys
):
    plot = tmp_path / "indices.png"
    status = main(
        [
            *("sensitivity", "--pedal", "0.75", "--samples", "8", "--stop-time", "3"),
            *("--param", "plant.vehicle_drawbar_force=23000:30000"),
            *("--param", "plant.engine_stall_speed=35:45"),  # never reached: inert
            *("--scheduler", dask_cluster, "--fmu-dir", str(built_fmus["HmcvtPlant"].parent)),
            *("--json", "--plot", str(plot), "--out", str(tmp_path / "runs.csv")),
        ]
    )
    out, err = capsys.readouterr()
    assert status == 1  # a 3 s run completes no start: the start time is not analysed
    assert "start_time_s not analysed: 32 of 32 runs" in err
    indices = json.loads(out)
    assert set(indices) == {"engine_speed_drop_rpm", "max_jerk_mps3"}
    drop = indices["engine_speed_drop_rpm"]
    assert drop["plant.engine_stall_speed"]["ST"] == 0.0
    assert drop["plant.vehicle_drawbar_force"]["ST"] > 0.5
    assert plot.stat().st_size > 0
    assert len((tmp_path / "runs.csv").read_text().splitlines()) == 1 + 32


@pytest.mark.parametrize(
    ("marker", "stored"),
    [("sobol", "sensitivity.json"), ("morris", "sensitivity_morris_pedal25.json")],
)
def test_readme_tables_are_the_stored_results_of_the_documented_commands(marker, stored):
    root = Path(__file__).resolve().parents[3]
    readme = (root / "README.md").read_text(encoding="utf-8")
    begin, end = f"<!-- BEGIN sensitivity {marker} -->\n", f"\n<!-- END sensitivity {marker} -->"
    shown = readme[readme.index(begin) + len(begin) : readme.index(end)]
    indices = json.loads((root / "docs" / "data" / stored).read_text(encoding="utf-8"))
    assert shown == sensitivity_table(indices)
    assert set(indices) <= {"start_time_s", "engine_speed_drop_rpm", "max_jerk_mps3"}
