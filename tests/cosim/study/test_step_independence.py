"""The study's metrics do not depend on the communication step (issue 20).

The three paper starts through the FMUs at every step that divides the controller's 60 ms
period: every metric equal within 1e-9 relative (1e-9 absolute near zero), every word and
flag equal. The plant locates its events and keeps its extrema inside its 5 ms RK4 sub-steps,
the controller reports its sample instants, so nothing is read off the coarser samples.
"""

import math
from pathlib import Path

import pytest

from cosim.study.runs import run_start
from cosim.study.settings import COUPLING, PAPER_PEDALS, StudySettings

pytestmark = pytest.mark.integration

STEPS_S = (0.005, 0.01, 0.02, 0.03, 0.06)


def _equal(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)
    return a == b


@pytest.mark.parametrize("pedal", PAPER_PEDALS)
def test_every_metric_is_the_same_at_every_step_dividing_the_period(built_fmus, pedal):
    runs = {h: run_start(built_fmus, pedal, StudySettings(step_size_s=h)) for h in STEPS_S}
    reference = runs[STEPS_S[0]].metrics.as_dict()
    assert reference["end_mode"] == "HM1" and math.isfinite(reference["start_time_s"])
    for h, result in runs.items():
        assert result.provenance["step_size_s"] == h
        got = result.metrics.as_dict()
        differ = [k for k in reference if not _equal(got[k], reference[k])]
        assert not differ, {k: (got[k], reference[k]) for k in differ} | {"step": h}
    coupled = run_start(built_fmus, pedal, StudySettings(step_size_s=COUPLING))
    assert coupled.provenance["step_size_s"] == 0.06
    same = runs[0.06].metrics.as_dict()
    assert all(_equal(v, same[k]) for k, v in coupled.metrics.as_dict().items())


def test_docs_show_the_step_effect_table_the_code_prints(built_fmus):
    """docs/cosim.md's table of moving pedal profiles, recomputed (figures to one unit)."""
    from printed import assert_printed_in

    from cosim.study.step_effect import step_effect_table

    doc = (Path(__file__).resolve().parents[3] / "docs" / "cosim.md").read_text()
    assert_printed_in(step_effect_table(built_fmus), doc, "docs/cosim.md")
