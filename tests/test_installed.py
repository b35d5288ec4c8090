"""The installed product: the wheel in fresh venvs outside the checkout, run from another folder.

Each session builds the wheel (``project_wheel``) and installs it twice, without an index
from the local wheelhouse (``tasks.ensure_wheelhouse``): plain, and with the user extras.
Every command runs in a folder outside the checkout with a clean environment (no
``PYTHON*`` variables, no checkout folder on ``PATH``, a fresh user cache), as a user who
ran ``pip install`` would.
"""

import contextlib
import io
import json
import os
import shlex
import shutil
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import tasks

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
VERSION = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]

# Prints the subcommands of the parser the installed `hmcvt` entry point builds: the
# parser's parse_args is replaced by a report of its subparsers' choices.
_SUBCOMMANDS = """
import argparse, json, sys
from importlib.metadata import entry_points

(script,) = entry_points(group="console_scripts", name="hmcvt")

def report(parser, *args, **kwargs):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    print(json.dumps([name for a in subs for name in a.choices]))
    sys.exit(0)

argparse.ArgumentParser.parse_known_args = report  # every parse goes through it
sys.argv = ["hmcvt"]
script.load()()
"""

# Imports every module of the given installed packages (``__main__`` modules are scripts:
# found, not imported); prints each package's file and each module's import error or null.
_IMPORTS = """
import importlib, json, pkgutil, sys

files, modules = {}, {}
for top in sys.argv[1:]:
    package = importlib.import_module(top)
    files[top] = package.__file__
    names = [top, *(m.name for m in pkgutil.walk_packages(package.__path__, top + "."))]
    for name in names:
        if name.rpartition(".")[2] == "__main__":
            modules[name] = None
            continue
        try:
            importlib.import_module(name)
            modules[name] = None
        except Exception as err:
            missing = getattr(err, "name", None) if isinstance(err, ImportError) else None
            modules[name] = {"error": f"{type(err).__name__}: {err}", "missing": missing}
print(json.dumps({"files": files, "modules": modules}))
"""


@dataclass(frozen=True)
class Install:
    """One fresh venv with the wheel installed, and where and how its commands run."""

    name: str
    venv: Path
    workdir: Path
    env: dict[str, str]

    def run(self, *cmd: str | Path, cwd: Path | None = None, timeout: float = 300) -> str:
        """Run `cmd` (``hmcvt`` or ``python`` resolve to the venv's); return its stdout.

        Fails naming the command, the folder, the exit status and the end of its stderr.
        """
        exe = shutil.which(str(cmd[0]), path=self.env["PATH"])
        assert exe and Path(exe).parent == self.venv / "bin", f"{cmd[0]} resolves to {exe}"
        where = cwd or self.workdir
        where.mkdir(parents=True, exist_ok=True)
        argv = [exe, *map(str, cmd[1:])]
        done = subprocess.run(
            argv, cwd=where, env=self.env, capture_output=True, text=True, timeout=timeout
        )
        if done.returncode != 0:
            tail = "\n".join(done.stderr.strip().splitlines()[-20:])
            pytest.fail(
                f"[{self.name} install] `{shlex.join(argv)}` in {where} exited "
                f"{done.returncode}; its stderr ends:\n{tail}",
                pytrace=False,
            )
        return done.stdout


