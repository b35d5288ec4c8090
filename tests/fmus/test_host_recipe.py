"""docs/fmus.md "Use the FMUs in your tool": the wiring table, the C-host recipe as written, and
the lines of ``hmcvt host-env`` it runs the host with."""

import os
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from cosim.cli.main import main
from cosim.engine.system import STUDY_CONNECTIONS, STUDY_INSTANCES
from fmus.host_env import HOST_VARIABLES
from hmcvt_plant import Plant, default_params
from hmcvt_plant.plant_ports import CLUTCH_START

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "fmus.md").read_text()
SECTION = DOC.split("## Use the FMUs in your tool", 1)[1].split("\n## ", 1)[0]


def test_the_wiring_table_is_the_study_wiring():
    rows = re.findall(r"^\| `(\w+)\.(\w+)` \| `(\w+)\.(\w+)` \|", SECTION, flags=re.M)
    models = {model: instance for instance, model in STUDY_INSTANCES.items()}
    wired = {(models[a], x, models[b], y) for a, x, b, y in rows}
    assert wired == {
        (c.start_component, c.start_variable, c.end_component, c.end_variable)
        for c in STUDY_CONNECTIONS
    }


@pytest.fixture
def recipe_dir(built_fmus, tmp_path) -> Path:
    """A folder laid out like the repository after the quick start, for the recipe."""
    (tmp_path / "fmus").mkdir()
    shutil.copy(built_fmus["HmcvtPlant"], tmp_path / "fmus" / "HmcvtPlant.fmu")
    (tmp_path / "tests" / "fmus").mkdir(parents=True)
    shutil.copy(ROOT / "tests" / "fmus" / "c_host.c", tmp_path / "tests" / "fmus")
    return tmp_path


def _run_recipe(folder: Path, before_host: str = "") -> subprocess.CompletedProcess:
    """Run the documented ``sh`` block in ``folder``; ``before_host`` runs just before the host."""
    (script,) = re.findall(r"```sh\n(.*?)```", SECTION, flags=re.S)
    env = {**os.environ, "PY": sys.executable}
    for name in HOST_VARIABLES:
        env.pop(name, None)
    return subprocess.run(
        ["bash", "-euo", "pipefail", "-c", script.replace("./c_host ", f"{before_host}./c_host ")],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )


def test_the_c_host_recipe_runs_the_plant_as_the_library_does(recipe_dir):
    done = _run_recipe(recipe_dir)
    assert done.returncode == 0, done.stdout + done.stderr
    got = dict(re.findall(r"^out (\d+) (\S+)$", done.stdout, flags=re.M))
    plant = Plant(default_params())
    for k in range(300):  # the FMU alone: its inputs' start values, pedal 0.6, sigma_cmd 0.5
        plant.step(k * 0.01, 0.01, {"pedal": 0.6, "sigma_cmd": 0.5, **CLUTCH_START})
    out = plant.outputs()
    assert float(got["2"]) == pytest.approx(out["engine_speed"], rel=1e-12)
    assert float(got["14"]) == pytest.approx(out["vehicle_speed"], rel=1e-12)
    assert "freed" in done.stdout


def test_a_missing_numpy_is_named_in_the_log(recipe_dir, tmp_path):
    """A PYTHONHOME whose installation has no site-packages, and no PYTHONPATH."""
    lib = Path(sysconfig.get_paths(vars={"base": sys.base_prefix})["stdlib"])
    home = tmp_path / "home" / "lib" / lib.name
    home.mkdir(parents=True)
    for entry in lib.iterdir():
        if entry.name != "site-packages":
            (home / entry.name).symlink_to(entry)
    # an activated venv's python on PATH would give the embedded interpreter its site-packages
    path = os.pathsep.join(
        p for p in os.environ["PATH"].split(os.pathsep) if Path(p) != Path(sys.executable).parent
    )
    before = f"export PYTHONHOME={home.parents[1]} PATH={shlex.quote(path)}; unset PYTHONPATH; "
    done = _run_recipe(recipe_dir, before)
    assert "fmi2Instantiate failed" in done.stdout, done.stdout + done.stderr
    assert "Fatal py exception encountered: [ctor] findClass" in done.stdout  # as docs say
    assert """ModuleNotFoundError("No module named 'numpy'")""" in done.stdout


LINUX_ONLY = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="LD_PRELOAD: Linux")


@LINUX_ONLY
def test_host_env_prints_this_interpreters_libpython_home_and_numpy(capsys):
    assert main(["host-env"]) == 0
    lines = capsys.readouterr().out.splitlines()
    env = dict(shlex.split(line)[0].split("=", 1) for line in lines)
    assert list(env) == list(HOST_VARIABLES) and len(lines) == 3
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    library = Path(env["LD_PRELOAD"])
    assert library.is_absolute() and library.is_file()
    assert library.name.startswith(f"libpython{version}.so")
    home = Path(env["PYTHONHOME"].split(":")[0])
    assert (home / "lib" / f"python{version}" / "os.py").is_file()  # its standard library
    assert Path(env["PYTHONPATH"], "numpy", "__init__.py").is_file()


@LINUX_ONLY
def test_host_env_without_a_shared_libpython_is_one_line_and_exit_2(capsys, monkeypatch):
    real = sysconfig.get_config_var
    monkeypatch.setattr(
        sysconfig, "get_config_var", lambda name: 0 if name == "Py_ENABLE_SHARED" else real(name)
    )
    assert main(["host-env"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("hmcvt host-env: error: ") and "--enable-shared" in err
