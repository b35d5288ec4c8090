"""Tests of cosim.identify against independent truths (scipy.signal, analytic values)."""

import json
import math
import pickle

import numpy as np
import pytest
from conftest import EQ9_SAMPLE_S, eq9_step
from scipy import signal

from cosim.engine.recorder import write_csv
from cosim.errors import CosimError, IdentificationError, StepDataError
from cosim.identify import (
    PAPER_STRUCTURE,
    ContinuousModel,
    StepTest,
    Structure,
    candidate_structures,
    fit_percent,
    identify,
    load_csv,
    lowpass,
    plot_identification,
    remove_offsets,
    resample,
    residual_check,
    step_metrics,
    trim,
)
from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN

EQ9 = np.array([EQ9_GAIN, *EQ9_DENOMINATOR[:3]])  # K, a3, a2, a1


def coefficients(result):
    return np.array([result.K, result.a3, result.a2, result.a1])


def ramp_test(n=100, h=0.01, name="ramp"):
    t = h * np.arange(n)
    return StepTest(t, (t >= 0.2).astype(float), np.minimum(t, 0.5), name)


# ---------------------------------------------------------------- simulation
def test_model_simulate_matches_lsim_with_zoh_input():
    t, u, _ = eq9_step(0.1, 0.5)
    u = u + 0.05 * np.sin(7.0 * t)  # not only a step
    _, ref, _ = signal.lsim(
        signal.TransferFunction([EQ9_GAIN], EQ9_DENOMINATOR), u, t, interp=False
    )
    got = ContinuousModel([EQ9_GAIN], EQ9_DENOMINATOR).simulate(t, u)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("delay_s", [0.0123, 0.02, 0.0025])
def test_model_simulate_fractional_delay_matches_oversampled_lsim(delay_s):
    """The delayed ZOH input on a 200x finer grid, simulated by lsim, is the truth."""
    t, u, _ = eq9_step(0.1, 0.5, 1.5)
    q = 200
    fine = np.arange((t.size - 1) * q + 1) * (EQ9_SAMPLE_S / q)
    shift = round(delay_s / (EQ9_SAMPLE_S / q))
    held = np.repeat(u, q)[: fine.size]
    delayed = np.r_[np.zeros(shift), held][: fine.size]
    tf = signal.TransferFunction([EQ9_GAIN, 2 * EQ9_GAIN], EQ9_DENOMINATOR)
    _, ref, _ = signal.lsim(tf, delayed, fine, interp=False)
    got = ContinuousModel(tf.num, tf.den, delay_s).simulate(t, u)
    np.testing.assert_allclose(got, ref[::q], rtol=0, atol=1e-10)


def test_model_simulate_biproper_has_direct_feedthrough():
    t = 0.01 * np.arange(200)
    u = (t >= 0.5).astype(float)
    model = ContinuousModel([0.4, 2.0], [0.2, 1.0])  # 2 (0.2 s + 1) / (0.2 s + 1) ... = 2
    tf = signal.TransferFunction([0.4, 2.0], [0.2, 1.0])
    _, ref, _ = signal.lsim(tf, u, t, interp=False)
    np.testing.assert_allclose(model.simulate(t, u), ref, atol=1e-12)
    assert model.simulate(t, u)[50] == pytest.approx(2.0)  # jumps at the step


def test_model_properties_and_errors():
    m = ContinuousModel([0.506], [0.00144, 0.02682, 0.33306, 2.0])  # eq. 9 times 2
    np.testing.assert_allclose(m.den, EQ9_DENOMINATOR)
    assert m.dc_gain == pytest.approx(EQ9_GAIN)
    np.testing.assert_allclose(
        sorted(m.poles, key=lambda p: p.imag), sorted(np.roots(EQ9_DENOMINATOR), key=np.imag)
    )
    assert m.is_stable
    with pytest.raises(IdentificationError, match="proper"):
        ContinuousModel([1.0, 2.0, 3.0], [1.0, 1.0])
    with pytest.raises(IdentificationError, match="finite"):
        ContinuousModel([math.nan], [1.0, 1.0])
    with pytest.raises(IdentificationError, match="delay_s must be finite and >= 0"):
        ContinuousModel([1.0], [1.0, 1.0], -0.1)
    with pytest.raises(IdentificationError, match="uniform time grid"):
        m.simulate(np.r_[0.0, 0.1, 0.3], np.ones(3))
    with pytest.raises(IdentificationError, match="finite with a non-zero constant term"):
        ContinuousModel([], [1.0, 1.0])
    with pytest.raises(IdentificationError, match="step metrics need a stable model"):
        ContinuousModel([1.0], [1.0, -1.0]).step_metrics()
    static = ContinuousModel([2.0], [1.0])
    np.testing.assert_array_equal(static.simulate(np.arange(3.0), np.ones(3)), [2.0, 2.0, 2.0])