def _install(wheel: Path, extras: tuple[str, ...], wheelhouse: Path, venv: Path) -> None:
    """Make the venv `venv` and install `wheel` (with `extras`) into it from `wheelhouse`."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", venv], check=True, timeout=120)
    spec = f"{wheel}[{','.join(extras)}]" if extras else str(wheel)
    cmd = [sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install"]
    cmd += ["--quiet", "--no-compile", "--no-index", "--find-links", str(wheelhouse), spec]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"`{shlex.join(cmd)}` failed:\n{done.stderr[-3000:]}"


def _clean_env(venv: Path, home: Path) -> dict[str, str]:
    """The environment of a user of `venv`: no PYTHON* variables, nothing of the checkout."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env.pop("VIRTUAL_ENV", None)
    path = [p for p in env.get("PATH", os.defpath).split(os.pathsep) if p]
    path = [p for p in path if not Path(p).resolve().is_relative_to(ROOT)]
    env["PATH"] = os.pathsep.join([str(venv / "bin"), *path])
    env["XDG_CACHE_HOME"] = str(home / "cache")
    env["XDG_CONFIG_HOME"] = str(home / "config")
    env["MPLBACKEND"] = "Agg"
    return env


@pytest.fixture(scope="session")
def installs(project_wheel, wheelhouse, tmp_path_factory) -> Iterator[dict[str, Install]]:
    """The wheel installed twice, side by side: plain, and with the user extras.

    Both share a fresh user home (cache, config), so the FMUs are built at most once. The
    venvs (about 1 GB) are removed at the end of the session.
    """
    base = tmp_path_factory.mktemp("installed")
    assert not base.is_relative_to(ROOT), f"the installs must be outside {ROOT}"
    variants = {"plain": (), "extras": tasks.USER_EXTRAS}
    venvs = {name: base / f"venv-{name}" for name in variants}
    with ThreadPoolExecutor(max_workers=len(variants)) as pool:
        jobs = [
            pool.submit(_install, project_wheel.path, extras, wheelhouse, venvs[name])
            for name, extras in variants.items()
        ]
    for job in jobs:
        job.result()
    env = {name: _clean_env(venv, base / "home") for name, venv in venvs.items()}
    yield {name: Install(name, venvs[name], base / f"work-{name}", env[name]) for name in venvs}
    for venv in venvs.values():
        shutil.rmtree(venv, ignore_errors=True)


@pytest.fixture(scope="session")
def plain_install(installs) -> Install:
    """The wheel alone (``pip install hmcvt_cosim-*.whl``) in a fresh venv."""
    return installs["plain"]


@pytest.fixture(scope="session")
def extras_install(installs) -> Install:
    """The wheel with the user extras (tasks.USER_EXTRAS) in a fresh venv."""
    return installs["extras"]


@pytest.fixture(params=["plain", "extras"])
def installed(request, installs) -> Install:
    """Each install in turn."""
    return installs[request.param]


def test_installed_version_and_every_subcommands_help(installed):
    assert installed.run("hmcvt", "--version").strip() == f"hmcvt {VERSION}"
    commands = json.loads(installed.run("python", "-c", _SUBCOMMANDS))
    assert {"simulate", "identify"} <= set(commands), f"subcommands found: {commands}"

    def usage(command: str) -> str:
        return installed.run("hmcvt", command, "--help")

    with ThreadPoolExecutor(max_workers=min(4, os.cpu_count() or 1)) as pool:
        helps = dict(zip(commands, pool.map(usage, commands), strict=True))
    wrong = [c for c, text in helps.items() if not text.startswith(f"usage: hmcvt {c}")]
    assert wrong == [], f"`hmcvt COMMAND --help` printed no usage of COMMAND for {wrong}"


