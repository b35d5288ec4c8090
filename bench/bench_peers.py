"""Benchmark: our master against its peers on the same three FMUs and the same .ssp."""

import csv
from collections.abc import Callable
from pathlib import Path

import numpy as np
from _report import ROOT, Aim, Context, Section, repository_module, table
from _timing import BenchError, command, interleave, median, repeated

__all__ = ["TITLE", "run"]

TITLE = "Peers on the same FMUs (`bench/bench_peers.py`)"

PEDAL = 0.5
STOP_S = 30.0
STEP_S = 0.005
RELATIVE_TOLERANCE = 1e-9
"""Same algorithm, same FMUs: docs/cosim.md observed 2e-12 relative (libcosim)."""
FMPY_SSP_GAP = 0.03
"""FMPy's SSP runner vs our Gauss-Seidel: output speed within 3 % of its maximum
(docs/cosim.md "Cross-check with FMPy's SSP runner": 1.6 % at pedal 0.5; the test's bound)."""
AIM_CONTAINER = 1.0
AIM_LIBCOSIM = 1 / 2.5
AIM_FLOOR = 1.5
TRANSPORT_CALLS = 20_000
"""fmi2GetReal calls per timing round of the transport measurement."""


def _columns() -> dict[str, tuple[str, str]]:
    """The compared signals: label -> (instance, output), from the port declarations."""
    from cosim.engine.system import PLANT
    from hmcvt_plant import Plant

    ports = Plant.ports
    return {
        "engine speed": (PLANT, ports.engine_speed.name),
        "output speed": (PLANT, ports.output_speed.name),
        "speed ratio": (PLANT, ports.speed_ratio.name),
    }


def _gap(theirs: np.ndarray, ours: np.ndarray) -> float:
    """Return the largest difference relative to the largest magnitude of ``ours``."""
    if theirs.shape != ours.shape:
        raise BenchError(f"{theirs.shape[0]} samples against our {ours.shape[0]}")
    return float(np.max(np.abs(theirs - ours)) / np.max(np.abs(ours)))


def _agree(who: str, pairs: dict[str, tuple[np.ndarray, np.ndarray]], limit: float) -> float:
    """Check every (theirs, ours) pair within ``limit`` relative; return the largest gap.

    Raises
    ------
    BenchError
        Naming the contender, the signal and the gap, if one is off.
    """
    worst = 0.0
    for label, (theirs, ours) in pairs.items():
        try:
            gap = _gap(np.asarray(theirs, float), np.asarray(ours, float))
        except BenchError as err:
            raise BenchError(f"{who}: {label}: {err}") from None
        if not gap <= limit:
            raise BenchError(
                f"{who} did not run our experiment: {label} differs by {gap:.3g} of its "
                f"maximum (allowed {limit:g})"
            )
        worst = max(worst, gap)
    return worst


