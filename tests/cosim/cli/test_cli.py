"""Tests of ``hmcvt simulate`` / ``hmcvt export-ssp``: bad input gives exit 2, no traceback."""

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from cosim.cli.main import main
from cosim.engine.system import Component, Connection, Experiment, System
from cosim.exchange.ssp import write_ssp


def _fail(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert err.count("\n") >= 1
    return err


@pytest.mark.parametrize("pedal", ["1.5", "-0.1", "nan"])
def test_simulate_rejects_pedal_outside_unit_interval(capsys, tmp_path, pedal):
    err = _fail(capsys, ["simulate", "--pedal", "0.5", pedal, "--fmu-dir", str(tmp_path)])
    assert "pedal opening must be within [0, 1], got" in err


@pytest.mark.parametrize("step", ["0", "-0.005"])
def test_simulate_rejects_non_positive_step(capsys, step):
    err = _fail(capsys, ["simulate", "--step", step])
    assert f'step must be a finite number > 0 s or "coupling", got {float(step)}' in err


def test_simulate_rejects_bad_stop_time_and_names_missing_fmus(capsys, tmp_path):
    assert "stop time must be" in _fail(capsys, ["simulate", "--stop-time", "-1"])
    err = _fail(capsys, ["simulate", "--fmu-dir", str(tmp_path / "none")])
    assert "FMU not found:" in err and "HmcvtPlant.fmu" in err and "hmcvt build-fmus" in err


def test_simulate_rejects_non_number_via_argparse(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--pedal", "half"])
    assert info.value.code == 2
    assert "invalid float value: 'half'" in capsys.readouterr().err


def test_export_ssp_rejects_wrong_suffix_and_pedal(capsys, tmp_path):
    err = _fail(capsys, ["export-ssp", "--out", str(tmp_path / "x.zip"), "--pedal", "2"])
    assert "pedal opening must be within [0, 1], got 2.0" in err


def test_simulate_ssp_missing_file_and_conflict(capsys, tmp_path):
    assert "SSP file not found" in _fail(capsys, ["simulate", "--ssp", str(tmp_path / "a.ssp")])
    err = _fail(capsys, ["simulate", "--ssp", str(tmp_path / "a.ssp"), "--pedal", "0.5"])
    assert "--pedal and --ssp exclude each other" in err


def test_simulate_ssp_refuses_unsafe_archive(capsys, tmp_path):
    path = tmp_path / "evil.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("../../escape.txt", "boom")
    err = _fail(capsys, ["simulate", "--ssp", str(path), "--out", str(tmp_path / "o")])
    assert "would land outside the extraction folder; refused" in err
    assert not (tmp_path / "escape.txt").exists()


def _archive(toys, tmp_path, connection, fmu=None):
    system = System(
        "bad",
        (
            Component("s", toys["CosimToySampler"]),
            Component("i", fmu or toys["CosimToyIntegrator"]),
        ),
        (),
        Experiment(stop_time_s=0.2, step_size_s=0.1),
    )
    path = write_ssp(system, tmp_path / "bad.ssp")
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    ssd = members["SystemStructure.ssd"].decode()
    members["SystemStructure.ssd"] = ssd.replace(
        "</ssd:Elements>", "</ssd:Elements>" + connection
    ).encode()
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return path


@pytest.mark.integration
@pytest.mark.parametrize(
    ("connection", "message"),
    [
        (("s", "y", "nobody", "u"), "unknown component 'nobody'; the system has: s, i"),
        (("s", "y", "i", "speed"), "i (CosimToyIntegrator) has no variable 'speed'"),
        (("s", "flag", "i", "u"), "type mismatch, s.flag is Boolean but i.u is Real"),
    ],
)
def test_simulate_ssp_bad_connections(capsys, toys, tmp_path, connection, message):
    a, b, c, d = connection
    xml = (
        f'<ssd:Connections><ssd:Connection startElement="{a}" startConnector="{b}" '
        f'endElement="{c}" endConnector="{d}"/></ssd:Connections>'
    )
    path = _archive(toys, tmp_path, xml)
    assert message in _fail(capsys, ["simulate", "--ssp", str(path), "--out", str(tmp_path)])


@pytest.mark.integration
def test_simulate_ssp_missing_fmu_in_archive(capsys, toys, tmp_path):
    path = _archive(toys, tmp_path, "")
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist() if "Integrator" not in n}
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    err = _fail(capsys, ["simulate", "--ssp", str(path), "--out", str(tmp_path)])
    assert "component 'i': FMU file not found" in err


@pytest.mark.integration
def test_simulate_ssp_runs_toy_archive(capsys, toys, tmp_path):
    system = System(
        "toy",
        (
            Component("src", toys["CosimToyStep"], {"value": 3.0}),
            Component("x", toys["CosimToyIntegrator"]),
        ),
        (Connection("src", "y", "x", "u"),),
        Experiment(stop_time_s=1.0, step_size_s=0.25),
    )
    path = write_ssp(system, tmp_path / "toy.ssp")
    assert main(["simulate", "--ssp", str(path), "--out", str(tmp_path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["rows"] == 5 and info["columns"][0] == "time"
    lines = (tmp_path / "toy.csv").read_text().splitlines()
    assert lines[0] == '"time","src.y","x.y","x.steps"'
    assert lines[-1] == "1.0,3.0,3.0,4"


def test_cli_console_entry_ends_with_the_exit_status_of_main():
    """``python -m cosim`` (= the ``hmcvt`` script, ``cosim.__main__:main``) keeps main's status."""
    root = Path(__file__).resolve().parents[3]

    def hmcvt(*argv):
        return subprocess.run(
            [sys.executable, "-m", "cosim", *argv],
            capture_output=True,
            text=True,
            cwd=root,
            timeout=60,
            check=False,
        )

    ok = hmcvt("table", "--csv")
    assert ok.returncode == 0 and ok.stdout.count("\n") == 10, ok.stderr
    bad = hmcvt("simulate", "--pedal", "2")
    assert bad.returncode == 2
    assert "pedal opening must be within [0, 1], got 2.0" in bad.stderr


def test_the_cli_builds_its_parser_without_scipy_signal_or_matplotlib():
    """`hmcvt --help` and every handler's parser stay light: heavy modules load on use."""
    code = (
        "import sys; from cosim.cli.main import _build_parser; parser = _build_parser(); "
        "(sub,) = [a for a in parser._actions if a.dest == 'command']; "
        "[p.format_help() for p in sub.choices.values()]; "
        "heavy = ('scipy.signal', 'matplotlib', 'scipy.stats'); "
        "print(sorted(m for m in heavy if m in sys.modules), 'fmpy' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[] True"  # fmpy: the options (and their imports) were built


def test_the_cli_adds_a_commands_options_only_once_it_is_chosen():
    """`hmcvt --help` loads neither numpy nor fmpy; `hmcvt simulate --help` loads what it needs."""
    code = (
        "import sys; from cosim.cli.main import _build_parser; parser = _build_parser(); "
        "loaded = lambda: sorted(m for m in ('numpy', 'fmpy') if m in sys.modules); "
        "print(loaded()); parser.parse_args(['table']); print(loaded()); "
        "parser.parse_args(['simulate']); print(loaded())"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split("\n")[:3] == ["[]", "[]", "['fmpy', 'numpy']"]


def test_identify_package_names_load_on_first_use():
    import importlib

    import cosim.identify as identify

    assert sorted(identify.__all__) == sorted(identify._HOME)
    for name, home in identify._HOME.items():
        module = importlib.import_module(f"cosim.identify.{home}")
        assert getattr(identify, name) is getattr(module, name)
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        identify.nothing  # noqa: B018
