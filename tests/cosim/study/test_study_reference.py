"""The stored study reference: its tolerance passes another CPU's rounding, not a change."""

import numpy as np
import pytest
from study_reference import DECIMATION, REFERENCE, RTOL, column_differences

DTYPE = [("time", float), ("plant.engine_speed", float), ("controller.start_complete", bool)]


def _recording() -> np.ndarray:
    rec = np.zeros(5, DTYPE)
    rec["time"] = np.arange(5) * 0.005
    rec["plant.engine_speed"] = [170.0, -2.0, 0.0, 1e-3, 169.88748132994365]
    rec["controller.start_complete"] = [False, False, True, True, True]
    return rec


def test_last_bit_differences_are_within_the_tolerance():
    reference, got = _recording(), _recording()
    got["plant.engine_speed"] = np.nextafter(got["plant.engine_speed"], np.inf)
    got["plant.engine_speed"][2] = 1e-14  # through zero: the floor of 1e-12 x the peak
    assert column_differences(got, reference, "pedal 0.5") == []


@pytest.mark.parametrize("relative", [3 * RTOL, 1e-6])
def test_a_change_names_column_instant_values_and_allowance(relative):
    reference, got = _recording(), _recording()
    got["plant.engine_speed"][4] *= 1 + relative
    (line,) = column_differences(got, reference, "pedal 0.5")
    assert line.startswith("pedal 0.5, plant.engine_speed: worst at 0.020 s: ")
    assert "reference 169.88748132994365" in line and "allowed 3.4e-10" in line


def test_a_flag_or_length_change_is_named():
    reference, got = _recording(), _recording()
    got["controller.start_complete"][1] = True
    assert column_differences(got, reference, "p") == [
        "p, controller.start_complete: first differs at 0.005 s: True != False"
    ]
    assert column_differences(got[:4], reference, "p") == ["p: 4 rows, the reference has 5"]


def test_the_stored_reference_is_small_and_has_every_pedal():
    assert REFERENCE.stat().st_size < 300_000
    with np.load(REFERENCE) as stored:
        assert sorted(stored.files) == ["0.25", "0.5", "0.75", "rows"]
        assert len(stored["0.5"]) == (int(stored["rows"]) - 1) // DECIMATION + 1
        assert stored["0.5"]["time"][-1] == pytest.approx(30.0)