def test_step_metrics_of_eq9_match_an_independent_step_response():
    t = np.linspace(0.0, 3.0, 30001)
    _, y = signal.step(signal.TransferFunction([EQ9_GAIN], EQ9_DENOMINATOR), T=t)
    overshoot = 100.0 * (y.max() / EQ9_GAIN - 1.0)
    outside = np.flatnonzero(np.abs(y - EQ9_GAIN) > 0.05 * EQ9_GAIN)
    m = ContinuousModel([EQ9_GAIN], EQ9_DENOMINATOR).step_metrics()
    assert m.overshoot_percent == pytest.approx(overshoot, abs=1e-3)
    assert 11.5 < m.overshoot_percent < 11.7  # docs/paper.md section 3: 11.6 %
    assert m.settling_time_s == pytest.approx(t[outside[-1]], abs=2e-4)
    assert 0.49 < m.settling_time_s < 0.51  # docs/paper.md section 3: about 0.5 s
    assert m.final_value == EQ9_GAIN
    first = ContinuousModel([1.0], [0.5, 1.0]).step_metrics()  # analytic first order
    assert first.overshoot_percent == 0.0
    assert first.settling_time_s == pytest.approx(0.5 * math.log(20.0), rel=1e-4)
    assert first.rise_time_s == pytest.approx(0.5 * math.log(9.0), rel=1e-4)


def test_step_metrics_on_data_measures_from_the_step():
    t = np.linspace(0.0, 5.0, 5001)
    y = np.where(t >= 1.0, 1.0 - np.exp(-(t - 1.0) / 0.2), 0.0)
    m = step_metrics(t, y, 1.0, 1.0)
    assert m.settling_time_s == pytest.approx(0.2 * math.log(20.0), abs=1e-5)
    with pytest.raises(IdentificationError, match="final value 0"):
        step_metrics(t, y, 1.0, 0.0)


# ---------------------------------------------------------------- structures
def test_structures_are_the_twelve_candidates_with_the_paper_one():
    names = [s.name for s in candidate_structures()]
    assert len(set(names)) == 12
    assert {"P1", "P2Z1", "P3", "P3Z1D", "P1D"} <= set(names)
    assert PAPER_STRUCTURE.name == "P3" and PAPER_STRUCTURE in candidate_structures()
    s = Structure(2, 1, True)
    assert s.n_params == 5
    model = s.model(np.array([0.5, 0.3, 0.02, 0.1, 0.04]))
    np.testing.assert_allclose(model.den, [0.02, 0.3, 1.0])
    np.testing.assert_allclose(model.num, [0.05, 0.5])
    assert model.delay_s == 0.04
    np.testing.assert_allclose(s.theta(model), [0.5, 0.3, 0.02, 0.1, 0.04])
    with pytest.raises(IdentificationError, match="1 to 3 poles and 0 or 1 zero"):
        Structure(4, 0, False)


# ---------------------------------------------------------------- identification on eq. 9
def test_identify_noise_free_recovers_eq9_within_2_percent(eq9_identified):
    r = eq9_identified
    np.testing.assert_allclose(coefficients(r), EQ9, rtol=0.02)
    np.testing.assert_allclose(coefficients(r), EQ9, rtol=1e-6)  # in fact exactly
    assert r.structure == "P3" and r.selected is r.paper
    assert r.fit_percent > 99.999 and r.validation_fit_percent > 99.999
    np.testing.assert_allclose(
        sorted(r.poles, key=lambda p: p.imag),
        sorted(np.roots(EQ9_DENOMINATOR), key=np.imag),
        rtol=1e-6,
    )


def test_identify_noise_free_reports_every_candidate(eq9_identified):
    r = eq9_identified
    assert [c.name for c in r.candidates] == [
        "P1", "P1Z1", "P1D", "P1Z1D", "P2", "P2Z1", "P2D", "P2Z1D", "P3", "P3Z1", "P3D", "P3Z1D"
    ]  # fmt: skip
    by_name = {c.name: c for c in r.candidates}
    for n in (1, 2):  # too few poles: clearly worse, and BIC says so
        assert by_name[f"P{n}"].validation_fit_percent < 97.0
        assert by_name[f"P{n}"].bic > by_name["P3"].bic + 1000.0
    # the 3-pole extensions fit as well (b1 -> 0, Td -> 0): parsimony picks P3
    for name in ("P3Z1", "P3D", "P3Z1D"):
        assert by_name[name].validation_fit_percent > 99.99
    assert all(math.isfinite(c.bic) and math.isfinite(c.aic) for c in r.candidates)


