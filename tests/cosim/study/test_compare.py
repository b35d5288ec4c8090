"""hmcvt compare: the strategies through the FMUs over loads (a small part of the grid)."""

import json
from pathlib import Path

import pytest

from cosim.cli.main import main
from cosim.errors import ConfigurationError
from cosim.study.compare import compare_strategies, comparison_summary
from cosim.study.plots import comparison_figure
from cosim.study.settings import StudySettings
from cosim.study.strategies import default_strategy, strategies, strategy_override
from fuzzy_ctrl.strategies import STRATEGIES

pytestmark = pytest.mark.integration
NAMES = strategies()  # the registry's, in code order


@pytest.fixture(scope="module")
def fmus(built_fmus) -> dict[str, Path]:
    return dict(built_fmus)


@pytest.fixture(scope="module")
def rows(fmus):
    settings = StudySettings(stop_time_s=15.0)
    return compare_strategies(
        fmus, drawbar_factors=(1.0, 1.1, 1.2), mass_factors=(1.0,), pedals=(0.5,), settings=settings
    )


def test_three_loads_one_pedal_every_strategy(rows):
    assert [(r["strategy"], r["drawbar_factor"]) for r in rows] == [
        (s, d) for s in NAMES for d in (1.0, 1.1, 1.2)
    ]
    assert not any(r["stalled"] for r in rows)  # the shared protection prevents every stall
    for name in NAMES:
        mine = [r for r in rows if r["strategy"] == name]
        drops = [r["engine_speed_drop_rpm"] for r in mine]
        assert drops == sorted(drops)  # more load, more drop
        assert [r["start_complete"] for r in mine] == [True, True, False]  # +20 %: impossible
        assert mine[1]["engine_speed_drop_rpm"] <= 1.2 * mine[0]["engine_speed_drop_rpm"]
        assert all(r["strategy"] == name for r in mine)


def test_summary_and_figure_show_each_strategy(rows):
    table = comparison_summary(rows).splitlines()
    assert [line.split()[0] for line in table[2:]] == list(NAMES)
    assert [line.split()[1:4] for line in table[2:]] == [["3", "0", "2"]] * len(NAMES)
    figure = comparison_figure(rows)
    assert [ax.get_title() for ax in figure.axes] == ["pedal 50 %"]


def test_strategy_names_are_checked_and_map_to_the_fmu_parameter(fmus, capsys, tmp_path):
    for s in STRATEGIES:
        assert strategy_override(s.name) == {"controller.control_strategy": int(s.code)}
    with pytest.raises(ConfigurationError, match=f"strategy must be one of {', '.join(NAMES)}"):
        compare_strategies(fmus, strategy_names=["bangbang"])
    argv = ["simulate", "--fmu-dir", str(next(iter(fmus.values())).parent), "--json"]
    argv += ["--out", str(tmp_path), "--no-plots", "--pedal", "0.5", "--stop-time", "2"]
    other = next(name for name in NAMES if name != default_strategy())
    assert main([*argv, "--strategy", other]) == 0
    assert json.loads(capsys.readouterr().out)[0]["strategy"] == other
    assert main(["compare", "--mass", "0"]) == 2
    assert "--mass factors must be within (0, 100), got [0.0]" in capsys.readouterr().err