def test_every_module_of_the_installed_packages_imports(
    plain_install, extras_install, top_packages, package_files
):
    """Every module imports with the extras; without them only for want of an extra's package."""
    expected = set()
    for name in package_files:
        if name.endswith(".py"):
            parts = name.removesuffix(".py").split("/")
            expected.add(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    installs = (plain_install, extras_install)
    with ThreadPoolExecutor(max_workers=2) as pool:
        texts = pool.map(lambda i: i.run("python", "-c", _IMPORTS, *top_packages), installs)
    reports = {}
    for install, text in zip(installs, texts, strict=True):
        report = json.loads(text)
        outside = {
            t: f for t, f in report["files"].items() if not Path(f).is_relative_to(install.venv)
        }
        assert outside == {}, f"[{install.name}] packages imported from outside the venv: {outside}"
        found = set(report["modules"])
        assert found == expected, (
            f"[{install.name}] modules of the checkout not installed: {sorted(expected - found)}; "
            f"installed, not in the checkout: {sorted(found - expected)}"
        )
        reports[install.name] = report["modules"]
    broken = {m: e["error"] for m, e in reports["extras"].items() if e}
    assert broken == {}, f"modules that fail to import with the extras installed: {broken}"
    # without the extras a module may only miss a package that is not ours; as it imports
    # with the extras, they bring that package
    allowed = {
        m
        for m, e in reports["plain"].items()
        if e
        and e["error"].startswith("ModuleNotFoundError")
        and e["missing"]
        and e["missing"].split(".")[0] not in top_packages
    }
    broken = {m: e["error"] for m, e in reports["plain"].items() if e and m not in allowed}
    assert broken == {}, f"modules that fail to import in the plain install: {broken}"


def test_installed_simulate_builds_its_fmus_and_matches_the_checkout(
    plain_install, built_fmus, tmp_path
):
    """From an empty folder the wheel builds the FMUs into the user cache and runs the study.

    Its metrics equal those of the checkout's CLI on the session's FMUs (same machine, same
    sources and versions: bit for bit).
    """
    from cosim.cli.main import main
    from fmus.models import MODELS

    folder = plain_install.workdir / "simulate"
    argv = ["simulate", "--pedal", "0.5", "--no-plots", "--json"]
    (got,) = json.loads(plain_install.run("hmcvt", *argv, cwd=folder))
    cache = Path(plain_install.env["XDG_CACHE_HOME"]) / "hmcvt-cosim"
    cached = {p.name for p in cache.glob("*/*.fmu")}
    assert cached == {f"{m}.fmu" for m in MODELS}, f"user cache holds {sorted(cached)}"
    out = io.StringIO()
    fmu_dir = next(iter(built_fmus.values())).parent
    with contextlib.redirect_stdout(out):
        assert main([*argv, "--fmu-dir", str(fmu_dir), "--out", str(tmp_path / "out")]) == 0
    (want,) = json.loads(out.getvalue())

    def numbers(row):
        return {k: v for k, v in row.items() if isinstance(v, int | float)}

    assert got["pedal"] == 0.5 and got["start_complete"] is True
    assert numbers(got) == numbers(want) and len(numbers(want)) > 5


def test_installed_identify_recovers_eq9_from_step_files(plain_install):
    """``hmcvt identify --data`` on three step tests of eq. 9 returns eq. 9 (to 1e-8)."""
    from scipy import signal

    from hmcvt_plant.identified import EQ9_DENOMINATOR, EQ9_GAIN

    folder = plain_install.workdir / "identify"
    folder.mkdir(parents=True)
    files = []
    t = np.arange(601) * 0.005
    model = signal.TransferFunction([EQ9_GAIN], EQ9_DENOMINATOR)
    for k, (amplitude, step_s) in enumerate(((0.1, 0.5), (0.2, 0.3), (0.15, 0.4)), 1):
        u = np.where(t >= step_s - 1e-12, amplitude, 0.0)
        _, y, _ = signal.lsim(model, u, t, interp=False)
        files.append(folder / f"step{k}.csv")
        np.savetxt(files[-1], np.c_[t, u, y], delimiter=",", header="t,u,y", comments="")
    data = [a for f in files for a in ("--data", f.name)]
    columns = ["--time", "t", "--input", "u", "--output", "y", "--json"]
    report = json.loads(plain_install.run("hmcvt", "identify", *data, *columns, cwd=folder))
    got = [report["K"], report["a3"], report["a2"], report["a1"]]
    np.testing.assert_allclose(got, [EQ9_GAIN, *EQ9_DENOMINATOR[:3]], rtol=1e-8)
    assert report["structure"] == "P3"
