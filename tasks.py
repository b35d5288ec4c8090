#!/usr/bin/env python3
"""Bootstrap and run the project: ``python3 tasks.py study``, ``test`` or ``bench``.

Creates ``.venv`` beside this file if needed, installs the project with its extras (test, plot,
export, sweep, parquet; skipped when ``pyproject.toml`` is unchanged since the last install) and
runs the job in the venv: ``study`` builds the FMUs into ``fmus/`` and runs the paper's start
study; ``test`` installs Debian's ``fuzzylite`` CLI, ``libtbb12`` (for ecos) and ``valgrind``
where it can (root on Debian), runs ruff and then pytest (extra arguments go to pytest; the
tests build their own FMUs); ``bench`` builds the FMUs into a temporary folder and runs every
benchmark (``bench/run_all.py``; extra arguments go to it), which rewrites BENCHMARKS.md.
"""

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".install-stamp"
EXTRAS = "test,plot,export,sweep,parquet"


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
    """Create the venv and (re)install the project when pyproject.toml changed."""
    if not (BIN / "python").exists():
        venv.create(VENV, with_pip=True)
    digest = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    if STAMP.exists() and STAMP.read_text() == digest:
        return
    run(BIN / "python", "-m", "pip", "install", "--quiet", "--upgrade", "pip", quiet=True)
    run(BIN / "python", "-m", "pip", "install", "--quiet", "-e", f".[{EXTRAS}]", quiet=True)
    STAMP.write_text(digest)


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