def test_identify_30db_recovers_eq9_within_10_percent(eq9_noisy_identified):
    r = eq9_noisy_identified
    np.testing.assert_allclose(coefficients(r), EQ9, rtol=0.10)
    assert r.fit_percent > 90.0 and r.validation_fit_percent > 90.0
    assert r.selected.structure.n_poles == 3
    assert r.structure == "P3"  # BIC alone prefers it here
    assert r.selected is min(r.candidates, key=lambda c: c.bic)
    check = r.paper.residual_checks[0]  # white noise: well within 1.5 x the 99 % bound
    assert np.max(np.abs(check.autocorrelation)) < 1.5 * check.bound
    assert np.max(np.abs(check.cross_correlation)) < 1.5 * check.bound


def test_identify_30db_residuals_of_too_simple_models_are_coloured(eq9_noisy_identified):
    by_name = {c.name: c for c in eq9_noisy_identified.candidates}
    for name in ("P1", "P2"):
        check = by_name[name].residual_checks[0]
        assert np.max(np.abs(check.autocorrelation)) > 3.0 * check.bound


def test_identify_always_fits_the_paper_structure(eq9_tests):
    r = identify(*eq9_tests, structures=[Structure(1, 0, False)])
    assert [c.name for c in r.candidates] == ["P1", "P3"]
    assert r.structure == "P3"
    np.testing.assert_allclose(coefficients(r), EQ9, rtol=1e-6)


def test_identify_larger_structure_never_fits_worse_than_a_nested_one(eq9_noisy_identified):
    by_name = {c.name: c for c in eq9_noisy_identified.candidates}
    for small, big in (("P2", "P2Z1"), ("P2", "P2D"), ("P2D", "P2Z1D"), ("P3", "P3Z1D")):
        assert by_name[big].fit_percent >= by_name[small].fit_percent - 1e-9


def test_identify_as_dict_is_json_ready(eq9_noisy_identified):
    d = eq9_noisy_identified.as_dict()
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert {"K", "a3", "a2", "a1", "poles", "fit_percent", "validation_fit_percent"} <= set(back)
    assert back["structure"] == "P3" and len(back["candidates"]) == 12
    assert back["K"] == eq9_noisy_identified.K
    assert len(back["poles"]) == 3 and all(len(p) == 2 for p in back["poles"])
    assert back["selected"]["step"]["overshoot_percent"] > 0.0
    assert "BIC" in back["information_criterion"]


def test_identify_rejects_data_that_is_not_ready(eq9_tests):
    est, val = eq9_tests
    t, u, y = eq9_step(0.1, 0.5)
    raw = StepTest(t, u + 0.3, y + 0.1, "raw")
    with pytest.raises(IdentificationError, match=r"raw: the initial input .* remove_offsets"):
        identify([raw], val)
    uneven = StepTest(np.r_[t[:50], t[51:]], np.r_[u[:50], u[51:]], np.r_[y[:50], y[51:]], "gap")
    with pytest.raises(IdentificationError, match="gap: samples are not on a uniform grid"):
        identify([uneven], val)
    with pytest.raises(IdentificationError, match="at least one validation step test"):
        identify(est, [])
    with pytest.raises(IdentificationError, match="fit_tolerance_percent"):
        identify(est, val, fit_tolerance_percent=-1.0)


def test_plot_identification_writes_a_png(eq9_noisy_identified, eq9_noisy_tests, tmp_path):
    path = plot_identification(
        eq9_noisy_identified,
        *eq9_noisy_tests,
        tmp_path / "identify.png",
        reference=ContinuousModel([EQ9_GAIN], EQ9_DENOMINATOR),
        reference_label="eq. 9",
    )
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


# ---------------------------------------------------------------- checking
def test_fit_percent_nrmse_convention():
    y = np.array([0.0, 1.0, 2.0, 3.0])
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full(4, 1.5)) == pytest.approx(0.0)
    # ||e|| = 1, ||y - mean|| = sqrt(5)
    assert fit_percent(y, y + np.array([1.0, 0, 0, 0])) == pytest.approx(100 * (1 - 1 / 5**0.5))


