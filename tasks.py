#!/usr/bin/env python3
"""Bootstrap and run the project: ``python3 tasks.py study`` or ``python3 tasks.py test``.

Creates ``.venv`` beside this file if needed, installs the project with its extras (test, plot,
sweep, parquet; skipped when ``pyproject.toml`` is unchanged since the last install) and runs
the job in
the venv: ``study`` builds the FMUs into ``fmus/`` and runs the paper's start study;
``test`` installs Debian's ``fuzzylite`` CLI where it can (root on Debian), runs ruff and
then pytest (extra arguments go to pytest; the tests build their own FMUs).
"""

import hashlib
import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BIN = VENV / ("Scripts" if os.name == "nt" else "bin")
STAMP = VENV / ".install-stamp"
EXTRAS = "test,plot,sweep,parquet"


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


def ensure_fuzzylite_cli() -> None:
    """Install Debian's C++ ``fuzzylite`` CLI (a cross-check in the tests) where possible."""
    if shutil.which("fuzzylite") or not shutil.which("apt-get") or os.geteuid() != 0:
        return
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    for cmd in (["apt-get", "update", "-qq"], ["apt-get", "install", "-y", "-qq", "fuzzylite"]):
        if subprocess.call(cmd, env=env, stdout=subprocess.DEVNULL) != 0:
            print("note: could not install the fuzzylite CLI; its cross-check tests will skip")
            return


def main(argv: list[str]) -> int:
    jobs = {"study", "test"}
    if len(argv) < 1 or argv[0] not in jobs:
        print(f"usage: python3 tasks.py {{{'|'.join(sorted(jobs))}}} [extra arguments]")
        return 2
    job, extra = argv[0], argv[1:]
    ensure_venv()
    if job == "test":
        ensure_fuzzylite_cli()
        run(BIN / "ruff", "check", ".")
        run(BIN / "ruff", "format", "--check", ".")
        run(BIN / "python", "-m", "pytest", "-q", *extra)
    else:
        run(BIN / "hmcvt", "build-fmus")
        run(BIN / "hmcvt", "simulate", *extra)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
