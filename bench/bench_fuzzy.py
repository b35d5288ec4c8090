"""Benchmark: our fuzzy engine and table lookup against scikit-fuzzy and pyfuzzylite."""

import warnings

import numpy as np
from _report import Context, Section, repository_module, table
from _timing import BenchError, best, interleave, repeated

__all__ = ["TITLE", "run"]

TITLE = "Fuzzy evaluation (`bench/bench_fuzzy.py`)"

N_PEER = 20
"""Random points of the rate FIS that every contender evaluates (one at a time)."""
N_VECTOR = 100_000
"""Points of one vectorised call (the N_PEER points repeated)."""
PASSES = {"lookup": 500, "inference": 10, "reference": 1}
"""Passes over the points per timing: more for the fast calls."""
PYFUZZYLITE_RESOLUTION = 200
"""pyfuzzylite's centroid points: the fewest (of 100, 200, 1000) within AGREE of our exact
centroid (its default 100 gives 1.6e-3); its time grows with them."""
AGREE = 1e-3
"""Our exact centroid against the references (tests/fuzzy_ctrl/test_mamdani.py)."""
LOOKUP_LIMIT_US = 5.0
"""Issue 3: one table lookup well under 5 us."""


def _points() -> tuple[np.ndarray, np.ndarray]:
    from fuzzy_ctrl.rate import DEVIATION_RANGE, INTENTION_RANGE

    rng = np.random.default_rng(0)
    return rng.uniform(*INTENTION_RANGE, N_PEER), rng.uniform(*DEVIATION_RANGE, N_PEER)


def _check(fis, table_obj, i, e, refs) -> dict[str, float]:
    """Check that everyone computes the same FIS before anyone is timed.

    Raises
    ------
    BenchError
        If a reference is further than AGREE from our exact centroid, or the table
        differs from the inference at its grid points.
    """
    ours = fis.evaluate(i, e)
    gaps = {}
    for name, values in refs.items():
        gaps[name] = float(np.max(np.abs(values - ours)))
        if not gaps[name] < AGREE:
            raise BenchError(f"{name} differs from our inference by {gaps[name]:.3g} > {AGREE}")
    gi, ge = np.meshgrid(np.arange(9.0), np.arange(-5.0, 6.0), indexing="ij")
    exact = fis.evaluate(gi, ge)
    for name, lookup in (("nearest", table_obj.nearest), ("bilinear", table_obj.bilinear)):
        at_grid = np.vectorize(lookup)(gi, ge)
        if not np.allclose(at_grid, exact, rtol=0.0, atol=1e-12):
            raise BenchError(f"table {name} differs from the inference at the grid points")
        gaps[f"table {name} (off the grid)"] = float(
            np.max(np.abs(np.vectorize(lookup)(i, e) - ours))
        )
    return gaps


def _controller_contenders(calls: int) -> tuple[dict, float]:
    """``calls`` controller samples from a reset, per lookup mode (0, 1, 2).

    The inputs are held (pedal 0.5, the engine 11.7 rad/s below its target, the vehicle at
    rest), so each timed call repeats the same first ``calls`` samples of a start.
    """
    from fuzzy_ctrl import StartController, default_controller_params, params_from_flat

    period = default_controller_params().control.sample_period
    p = StartController.ports
    u = {
        p.pedal.name: 0.5,
        p.engine_speed.name: 160.0,
        p.engine_speed_target.name: 171.7,
        p.speed_ratio.name: 0.0,
    }
    contenders = {}
    for mode in (0, 1, 2):
        c = StartController(params_from_flat({"control_lookup_mode": mode}))

        def samples(c=c) -> None:
            c.reset()
            for k in range(calls):
                c.step(k * period, period, u)

        contenders[f"controller mode {mode}"] = samples
    return contenders, period


