"""Figures of batch studies: labels with units, one line per value, failures left out."""

import numpy as np
import pytest

pytest.importorskip("pandas")

import pandas as pd

from cosim.batch.plots import column_label, plot_sensitivity, plot_sweep
from cosim.errors import ConfigurationError


def _table(masses, pedals):
    rows = [
        {
            "pedal": p,
            "plant.vehicle_mass": m,
            "engine_speed_drop_rpm": 100 * p + m / 100,
            "error": "",
        }
        for p in pedals
        for m in masses
    ]
    rows[0] = {**rows[0], "engine_speed_drop_rpm": np.nan, "error": "CosimStepError: stall"}
    return pd.DataFrame(rows)


def test_column_labels_carry_units():
    assert column_label("plant.vehicle_drawbar_force") == "plant.vehicle_drawbar_force [N]"
    assert (
        column_label("controller.control_sample_period") == "controller.control_sample_period [s]"
    )
    assert column_label("engine_speed_drop_rpm") == "engine speed drop [r/min]"
    assert column_label("max_pressure_difference_mpa") == "max pressure difference [MPa]"
    assert column_label("pedal") == "pedal opening [1]"


def test_plot_sweep_one_line_per_value_of_the_second_parameter():
    fig = plot_sweep(
        _table([5000.0, 6000.0, 7000.0], [0.3, 0.5]),
        "engine_speed_drop_rpm",
        "plant.vehicle_mass",
        "pedal",
    )
    (ax,) = fig.axes
    assert ax.get_xlabel() == "plant.vehicle_mass [kg]"
    assert ax.get_ylabel() == "engine speed drop [r/min]"
    assert [line.get_label() for line in ax.get_lines()] == ["pedal = 0.3", "pedal = 0.5"]
    assert len(ax.get_lines()[0].get_xdata()) == 2  # the failed run is left out
    assert "1 failed" in ax.get_title()


def test_plot_sweep_colours_a_second_parameter_with_many_values():
    fig = plot_sweep(
        _table([5000.0, 7000.0], list(np.linspace(0.2, 0.8, 10))),
        "engine_speed_drop_rpm",
        "plant.vehicle_mass",
        "pedal",
    )
    assert len(fig.axes) == 2  # the plot and its colour bar
    assert fig.axes[1].get_ylabel() == "engine speed drop [r/min]"


def test_plot_sweep_refuses_an_unknown_column():
    with pytest.raises(ConfigurationError, match=r"no column 'plant\.mass'"):
        plot_sweep(_table([5000.0], [0.5]), "engine_speed_drop_rpm", "plant.mass")


def test_plot_sensitivity_one_panel_per_metric():
    sobol = {"S1": 0.5, "S1_conf": 0.1, "ST": 0.6, "ST_conf": 0.1}
    indices = {m: {"a.x": sobol, "a.y": sobol} for m in ("start_time_s", "max_jerk_mps3")}
    fig = plot_sensitivity(indices)
    assert [ax.get_title() for ax in fig.axes] == ["start time", "peak jerk"]
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["a.x", "a.y"]
