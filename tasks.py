#!/usr/bin/env python3
"""Bootstrap and run the project: ``python3 tasks.py study``, ``test`` or ``bench``.

Creates ``.venv`` beside this file if needed, installs the project with its extras (test, plot,
export, sweep, parquet, tune; skipped when ``pyproject.toml`` is unchanged since the last install),
keeps a wheelhouse of the installed dependency versions (``.venv/wheelhouse``, for the tests of
the installed wheel) and runs the job in the venv: ``study`` builds the FMUs into ``fmus/`` and
runs the paper's start study; ``test`` installs Debian's ``fuzzylite`` CLI, ``libtbb12`` (for
ecos) and ``valgrind`` where it can (root on Debian), runs ruff and then pytest (extra arguments
go to pytest; the tests build their own FMUs and test the installed wheel); ``bench`` builds the
FMUs into a temporary folder and runs every benchmark (``bench/run_all.py``; extra arguments go
to it), which rewrites BENCHMARKS.md.
"""

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".install-stamp"
EXTRAS = "test,plot,export,sweep,parquet,tune"
#: The extras a user installs; tests/test_installed.py installs the wheel with them.
USER_EXTRAS = ("sweep", "export", "parquet", "plot", "tune")
WHEELHOUSE = VENV / "wheelhouse"


def run(*cmd: str | Path, quiet: bool = False) -> None:
    """Run a command in the project folder, exit with its status on failure.

    ``quiet`` keeps the command's output unless it fails (pip's and the build backend's
    notes are noise in the quick start).
    """
    print("+", " ".join(str(c) for c in cmd), flush=True)
    done = subprocess.run([str(c) for c in cmd], cwd=ROOT, capture_output=quiet, text=True)
    if done.returncode != 0:
        if quiet:
            sys.stdout.write(done.stdout)
            sys.stderr.write(done.stderr)
        sys.exit(done.returncode)


def ensure_venv() -> None:
    """Create the venv, (re)install the project when pyproject.toml changed, keep the wheelhouse."""
    if not (BIN / "python").exists():
        venv.create(VENV, with_pip=True)
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == digest:
        if (WHEELHOUSE / ".stamp").is_file():
            return
    else:
        run(BIN / "python", "-m", "pip", "install", "--quiet", "--upgrade", "pip", quiet=True)
        run(BIN / "python", "-m", "pip", "install", "--quiet", "-e", f".[{EXTRAS}]", quiet=True)
        STAMP.write_text(digest)
    print("+ wheelhouse of the installed versions:", WHEELHOUSE, flush=True)
    try:
        ensure_wheelhouse(BIN / "python", WHEELHOUSE)
    except RuntimeError as err:
        sys.exit(f"error: {err}")


def ensure_wheelhouse(python: Path, wheelhouse: Path) -> Path:
    """Fill `wheelhouse` with wheels to build and install this project without an index.

    The build requirements, the dependencies and those of :data:`USER_EXTRAS`, at the
    versions installed in `python`'s environment (``pip wheel`` from pip's cache after the
    first time). Rebuilt only when those versions or the project's requirements change;
    tests/test_installed.py installs the wheel from it with ``--no-index``. Raises
    RuntimeError naming the failed pip command.
    """
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    wanted = list(project["build-system"]["requires"]) + project["project"]["dependencies"]
    for extra in USER_EXTRAS:
        wanted += project["project"]["optional-dependencies"][extra]
    pins = _pip(python, "freeze", "--exclude-editable").splitlines()
    pins = [line for line in pins if not line.lower().startswith(("hmcvt-cosim", "hmcvt_cosim"))]
    key = hashlib.sha256("\n".join([*wanted, "--", *pins]).encode()).hexdigest()
    stamp = wheelhouse / ".stamp"
    if stamp.is_file() and stamp.read_text() == key:
        return wheelhouse
    wheelhouse.mkdir(parents=True, exist_ok=True)
    constraints = wheelhouse / "constraints.txt"
    constraints.write_text("\n".join(pins) + "\n")
    _pip(python, "wheel", "--quiet", "-w", wheelhouse, "-c", constraints, *wanted)
    stamp.write_text(key)
    return wheelhouse


def _pip(python: Path, *args: str | Path) -> str:
    """Run ``python -m pip ARGS``; return its output, raise RuntimeError with its error tail."""
    cmd = [str(python), "-m", "pip", "--disable-pip-version-check", *map(str, args)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        tail = "\n".join(done.stderr.strip().splitlines()[-15:])
        raise RuntimeError(f"{' '.join(cmd)} failed (exit {done.returncode}):\n{tail}")
    return done.stdout


def _debian_package_installed(name: str) -> bool:
    done = subprocess.run(
        ["dpkg-query", "-W", "-f=${Status}", name], capture_output=True, text=True
    )
    return done.returncode == 0 and "install ok installed" in done.stdout


def ensure_debian_packages() -> None:
    """Install Debian packages the tests use, where possible (root on Debian).

    ``fuzzylite`` (the C++ CLI, a cross-check of the fuzzy engine), ``libtbb12`` (needed
    by ecospy, the ecos-then-FMPy exit test) and ``valgrind`` (the exit tests).
    """
    if not shutil.which("apt-get") or os.geteuid() != 0:
        return
    packages = ("fuzzylite", "libtbb12", "valgrind")
    wanted = [p for p in packages if not _debian_package_installed(p)]
    if not wanted:
        return
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", *wanted]):
        if subprocess.call(cmd, env=env, stdout=subprocess.DEVNULL) != 0:
            print(f"note: could not install {', '.join(wanted)}; the tests that need them skip")
            return


def main(argv: list[str]) -> int:
    jobs = {"bench", "study", "test"}
    if len(argv) < 1 or argv[0] not in jobs:
        print(f"usage: python3 tasks.py {{{'|'.join(sorted(jobs))}}} [extra arguments]")
        return 2
    job, extra = argv[0], argv[1:]
    ensure_venv()
    if job == "test":
        ensure_debian_packages()
        run(BIN / "ruff", "check", ".")
        run(BIN / "ruff", "format", "--check", ".")
        if extra[:1] == ["--quick"]:  # the inner loop: no FMU-building or slow tier
            extra = ["-m", "not slow and not integration", *extra[1:]]
        run(BIN / "python", "-m", "pytest", "-q", *extra)
    elif job == "bench":
        with tempfile.TemporaryDirectory(prefix="hmcvt_bench_fmus_") as fmu_dir:
            run(BIN / "hmcvt", "build-fmus", "--out", fmu_dir, quiet=True)
            run(BIN / "python", ROOT / "bench" / "run_all.py", "--fmu-dir", fmu_dir, *extra)
    else:
        run(BIN / "hmcvt", "build-fmus")
        run(BIN / "hmcvt", "simulate", *extra)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