def test_residual_check_bound_is_calibrated_on_white_noise():
    rng = np.random.default_rng(3)
    n, lags = 20000, 1000
    check = residual_check(rng.normal(size=n), rng.normal(size=n), lags=lags)
    assert check.bound == pytest.approx(2.5758 / math.sqrt(n), rel=1e-4)
    assert check.autocorrelation.shape == (lags,)
    assert check.cross_correlation.shape == (2 * lags + 1,)
    # each lag of white noise is outside the 99 % bound with probability 0.01
    assert 2 <= check.autocorrelation_outside <= 25
    assert 5 <= check.cross_correlation_outside <= 45


def test_residual_check_detects_colour_and_input_dependence():
    rng = np.random.default_rng(4)
    n = 2000
    u = rng.normal(size=n)
    coloured = residual_check(np.sin(0.05 * np.arange(n)), u, lags=10)
    assert not coloured.white and coloured.autocorrelation_outside == 10
    lagged = residual_check(np.r_[np.zeros(3), u[:-3]], u, lags=5)  # e(t) = u(t - 3)
    assert np.argmax(lagged.cross_correlation) - 5 == 3  # positive lag: residual after input
    assert lagged.cross_correlation[8] == pytest.approx(1.0, abs=0.01)
    assert not lagged.independent
    zero = residual_check(np.zeros(n), u)
    assert zero.white and zero.independent
    with pytest.raises(IdentificationError, match=r"lags must be an integer within \[1, 1999\]"):
        residual_check(u, u, lags=0)


# ---------------------------------------------------------------- pre-treatment
def test_remove_offsets_uses_the_samples_before_the_step():
    t = 0.01 * np.arange(100)
    u = np.where(t >= 0.3, 0.7, 0.5)
    y = np.where(t >= 0.3, 2.0, 1.0) + np.where(np.arange(100) % 2, 0.1, -0.1)
    out = remove_offsets(StepTest(t, u, y))
    assert out.u[0] == 0.0 and out.u[-1] == pytest.approx(0.2)
    assert np.mean(out.y[:30]) == pytest.approx(0.0, abs=1e-12)
    windowed = remove_offsets(StepTest(t, u, y), until_s=0.095)  # 10 samples
    assert windowed.y[0] == pytest.approx(-0.1)
    with pytest.raises(IdentificationError, match="before the first sample"):
        remove_offsets(StepTest(t, u, y), until_s=-1.0)


def test_trim_keeps_the_window_and_revalidates():
    test = ramp_test()
    out = trim(test, 0.1, 0.6)
    assert out.time_s[0] == pytest.approx(0.1) and out.time_s[-1] == pytest.approx(0.6)
    assert out.time_s.size == 51
    with pytest.raises(StepDataError, match="19 samples; identification needs at least 20"):
        trim(test, 0.1, 0.28)
    with pytest.raises(IdentificationError, match="must be below stop_s"):
        trim(test, 0.6, 0.1)


def test_resample_holds_the_input_and_interpolates_the_output():
    t = np.r_[0.0, np.cumsum(np.full(40, 0.01) + 0.004 * np.sin(np.arange(40)))]
    test = StepTest(t, (t >= 0.2).astype(float), 3.0 * t + 1.0)
    out = resample(test, 0.01)
    assert out.is_uniform and out.sample_time_s == pytest.approx(0.01)
    np.testing.assert_allclose(out.y, 3.0 * out.time_s + 1.0, atol=1e-12)  # linear: exact
    before = np.searchsorted(t, out.time_s, side="right") - 1
    np.testing.assert_array_equal(out.u, test.u[before])  # zero-order hold
    assert not test.is_uniform
    with pytest.raises(IdentificationError, match=r"step_s must be within \(0, "):
        resample(test, 0.1)


def test_lowpass_is_zero_phase_and_needs_a_uniform_grid():
    t = 0.001 * np.arange(4000)
    slow, fast = np.sin(2 * np.pi * 2.0 * t), np.sin(2 * np.pi * 150.0 * t)
    test = StepTest(t, (t > 1.0).astype(float), slow + fast)
    out = lowpass(test, 20.0)
    inner = slice(500, 3500)
    np.testing.assert_allclose(out.y[inner], slow[inner], atol=2e-3)  # no lag at 2 Hz
    assert np.max(np.abs(out.u - 0.5)[:500]) == pytest.approx(0.5, abs=1e-6)  # edges kept
    with pytest.raises(IdentificationError, match=r"cutoff_hz must be within \(0, 500\) Hz"):
        lowpass(test, 600.0)
    with pytest.raises(IdentificationError, match="low-pass order"):
        lowpass(test, 20.0, order=0)
    with pytest.raises(IdentificationError, match="20 samples are too few for a zero-phase"):
        lowpass(ramp_test(20, h=0.02), 10.0, order=8)
    uneven = StepTest(t**1.1, test.u, test.y)
    with pytest.raises(IdentificationError, match="uniform grid; call resample"):
        lowpass(uneven, 20.0)