class _Checks:
    """Our reference runs and the comparison of every contender's result with them."""

    def __init__(self, gauss_seidel: np.ndarray, jacobi: np.ndarray) -> None:
        for name, rec in (("Gauss-Seidel", gauss_seidel), ("Jacobi", jacobi)):
            n = round(STOP_S / STEP_S) + 1
            if len(rec) != n or not np.isclose(rec["time"][-1], STOP_S):
                raise BenchError(f"our {name} run has {len(rec)} rows, expected {n} to {STOP_S} s")
        self.gs, self.jacobi = gauss_seidel, jacobi
        self.columns = _columns()

    def ours(self, who: str, rec: np.ndarray | dict) -> float:
        """Our master's CSV against our in-process Gauss-Seidel run (the same numbers)."""
        return _agree(who, self._pairs(rec, self.gs, "{i}.{v}"), 1e-12)

    def libcosim(self, who: str, rec: np.ndarray | dict) -> float:
        """libcosim (Jacobi, from its first step on) against our Jacobi run."""
        return _agree(who, self._pairs(rec, self.jacobi[1:], "{i}.{v}"), RELATIVE_TOLERANCE)

    def fmpy_ssp(self, who: str, rec: np.ndarray | dict) -> float:
        """FMPy's SSP runner (Jacobi, connectors from 0.0) against our Gauss-Seidel run.

        Before our shift starts: its lost t = 0 sample puts its shift one controller period
        after ours, and through the shift's fast transients that offset is not a gap.
        """
        label = "output speed"
        plant, _ = self.columns[label]
        ours = self.gs[1:]
        before = ours["time"] <= ours[f"{plant}.shift_start_time"][-1]
        pairs = {
            k: (np.asarray(theirs)[before], mine[before])
            for k, (theirs, mine) in self._pairs(rec, ours, "{i}.{v}").items()
            if k == label
        }
        return _agree(who, pairs, FMPY_SSP_GAP)

    def container(self, who: str, rec: np.ndarray | dict) -> float:
        """The FMU Container (sequential = Gauss-Seidel) against our Gauss-Seidel run."""
        return _agree(who, self._pairs(rec, self.gs, "{v}"), RELATIVE_TOLERANCE)

    def floor(self, who: str, rec: dict) -> float:
        """The libraries stepped from Python: the study's loop, the same numbers."""
        return _agree(who, self._pairs(rec, self.gs, "{v}"), RELATIVE_TOLERANCE)

    def _pairs(self, theirs: np.ndarray | dict, ours: np.ndarray, pattern: str) -> dict:
        """(theirs, ours) by label; ``pattern`` makes their column name from (i, v)."""
        names = theirs.dtype.names if isinstance(theirs, np.ndarray) else tuple(theirs)
        pairs = {}
        for label, (i, v) in self.columns.items():
            name = pattern.format(i=i, v=v)
            if name not in names:
                raise BenchError(f"the result has no column {name!r}")
            pairs[label] = (theirs[name], ours[f"{i}.{v}"])
        return pairs


def _prepare(ctx: Context) -> tuple[Path, Path]:
    """Export the .ssp and the FMU Container of the 50 % start with the CLI, at 5 ms.

    The peers are compared at the study's 5 ms (the exports default to the coupling step;
    bench_coupling.py compares the steps).
    """
    hmcvt = ctx.tool("hmcvt")
    ssp, fmu = ctx.work_dir / "X.ssp", ctx.work_dir / "HmcvtStart.fmu"
    for sub, out in (("export-ssp", ssp), ("export-fmu", fmu)):
        argv = (sub, "--out", out, "--pedal", PEDAL, "--fmu-dir", ctx.fmu_dir, "--step", STEP_S)
        command(hmcvt, *argv)()
    return ssp, fmu


def _in_process(ctx: Context, ssp: Path, fmu: Path) -> tuple[dict, dict, _Checks, dict]:
    """Time the in-process contenders (one warm-up round); check their results."""
    from fmpy import simulate_fmu

    from cosim.exchange.ssp import simulate_ssp

    libcosim = repository_module("examples/libcosim_ssp.py")
    fmpy_ssp = repository_module("examples/fmpy_ssp.py")
    loop = repository_module("tests/cosim/library_loop.py")
    record = [f"{i}.{v}" for i, v in _columns().values()]
    results: dict[str, object] = {}

    def keep(name: str, call: Callable[[], object]) -> Callable[[], None]:
        def run() -> None:
            results[name] = call()

        return run

    contenders = {
        "ours, Gauss-Seidel": keep("gs", lambda: simulate_ssp(ssp)),
        "ours, Jacobi": keep("jacobi", lambda: simulate_ssp(ssp, algorithm="jacobi")),
        "libcosim": keep("libcosim", lambda: libcosim.run_ssp(ssp, record)),
        "fmpy.ssp": keep("fmpy.ssp", lambda: fmpy_ssp.run_ssp(ssp)),
        "FMU Container": keep(
            "container",
            lambda: simulate_fmu(str(fmu), stop_time=STOP_S, output_interval=STEP_S),
        ),
        "library floor": keep("floor", lambda: loop.run(loop.held_pedal(PEDAL)).rec),
    }
    walls = interleave(contenders, ctx.rounds, warmup=1)
    checks = _Checks(results["gs"], results["jacobi"])
    gaps = {
        "libcosim": checks.libcosim("libcosim run_ssp", results["libcosim"]),
        "fmpy.ssp": checks.fmpy_ssp("fmpy.ssp run_ssp", results["fmpy.ssp"]),
        "FMU Container": checks.container("the container in simulate_fmu", results["container"]),
        "library floor": checks.floor("the library loop", results["floor"]),
    }
    recorded = {
        "ours, Gauss-Seidel": len(results["gs"].dtype.names) - 1,
        "ours, Jacobi": len(results["jacobi"].dtype.names) - 1,
        "libcosim": len(record),
        "fmpy.ssp": len(results["fmpy.ssp"].dtype.names) - 1,
        "FMU Container": len(results["container"].dtype.names) - 1,
        "library floor": len(results["floor"]) - 1,
    }
    return walls, gaps, checks, recorded


