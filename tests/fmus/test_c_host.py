"""The built FMUs in plain C hosts (tests/fmus/c_host.c, c_host3.c), as a non-Python tool runs them.

pythonfmu's and pythonfmu3's wrappers embed CPython without linking libpython, so the host
runs with the environment of ``hmcvt host-env``: this interpreter's libpython preloaded by its
full path, its ``PYTHONHOME``, numpy on ``PYTHONPATH`` (docs/fmus.md, "Using the FMUs in a
non-Python host"). The recipe is Linux-only. Both hosts return normally from
``main`` (tests/fmus/test_exit.py counts their clean exits).
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

if not sys.platform.startswith("linux"):
    pytest.skip(
        "the C-host recipe (LD_PRELOAD of libpython, binaries/linux64) is Linux-only",
        allow_module_level=True,
    )
fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description  # noqa: E402
from test_fmus import input_signals, library_run  # noqa: E402

from fmus.host_env import HOST_VARIABLES  # noqa: E402
from fmus.host_env import host_environment as fmus_host_environment  # noqa: E402
from fmus.models import MODELS  # noqa: E402

pytestmark = pytest.mark.integration

#: The C host of each FMI version.
SOURCES = {2: Path(__file__).with_name("c_host.c"), 3: Path(__file__).with_name("c_host3.c")}
#: The folder of the Linux binary and the FMI function prefix of each FMI version.
PLATFORM = {2: "linux64", 3: "x86_64-linux"}
H = 0.01  # communication step [s]
STEPS = 300
OK, DISCARD, ERROR = 0, 2, 3


def compile_host(fmi: int, folder: Path) -> Path:
    """Compile the C host of FMI version `fmi` with the system C compiler; its path."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.fail("no C compiler (cc or gcc) on PATH; the C-host test needs one")
    exe = folder / SOURCES[fmi].stem
    flags = ["-std=c11", "-O1", "-Wall", "-Wextra", "-Werror"]
    done = subprocess.run(
        [compiler, *flags, "-o", str(exe), str(SOURCES[fmi]), "-ldl", "-lm"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0 and not done.stderr, done.stderr
    return exe


@pytest.fixture(scope="module")
def c_hosts(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """FMI version -> the compiled C host."""
    folder = tmp_path_factory.mktemp("c_host")
    return {fmi: compile_host(fmi, folder) for fmi in SOURCES}


def host_environment() -> dict[str, str]:
    """The environment with `hmcvt host-env`'s variables: this interpreter's libpython, numpy."""
    env = {k: v for k, v in os.environ.items() if k not in HOST_VARIABLES}
    return env | fmus_host_environment()


def host_arguments(unzipdir: Path) -> list[str]:
    """Return the C host's first arguments for an extracted FMU: library, resources, token."""
    md = read_model_description(str(unzipdir))
    model = md.coSimulation.modelIdentifier
    if md.fmiVersion == "2.0":
        library = unzipdir / "binaries" / PLATFORM[2] / f"{model}.so"
        return [str(library), (unzipdir / "resources").as_uri(), md.guid]
    library = unzipdir / "binaries" / PLATFORM[3] / f"{model}.so"
    return [str(library), f"{unzipdir / 'resources'}/", md.instantiationToken]


def run_host(exe: Path, unzipdir: Path, steps: int, nan_input: str | None) -> dict:
    """Run `exe` on an extracted FMU with its reference inputs; parsed report."""
    md = read_model_description(str(unzipdir))
    variables = {v.name: v for v in md.modelVariables}
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    reals = ("Real", "Float64")
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type in reals]
    assert all(variables[n].type in reals for n in inputs)
    signals = input_signals(md.modelName)
    rows = [signals(k * H) for k in range(steps)] if inputs else []
    stdin = "".join(" ".join(repr(float(row[n])) for n in inputs) + "\n" for row in rows)

    def vrs(names: list[str]) -> str:
        return ",".join(str(variables[n].valueReference) for n in names) or "-"

    args = [
        str(exe),
        *host_arguments(unzipdir),
        repr(H),
        str(steps),
        vrs(inputs),
        vrs(outputs),
        "-" if nan_input is None else str(variables[nan_input].valueReference),
    ]
    done = subprocess.run(
        args,
        input=stdin,
        capture_output=True,
        text=True,
        env=host_environment(),
        cwd=unzipdir,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    calls: list[tuple[str, int]] = []
    logs: list[tuple[int, int, str]] = []  # (number of calls before it, status, message)
    by_vr = {variables[n].valueReference: n for n in outputs}
    values: dict[str, float] = {}
    for line in done.stdout.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "call":
            name, status = rest.split()
            calls.append((name, int(status)))
        elif kind == "log":
            status, _category, message = rest.split(" ", 2)
            logs.append((len(calls), int(status), message))
        elif kind == "out":
            vr, value = rest.split()
            values[by_vr[int(vr)]] = float(value)
    assert done.stdout.splitlines()[-1] == "freed", done.stdout
    return {"calls": calls, "logs": logs, "values": values, "outputs": outputs}


@pytest.fixture(scope="module")
def host_report(c_hosts, built_fmus, built_fmus3, tmp_path_factory):
    """Return (model, FMI version) -> report of one C-host run (STEPS steps, then NaN input)."""
    reports: dict[tuple[str, int], dict] = {}
    built = {2: built_fmus, 3: built_fmus3}

    def report(name: str, fmi: int) -> dict:
        if (name, fmi) not in reports:
            folder = tmp_path_factory.mktemp(f"{name}{fmi}")
            unzipdir = Path(extract(str(built[fmi][name]), str(folder)))
            md = read_model_description(str(unzipdir))
            port = next((v.name for v in md.modelVariables if v.causality == "input"), None)
            run = run_host(c_hosts[fmi], unzipdir, STEPS, port)
            reports[name, fmi] = run | {"nan_input": port}
        return reports[name, fmi]

    return report


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(MODELS))
def test_c_host_runs_fmu_like_plain_library(host_report, name, fmi):
    report = host_report(name, fmi)
    calls = [c for c, _ in report["calls"]]
    f = f"fmi{fmi}"
    setup = [f"{f}SetupExperiment"] if fmi == 2 else []
    assert calls[: len(setup) + 2] == [
        *setup,
        f"{f}EnterInitializationMode",
        f"{f}ExitInitializationMode",
    ]
    setter, getter = (
        (f"{f}SetReal", f"{f}GetReal") if fmi == 2 else (f"{f}SetFloat64", f"{f}GetFloat64")
    )
    assert calls.count(f"{f}DoStep") == STEPS
    assert calls.count(setter) == (0 if report["nan_input"] is None else STEPS)
    assert calls[-1] == f"{f}Terminate" and getter in calls
    assert all(s == OK for c, s in report["calls"] if c != f"{f}DoStep(after-nan)")
    run_end = calls.index(getter) + 1
    assert [m for at, _, m in report["logs"] if at < run_end] == []  # nothing logged

    outputs = report["outputs"]
    plain = library_run(name, {}, 0.0, STEPS, H, outputs)[-1]
    fmu = np.array([report["values"][n] for n in outputs])
    assert np.all(np.isfinite(fmu))
    np.testing.assert_allclose(fmu, plain, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", [n for n in MODELS if input_signals(n) is not None])
def test_c_host_nan_input_is_logged_and_step_discarded(host_report, name, fmi):
    report = host_report(name, fmi)
    port, calls = report["nan_input"], report["calls"]
    setter = "fmi2SetReal" if fmi == 2 else "fmi3SetFloat64"
    nan_at = calls.index((f"{setter}(nan)", OK))
    assert calls[nan_at + 1] == (f"fmi{fmi}DoStep(after-nan)", DISCARD)
    errors = [m for at, s, m in report["logs"] if s == ERROR and at == nan_at]
    assert any(port in m and "nan" in m for m in errors), report["logs"]


def test_c_host_runs_the_fmu_container_like_our_master(built_fmus, tmp_path):
    # the closed loop as one FMU (`hmcvt export-fmu`), the FMI 2.0 host returning from main
    pytest.importorskip("fmu_manipulation_toolbox")
    from cosim.engine.master import simulate
    from cosim.study.export import CONTAINER_OUTPUTS, export_study_fmu
    from cosim.study.runs import scenario_system
    from cosim.study.settings import StudySettings

    folder = Path(built_fmus["HmcvtPlant"]).parent
    container = export_study_fmu(tmp_path / "HmcvtStart.fmu", fmu_dir=folder)
    record = [f"{instance}.{output}" for instance, output in CONTAINER_OUTPUTS]
    outputs = [output for _, output in CONTAINER_OUTPUTS]
    unzipdir = Path(extract(str(container), str(tmp_path / "unzipped")))
    md = read_model_description(str(unzipdir))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    steps, h = 20, 0.06  # the container's step: the coupling step
    real = {v.name for v in md.modelVariables if v.type == "Real"}
    reals = [o for o in outputs if o in real]
    done = subprocess.run(
        [
            str(compile_host(2, tmp_path)),
            *host_arguments(unzipdir),
            repr(h),
            str(steps),
            "-",
            ",".join(str(vr[o]) for o in reals),
            "-",
        ],
        capture_output=True,
        text=True,
        env=host_environment(),
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    lines = done.stdout.splitlines()
    assert lines[-1] == "freed"
    assert all(line.endswith(" 0") for line in lines if line.startswith("call "))
    got = {int(v): float(x) for _, v, x in (line.split() for line in lines if line[:4] == "out ")}
    settings = StudySettings.coupled(stop_time_s=steps * h)
    expected = simulate(scenario_system(built_fmus, 0.5, settings), record=record)
    for name in reals:
        column = record[outputs.index(name)]
        assert got[vr[name]] == pytest.approx(float(expected[column][-1]), rel=1e-9, abs=1e-12)


#: The container parameters a host sets, by name, for each pedal opening of the test.
LOADS = {"drawbar_force": 20000.0, "vehicle_mass": 5500.0}


@pytest.fixture(scope="module")
def start_container(built_fmus, tmp_path_factory) -> tuple[Path, dict[str, int]]:
    """The extracted ``hmcvt export-fmu`` (pedal 0.5) and its value references by name."""
    pytest.importorskip("fmu_manipulation_toolbox")
    from cosim.study.export import export_study_fmu

    folder = tmp_path_factory.mktemp("start_container")
    container = export_study_fmu(
        folder / "HmcvtStart.fmu", fmu_dir=Path(built_fmus["HmcvtPlant"]).parent
    )
    unzipdir = Path(extract(str(container), str(folder / "unzipped")))
    md = read_model_description(str(unzipdir))
    return unzipdir, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize(("when", "step"), [("before", 0.005), ("after", 0.005), ("before", 0.06)])
def test_c_host_start_values_set_before_or_after_setup_experiment_are_kept(
    built_fmus, start_container, tmp_path, when, step
):
    # "before": fmusim's order (set right after fmi2Instantiate); "after": fmpy's order.
    # The container's sigma_full_time (the controller's sample instant sigma_cmd reached 1)
    # equals `hmcvt simulate`'s sigma_full_time_s: the pedal and the loads took effect, at
    # the study's 5 ms and at the coupling step (the controller period) alike.
    from cosim.study.runs import run_start
    from cosim.study.settings import PEDAL_STEP_TIME_S

    unzipdir, vr = start_container
    exe = compile_host(2, tmp_path)
    got, expected = {}, {}
    for pedal in (0.25, 0.75):
        starts = {"pedal_opening": pedal, **LOADS}
        done = subprocess.run(
            [
                str(exe),
                *host_arguments(unzipdir),
                repr(step),
                str(round(30.0 / step)),  # the study's 30 s
                "-",
                f"{vr['sigma_full_time']},{vr['speed_ratio']}",
                "-",
                ",".join(f"{vr[name]}={value!r}" for name, value in starts.items()),
                when,
            ],
            capture_output=True,
            text=True,
            env=host_environment(),
            timeout=300,
            check=False,
        )
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        lines = done.stdout.splitlines()
        calls = [line.split()[1] for line in lines if line.startswith("call ")]
        setup = calls.index("fmi2SetupExperiment")
        assert calls[setup + (-1 if when == "before" else 1)] == "fmi2SetReal(start)"
        assert all(line.endswith(" 0") for line in lines if line.startswith("call "))
        rows = np.array(
            [[float(x) for x in line.split()[1:]] for line in lines if line[:4] == "row "]
        )
        assert rows[-1, 0] == pytest.approx(30.0)
        got[pedal] = rows[-1, 1] - PEDAL_STEP_TIME_S
        overrides = {"plant.vehicle_drawbar_force": LOADS["drawbar_force"]}
        overrides["plant.vehicle_mass"] = LOADS["vehicle_mass"]
        metrics = run_start(built_fmus, pedal, overrides=overrides).metrics
        expected[pedal] = metrics.sigma_full_time_s
    assert got == pytest.approx(expected, rel=1e-9)
    assert expected[0.25] > expected[0.75] + 5.0  # the pedal takes effect (the paper: 21 s vs 7 s)
    doc = (Path(__file__).resolve().parents[2] / "docs" / "fmus.md").read_text()
    said = re.search(
        r"`drawbar_force` (\d+) kN and `vehicle_mass` (\d+) kg, set before .*? with those\s+"
        r"values: ([\d.]+) s and\s+([\d.]+) s",
        doc,
        flags=re.S,
    )
    assert said, "docs/fmus.md no longer states the C host's instants of sigma_cmd at 1"
    assert (1e3 * float(said[1]), float(said[2])) == (LOADS["drawbar_force"], LOADS["vehicle_mass"])
    assert [float(said[3]), float(said[4])] == pytest.approx(
        [expected[0.25], expected[0.75]], abs=5e-4
    )