# ---------------------------------------------------------------- data and files
def write(path, text):
    path.write_text(text)
    return path


def good_lines(n=30):
    t = 0.01 * np.arange(n)
    return [f"{ti!r},{float(ti >= 0.1)!r},{0.5 * ti!r}" for ti in t.tolist()]


def test_load_csv_reads_an_fmpy_recording(tmp_path):
    t = 0.005 * np.arange(40)
    rec = np.zeros(40, dtype=[("time", float), ("plant.sigma_cmd", float), ("ratio", float)])
    rec["time"], rec["plant.sigma_cmd"], rec["ratio"] = t, t >= 0.05, np.sin(t)
    write_csv(tmp_path / "rec.csv", rec)
    test = load_csv(tmp_path / "rec.csv", "time", "plant.sigma_cmd", "ratio")
    assert test.name == "rec.csv"
    np.testing.assert_array_equal(test.time_s, t)
    np.testing.assert_array_equal(test.y, np.sin(t))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", r"bad\.csv: empty file; the first line must name the columns"),
        ("t,u,y\n" + "\n".join(good_lines()[:12]), r"bad\.csv: 12 samples; .* at least 20"),
        ("t,x,y\n" + "\n".join(good_lines()), r"no input column 'u'; the columns are \['t', 'x'"),
        ("t,u,y\n" + "\n".join(good_lines()) + "\n1,2", r"line 32 has 2 fields, the header has 3"),
        ("t,u,y\n0,1,abc\n" + "\n".join(good_lines()), r"line 2, column 'y': 'abc' is not a num"),
        ("t,u,y\n" + "\n".join(good_lines()) + "\n0.25,1,2", r"'t' decreases at line 32 \(0\.25 s"),
        ("t,u,y\n" + "\n".join(good_lines()) + "\n0.29,1,2\n", r"'t' is duplicated at line 31 and"),
        ("t,u,y\n" + "\n".join(good_lines()) + "\n0.5,nan,2", r"column 'u' has nan at line 32"),
        ("t,u,y\n" + "\n".join(good_lines()) + "\n0.5,1,inf", r"column 'y' has inf at line 32"),
        ("t,u,y\n" + "\n".join(f"{k},0.5,{k}" for k in range(25)), r"'u' is constant \(0\.5 in"),
    ],
    ids=[
        "empty", "few", "column", "fields", "text", "decreasing", "duplicate", "nan", "inf",
        "constant",
    ],
)  # fmt: skip
def test_load_csv_bad_files_name_the_problem(tmp_path, text, match):
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(StepDataError, match=match) as info:
        load_csv(path, "t", "u", "y")
    assert isinstance(info.value, CosimError) and isinstance(info.value, ValueError)
    assert info.value.source == str(path)


def test_load_csv_error_context_attributes(tmp_path):
    path = write(tmp_path / "bad.csv", "t,u,y\n" + "\n".join(good_lines()) + "\n0.5,nan,2")
    with pytest.raises(StepDataError) as info:
        load_csv(path, "t", "u", "y")
    err = info.value
    assert (err.column, err.row, err.value) == ("u", 32, "nan")
    again = pickle.loads(pickle.dumps(err))
    assert (again.source, again.column, again.row, str(again)) == (
        err.source, "u", 32, str(err)
    )  # fmt: skip


def test_load_csv_missing_and_unreadable_files(tmp_path):
    with pytest.raises(StepDataError, match=r"nothere\.csv: no such file"):
        load_csv(tmp_path / "nothere.csv", "t", "u", "y")
    (tmp_path / "binary.csv").write_bytes(b"\xff\xfe\x00\x81t,u\n")
    with pytest.raises(StepDataError, match=r"binary\.csv: cannot be read as a UTF-8 CSV"):
        load_csv(tmp_path / "binary.csv", "t", "u", "y")
    with pytest.raises(StepDataError, match="cannot be read"):
        load_csv(tmp_path, "t", "u", "y")  # a folder


def test_step_test_validates_arrays():
    t = 0.01 * np.arange(30)
    with pytest.raises(StepDataError, match="equal lengths, got 30, 29 and 30"):
        StepTest(t, np.ones(29), t)
    with pytest.raises(StepDataError, match=r"sample 4 and sample 5 \(0\.04 s twice\)"):
        StepTest(np.r_[t[:5], t[4:-1]], t, t, "arrays")
    with pytest.raises(StepDataError, match="column 'output' has nan at sample 7"):
        StepTest(t, t, np.where(np.arange(30) == 7, np.nan, t))
