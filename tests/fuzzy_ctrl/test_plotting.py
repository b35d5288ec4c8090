import pytest

from fuzzy_ctrl.plotting import main, plot_surfaces, surface_data


def test_surface_data_shapes():
    data = surface_data(n=7)
    assert set(data) == {"intention", "rate"}
    assert all(a.shape == (7, 7) for arrays in data.values() for a in arrays)


def test_plot_surfaces_draws_two_axes():
    figure = pytest.importorskip("matplotlib.figure")
    fig = figure.Figure()
    plot_surfaces(fig, n=5)
    assert len(fig.axes) == 2


def test_plotting_main_writes_png(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "surfaces.png"
    assert main([str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert main([]) == 2
