"""The controller's event instants: sample instants of the start's events, -1 before."""

from test_shift_sequence import N_SET, Drive, T, _controller

from fuzzy_ctrl import SIGMA_FULL, ShiftPhase


def _first(rows, test):
    """Return the sample instant of the first row where ``test`` holds (-1 if none)."""
    return next((k * T for k, r in enumerate(rows) if test(r)), -1.0)


def test_instants_are_the_samples_where_the_outputs_change():
    d = Drive(_controller())
    assert d.c.outputs()["sigma_full_time"] == -1.0
    d.until(ShiftPhase.INERTIA)
    d.until(ShiftPhase.HM1, slip=0.0)
    rows, last = d.rows, d.rows[-1]
    assert last["sigma_full_time"] == _first(rows, lambda r: r["sigma_cmd"] >= SIGMA_FULL)
    assert last["shift_begin_time"] == _first(rows, lambda r: r["c1_engage"])
    assert last["c0_release_time"] == _first(rows, lambda r: r["c0_release"])
    assert 0.0 < last["sigma_full_time"] <= last["shift_begin_time"] < last["c0_release_time"]
    # sigma_cmd went straight to 1 and stayed: its last arrival is its first
    assert last["sigma_last_full_time"] == last["sigma_full_time"]
    # in HM1 sigma_cmd leaves 1: the start's instants hold
    for _ in range(30):
        d.step(slip=0.0, engine=1.1)
    assert d.rows[-1]["sigma_cmd"] < SIGMA_FULL
    for key in ("sigma_full_time", "sigma_last_full_time", "shift_begin_time"):
        assert d.rows[-1][key] == last[key]


class Rising(Drive):
    """A drive whose speed ratio keeps rising: the start never counts as complete."""

    def step(self, slip=None, engine=1.0, pedal=None):
        c, k = self.c, self.k
        n_t = c.outputs()["engine_speed_reference"] or N_SET * (1 - 0.105 * 0.55)
        u = {
            "pedal": self.pedal,
            "engine_speed": engine * n_t,
            "engine_speed_target": N_SET,
            "speed_ratio": 0.001 * k,
        }
        c.step(k * c.sample_time_s, c.sample_time_s, u)
        self.k += 1
        self.rows.append(c.outputs())
        return self.rows[-1]


def test_sigma_last_full_time_is_the_last_return_to_one_before_the_shift():
    d = Rising(_controller())
    while d.step()["sigma_cmd"] < SIGMA_FULL:
        pass
    first = d.rows[-1]["sigma_full_time"]
    assert d.rows[-1]["sigma_last_full_time"] == first == (len(d.rows) - 1) * T
    assert d.rows[-1]["shift_begin_time"] == -1.0
    d.step(engine=0.55)  # the stall protection backs sigma_cmd off below 1
    assert d.rows[-1]["sigma_cmd"] < SIGMA_FULL
    assert d.rows[-1]["sigma_last_full_time"] == -1.0  # below 1: no start end yet
    while d.step()["sigma_cmd"] < SIGMA_FULL:
        pass
    back = (len(d.rows) - 1) * T
    assert back > first
    assert d.rows[-1]["sigma_last_full_time"] == back
    assert d.rows[-1]["sigma_full_time"] == first  # the first arrival holds


def test_instants_survive_a_state_round_trip():
    d = Drive(_controller())
    d.until(ShiftPhase.FILL)
    state = d.c.get_state()
    again = _controller()
    again.set_state(state)
    assert again.outputs() == d.c.outputs()