def _whole_process(ctx: Context, ssp: Path, fmu: Path, checks: _Checks) -> tuple[dict, dict, dict]:
    """Time the command lines side by side; check the CSV each one wrote."""
    python, work = ctx.tool("python"), ctx.work_dir
    files = {
        "ours": work / "ours" / f"{ssp.stem}.csv",
        "libcosim": work / "libcosim.csv",
        "fmpy.ssp": work / "fmpy_ssp.csv",
        "FMU Container": work / "container.csv",
    }
    contenders = {
        "ours": command(
            ctx.tool("hmcvt"), "simulate", "--ssp", ssp, "--no-plots", "--out", work / "ours"
        ),
        "libcosim": command(python, ROOT / "examples" / "libcosim_ssp.py", ssp, files["libcosim"]),
        "fmpy.ssp": command(python, ROOT / "examples" / "fmpy_ssp.py", ssp, files["fmpy.ssp"]),
        "FMU Container": command(
            ctx.tool("fmpy"),
            "simulate",
            fmu,
            "--stop-time",
            STOP_S,
            "--output-interval",
            STEP_S,
            "--output-file",
            files["FMU Container"],
        ),
    }
    walls = interleave(contenders, ctx.rounds)
    check = {
        "ours": checks.ours,
        "libcosim": checks.libcosim,
        "fmpy.ssp": checks.fmpy_ssp,
        "FMU Container": checks.container,
    }
    results = {name: _read_csv(path) for name, path in files.items()}
    gaps = {name: check[name](f"{name} (whole process)", results[name]) for name in files}
    written = {name: len(columns) - 1 for name, columns in results.items()}
    return walls, gaps, written


def _read_csv(path: Path) -> dict[str, np.ndarray | None]:
    """Return the columns of an FMPy-format CSV (fmpy's reader stops at Booleans).

    Boolean columns ("True" / "False") are None: they are counted, not compared.
    """
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    columns: dict[str, np.ndarray | None] = {}
    for k, name in enumerate(header):
        try:
            columns[name] = np.array([float(row[k]) for row in body])
        except ValueError:
            columns[name] = None
    return columns


LAYERS = (
    ("/hmcvt_plant/", "plant library (`hmcvt_plant`)"),
    ("/fuzzy_ctrl/", "controller library (`fuzzy_ctrl`)"),
    ("/hmcvt_ports/", "port checks (`hmcvt_ports`)"),
    ("/fmus/", "FMU adapters (`fmus/`)"),
    ("/pythonfmu", "pythonfmu's Python side"),
    ("/cosim/", "master (`cosim/`), with the FMI calls through ctypes"),
    ("/fmpy/", "fmpy"),
)
"""Where a profiled function lives (a part of its file path) -> its layer."""