def run(ctx: Context) -> Section:
    """Check agreement, then time every contender per point, side by side."""
    from fuzzy_ctrl import QueryTable, intention_fis, query_table, rate_fis

    refs = repository_module("tests/fuzzy_ctrl/fuzzy_refs.py")
    fis = rate_fis()
    lookup = QueryTable(query_table(fis), 0, -5)
    i, e = _points()
    sk = refs.skfuzzy_control_system(fis)
    fl = refs.pyfuzzylite_engine(fis, PYFUZZYLITE_RESOLUTION)
    with warnings.catch_warnings():  # skfuzzy 0.5 calls np.fmax with three arguments
        warnings.simplefilter("ignore", DeprecationWarning)
        gaps = _check(
            fis,
            lookup,
            i,
            e,
            {
                "scikit-fuzzy": refs.skfuzzy_control_evaluate(sk, fis, i, e),
                "pyfuzzylite": refs.pyfuzzylite_evaluate(fl, fis, i, e),
            },
        )
    points = list(zip(i.tolist(), e.tolist(), strict=True))
    vi, ve = np.tile(i, N_VECTOR // N_PEER), np.tile(e, N_VECTOR // N_PEER)
    g = intention_fis()
    rng = np.random.default_rng(1)
    gp, gr = rng.uniform(0, 1, N_VECTOR), rng.uniform(-2, 2, N_VECTOR)

    def each(fn, kind: str):
        return repeated(lambda: [fn(a, b) for a, b in points], PASSES[kind])

    def no_op(a: float, b: float) -> None:
        return None

    lookups = N_PEER * PASSES["lookup"]
    per_call = {
        "loop over the points (a no-op call)": lookups,
        "table nearest": lookups,
        "table bilinear": lookups,
        "inference, one point": N_PEER * PASSES["inference"],
        "inference, 1e5 vectorised": N_VECTOR,
        "inference, 1e5, 101-point centroid": N_VECTOR,
        "intention FIS, 1e5 vectorised": N_VECTOR,
        "scikit-fuzzy ControlSystemSimulation.compute": N_PEER * PASSES["reference"],
        "pyfuzzylite Engine.process": N_PEER * PASSES["reference"],
    }
    samples = N_PEER * PASSES["inference"]
    controller, period = _controller_contenders(samples)
    contenders = {
        "loop over the points (a no-op call)": each(no_op, "lookup"),
        "table nearest": each(lookup.nearest, "lookup"),
        "table bilinear": each(lookup.bilinear, "lookup"),
        "inference, one point": each(fis.evaluate, "inference"),
        "inference, 1e5 vectorised": lambda: fis.evaluate(vi, ve),
        "inference, 1e5, 101-point centroid": lambda: fis.evaluate(vi, ve, centroid="discrete"),
        "intention FIS, 1e5 vectorised": lambda: g.evaluate(gp, gr),
        "scikit-fuzzy ControlSystemSimulation.compute": repeated(
            lambda: refs.skfuzzy_control_evaluate(sk, fis, i, e), PASSES["reference"]
        ),
        "pyfuzzylite Engine.process": repeated(
            lambda: refs.pyfuzzylite_evaluate(fl, fis, i, e), PASSES["reference"]
        ),
        **controller,
    }
    per_call.update(dict.fromkeys(controller, samples))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        walls = best(interleave(contenders, ctx.rounds, warmup=1))
    us = {name: 1e6 * walls[name] / per_call[name] for name in contenders}
    ours = ("table nearest", "table bilinear", "inference, one point", "inference, 1e5 vectorised")
    theirs = ("scikit-fuzzy ControlSystemSimulation.compute", "pyfuzzylite Engine.process")
    loop = "loop over the points (a no-op call)"
    rows = [[name, f"{us[name]:.3g} us"] for name in (loop, *ours, *theirs)]
    vs = [[name.split()[0], *(f"{us[name] / us[o]:.3g}" for o in ours)] for name in theirs]
    figures = {f"{t.split()[0]} / ours {o}": us[t] / us[o] for t in theirs for o in ours}
    own = {
        "inference one point / table nearest": us["inference, one point"] / us["table nearest"],
        "inference one point / table bilinear": us["inference, one point"] / us["table bilinear"],
        "table bilinear / table nearest": us["table bilinear"] / us["table nearest"],
        "1e5 points: 101-point / exact centroid": (
            us["inference, 1e5, 101-point centroid"] / us["inference, 1e5 vectorised"]
        ),
        "one point alone / one point within 1e5 (numpy overhead)": (
            us["inference, one point"] / us["inference, 1e5 vectorised"]
        ),
        "controller sample, inference / nearest": (
            us["controller mode 2"] / us["controller mode 0"]
        ),
        "controller period / controller sample (nearest)": period * 1e6 / us["controller mode 0"],
        "lookup limit 5 us / table nearest": LOOKUP_LIMIT_US / us["table nearest"],
    }
    figures["ours: inference one point / table nearest"] = own[
        "inference one point / table nearest"
    ]
    body = f"""
The paper's rate FIS (Table 1: 2 inputs, 35 rules, 7 output sets) at the same {N_PEER}
random points (I in 0..8, E in -5..5) in every contender. Before timing, the references are
checked against our exact centroid (largest difference: scikit-fuzzy
{gaps["scikit-fuzzy"]:.1e}, pyfuzzylite {gaps["pyfuzzylite"]:.1e}; allowed {AGREE:g}), and
the query table against the inference at its 99 grid points (equal); off the grid the
table differs from the inference by up to {gaps["table nearest (off the grid)"]:.2f}
(nearest) and {gaps["table bilinear (off the grid)"]:.2f} (bilinear) output units (of
0..10). scikit-fuzzy: `skfuzzy.control.ControlSystemSimulation.compute` (cache off, 601
points per universe: the sets' corners on the grid); pyfuzzylite: `Engine.process`
(centroid of {PYFUZZYLITE_RESOLUTION} points, the fewest that agree within {AGREE:g}; its
time grows with them); both built from our FIS by `tests/fuzzy_ctrl/fuzzy_refs.py`. Best
of {ctx.rounds} interleaved rounds after one warm-up round; time per point, including the
Python loop over the points (first row).

{table(["evaluation", "per point"], rows)}

Theirs / ours, per point:

{table(["reference", *ours], vs)}

Our engine and the controller:

{
        table(
            ["operation", "per call or point"],
            [
                [name, f"{us[name]:.3g} us"]
                for name in (
                    "inference, 1e5, 101-point centroid",
                    "intention FIS, 1e5 vectorised",
                    "controller mode 0",
                    "controller mode 1",
                    "controller mode 2",
                )
            ],
        )
    }

(controller mode = `control_lookup_mode`: 0 table nearest, 1 bilinear, 2 inference; the time
of one `StartController.step`, averaged over the first {
        samples
    } samples after a reset with held inputs; the intention from its table,
`intention_lookup_mode` bilinear by default.)

{table(["ratio", "value"], [[k, f"{v:.3g}"] for k, v in own.items()])}

The exact centroid integrates a few line pieces in closed form instead of evaluating seven
sets at 101 points.
"""
    return Section(TITLE, body, figures)