OTHER = "other (standard library)"


def _layer(path: str) -> str:
    return next((name for part, name in LAYERS if part in path), OTHER)


def _profile(ssp: Path) -> list[list[str]]:
    """Return the share of each layer in one profiled in-process run of ours.

    A built-in function's time (``math.isfinite``, ``min``, dict methods, ...) counts for
    the layer of the function that called it.
    """
    import cProfile
    import pstats

    from cosim.exchange.ssp import simulate_ssp

    profiler = cProfile.Profile()
    profiler.runcall(simulate_ssp, ssp)
    shares: dict[str, float] = {}
    for (path, _, _), (_, _, own_s, _, callers) in pstats.Stats(profiler).stats.items():
        if path != "~":
            shares[_layer(path)] = shares.get(_layer(path), 0.0) + own_s
            continue
        for (caller_path, _, _), (_, _, from_caller_s, _) in callers.items():
            shares[_layer(caller_path)] = shares.get(_layer(caller_path), 0.0) + from_caller_s
    total = sum(shares.values())
    order = [name for _, name in LAYERS] + [OTHER]
    return [[name, f"{100 * shares[name] / total:.0f} %"] for name in order if name in shares]


def _transport(ctx: Context) -> dict[str, float]:
    """Measure what FMI itself costs a macro step: calls per step and time per call.

    Calls per step: every call our master makes in one start of the study (counted on
    ``FmuInstance.call``, as ``tests/cosim/engine/test_master_real_fmus.py`` does) over its macro
    steps. Time per call: the cheapest call there is, one ``fmi2GetReal`` of the pedal
    source's one output through the master's prebuilt reader (ctypes -> pythonfmu's C++
    wrapper -> the adapter's getter -> back), best of the rounds.
    """
    from cosim.engine.instance import FmuInstance
    from cosim.study.locate import find_fmus
    from cosim.study.runs import run_start

    fmus = find_fmus(ctx.fmu_dir, 2)
    original, count = FmuInstance.call, [0]

    def counting(self: FmuInstance, *args: object) -> object:
        count[0] += 1
        return original(self, *args)

    FmuInstance.call = counting
    try:
        steps = len(run_start(fmus, PEDAL).recording) - 1
    finally:
        FmuInstance.call = original
    pedal = FmuInstance.open("pedal", Path(fmus["PedalSource"]))
    try:
        pedal.load(0.0)
        pedal.enter_initialization(0.0)
        pedal.slave.exitInitializationMode()
        _, read = pedal.getter(["pedal"])
        walls = interleave({"get": repeated(read, TRANSPORT_CALLS)}, ctx.rounds, warmup=1)
    finally:
        pedal.release()
    return {
        "calls per step": count[0] / steps,
        "us per call": 1e6 * min(walls["get"]) / TRANSPORT_CALLS,
    }


def _rows(
    walls: dict[str, list[float]],
    ours_s: float,
    described: dict[str, str],
    columns: dict[str, int],
    gap: Callable[[str], str],
) -> list[list[object]]:
    """Return one table row per contender: name, how it ran, columns, wall, spread, ratio, gap."""
    medians = median(walls)
    return [
        [
            name,
            described[name],
            columns[name],
            f"{medians[name]:.3f} s",
            _spread(walls[name]),
            f"{ours_s / medians[name]:.2f}",
            gap(name),
        ]
        for name in medians
    ]


def _spread(values: list[float]) -> str:
    return f"{100 * (max(values) / min(values) - 1):.0f} %"


def run(ctx: Context) -> Section:
    """Export, time in process and as whole processes, check, compare; return the section."""
    ssp, fmu = _prepare(ctx)
    walls_in, gaps_in, checks, recorded = _in_process(ctx, ssp, fmu)
    walls_out, gaps_out, written = _whole_process(ctx, ssp, fmu, checks)
    layers = _profile(ssp)
    transport = _transport(ctx)
    med_in, med_out = median(walls_in), median(walls_out)
    ours_in, ours_out = med_in["ours, Gauss-Seidel"], med_out["ours"]
    commands = {
        "ours": "`hmcvt simulate --ssp X.ssp --no-plots --out TMP`",
        "libcosim": "`python examples/libcosim_ssp.py X.ssp OUT.csv` (libcosimpy)",
        "fmpy.ssp": "`python examples/fmpy_ssp.py X.ssp OUT.csv` (FMPy's SSP runner)",
        "FMU Container": "`fmpy simulate HmcvtStart.fmu --stop-time 30 --output-interval 0.005"
        " --output-file OUT.csv`",
    }
    rows_out = _rows(walls_out, ours_out, commands, written, lambda n: f"{gaps_out[n]:.1e}")
    calls = {
        "ours, Gauss-Seidel": "`cosim.exchange.ssp.simulate_ssp(X.ssp)`",
        "ours, Jacobi": '`simulate_ssp(X.ssp, algorithm="jacobi")`',
        "libcosim": "`run_ssp` of `examples/libcosim_ssp.py`",
        "fmpy.ssp": "`run_ssp` of `examples/fmpy_ssp.py`",
        "FMU Container": "`fmpy.simulate_fmu(HmcvtStart.fmu, output_interval=0.005)`",
        "library floor": "`tests/cosim/library_loop.py::run(held_pedal(0.5))`, no FMI",
    }
    rows_in = _rows(
        walls_in,
        ours_in,
        calls,
        recorded,
        lambda n: "reference" if n.startswith("ours") else f"{gaps_in[n]:.1e}",
    )
    figures = {
        "whole process: ours / libcosim": ours_out / med_out["libcosim"],
        "whole process: ours / fmpy.ssp": ours_out / med_out["fmpy.ssp"],
        "whole process: ours / FMU Container": ours_out / med_out["FMU Container"],
        "in process: ours / libcosim": ours_in / med_in["libcosim"],
        "in process: ours / fmpy.ssp": ours_in / med_in["fmpy.ssp"],
        "in process: ours / FMU Container": ours_in / med_in["FMU Container"],
        "in process: ours Jacobi / ours Gauss-Seidel": med_in["ours, Jacobi"] / ours_in,
        "in process: ours / library floor": ours_in / med_in["library floor"],
    }
    aims = []
    for where in ("whole process", "in process"):
        value = figures[f"{where}: ours / FMU Container"]
        aims.append(
            Aim(
                f"{where}: faster than the FMU Container (ours / container < 1)",
                f"{value:.2f}",
                value < AIM_CONTAINER,
            )
        )
        value = figures[f"{where}: ours / libcosim"]
        aims.append(
            Aim(
                f"{where}: at least 2.5x libcosim (ours / libcosim <= 0.4)",
                f"{value:.2f}",
                value <= AIM_LIBCOSIM,
            )
        )
    value = figures["in process: ours / library floor"]
    aims.append(
        Aim(
            "within 1.5x the library floor (ours in process / floor <= 1.5)",
            f"{value:.2f}",
            value <= AIM_FLOOR,
        )
    )
    n_cols = recorded["ours, Gauss-Seidel"]
    steps = round(STOP_S / STEP_S)
    floor_us, ours_us = (1e6 * w / steps for w in (med_in["library floor"], ours_in))
    budget_us = (AIM_FLOOR - 1) * floor_us
    calls, per_call_us = transport["calls per step"], transport["us per call"]
    figures["FMI transport per macro step / the 1.5x budget"] = calls * per_call_us / budget_us
    cost_rows = [
        ["the libraries alone (the floor)", f"{floor_us:.1f} us"],
        ["ours in process", f"{ours_us:.1f} us"],
        ["what FMI and the master add", f"{ours_us - floor_us:.1f} us"],
        [f"the aim's budget for that ({AIM_FLOOR:g} x the floor)", f"{budget_us:.1f} us"],
        [
            f"FMI calls per macro step ({calls:.2f}) x one fmi2GetReal ({per_call_us:.2f} us)",
            f"{calls * per_call_us:.1f} us",
        ],
    ]
    body = f"""
One {STOP_S:g} s start at pedal {PEDAL} ({round(STOP_S / STEP_S)} macro steps of
{1000 * STEP_S:g} ms, the controller at its 60 ms period), the same three FMI 2.0 FMUs,
exported by `hmcvt export-ssp --out X.ssp --pedal {PEDAL} --step {
        STEP_S
    }` (and `hmcvt export-fmu` for the
FMU Container of fmu-manipulation-toolbox, a C master inside one FMU). Medians of
{ctx.rounds} interleaved rounds; spread = slowest / fastest round - 1. "ours / runner"
below 1 means ours is faster. Before any ratio is reported, each contender's result is
checked against ours (column "gap": the largest difference of engine speed, output speed and
speed ratio relative to their largest value, or output speed alone for FMPy's runner):
libcosim is Jacobi and is compared with our Jacobi run (allowed {RELATIVE_TOLERANCE:g}), the
container (sequential) and the library loop with our Gauss-Seidel run (allowed
{RELATIVE_TOLERANCE:g}), FMPy's runner (Jacobi, one step for all, connectors started at 0)
with our Gauss-Seidel run before the shift (allowed {100 * FMPY_SSP_GAP:g} % of the maximum
output speed; its shift comes one controller period after ours, docs/cosim.md); a contender
outside its bound stops the benchmark.

### Whole process (start-up, FMU loading and result file included)

{
        table(
            ["runner", "command", "columns written", "wall", "spread", "ours / runner", "gap"],
            rows_out,
        )
    }

Each writes its result as an FMPy-format CSV (ours: every output of the three FMUs, and
metrics.json; the libcosim example: the plant and controller signals it records; FMPy's
runner: every connector; `fmpy simulate`: the container's outputs). The gap of ours is its
CSV against our in-process run (allowed 1e-12).

### In process (after one warm-up round)

{
        table(
            [
                "contender",
                "call",
                "columns recorded",
                "wall",
                "spread",
                "ours GS / contender",
                "gap",
            ],
            rows_in,
        )
    }

Each call extracts its archive or FMU and loads the FMUs again (ours, libcosim, fmpy.ssp and
`simulate_fmu` alike). The library floor is the study's closed loop at library level
(`PedalProfile` -> `StartController` -> `Plant`, stepped exactly as the master steps the
FMUs): it records {recorded["library floor"]} signals into Python lists (the plant's and the
controller's that the study's metrics and tests read), ours all {n_cols} outputs.

### What FMI costs a macro step

{table(["per macro step", "time"], cost_rows)}

The FMI calls per step are counted over one start of the study; the time of one call is that
of the cheapest there is (one `fmi2GetReal` of the pedal source's one output through the
master's prebuilt ctypes reader, pythonfmu's C++ wrapper and the adapter's getter; best of
{ctx.rounds} rounds of {TRANSPORT_CALLS} calls). The FMUs' Python runs behind pythonfmu's
wrapper, which converts every call's arguments and results between C and Python: that
transport alone, before any work of the adapters or the master, takes
{100 * calls * per_call_us / budget_us:.0f} % of what the {AIM_FLOOR:g} x aim leaves for all
of FMI.

### Where our time goes (one run of ours in process under cProfile)

{table(["layer", "share of the profiled time"], layers)}

Own time of the functions of each layer, and of the built-ins they call (the FMUs' Python
runs in this interpreter, so the profiler sees it; a call into an FMU through ctypes counts
for the master up to the FMU's Python code). cProfile's overhead per call inflates the share
of small, often called functions: read the order, not the exact shares.
"""
    return Section(TITLE, body, figures, tuple(aims))
