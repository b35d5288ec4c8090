"""fmus.cache: the FMUs on demand, built once into the user cache and reused."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fmus.cache import cache_dir
from fmus.keys import source_key
from fmus.models import MODELS

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[2]


def _hmcvt(cwd: Path, cache: Path, *argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "PYTHONPATH": str(ROOT)}
    code = "import sys; from cosim.cli.main import main; sys.argv[0] = 'hmcvt'; sys.exit(main())"
    return subprocess.run(
        [sys.executable, "-c", code, *argv], cwd=cwd, env=env, capture_output=True, text=True
    )


def test_simulate_in_an_empty_folder_builds_the_fmus_once(tmp_path):
    work, cache = tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    argv = ("simulate", "--no-plots", "--json", "--stop-time", "1", "--pedal", "0.5")
    first = _hmcvt(work, cache, *argv)
    assert first.returncode == 0, first.stderr
    assert "building the FMI 2.0 FMUs once into" in first.stderr
    folder = cache / "hmcvt-cosim" / f"fmus-fmi2-{source_key()}"
    fmus = sorted(folder.glob("*.fmu"))
    assert [p.stem for p in fmus] == sorted(MODELS)
    stamps = [p.stat().st_mtime_ns for p in fmus]
    second = _hmcvt(work, cache, *argv)
    assert second.returncode == 0, second.stderr
    assert "building" not in second.stderr  # the build did not rerun
    assert [p.stat().st_mtime_ns for p in fmus] == stamps
    assert json.loads(first.stdout) == json.loads(second.stdout)
    assert sorted(p.name for p in work.iterdir()) == ["results"]


def test_a_stale_cache_is_rebuilt_and_removed(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    stale = cache_dir() / "fmus-0.0.1-py311-pythonfmu0.7.0-000000000000"  # before FMI 3
    stale_fmi2 = cache_dir() / "fmus-fmi2-0.0.1-py311-pythonfmu0.7.0-000000000000"
    fmi3 = cache_dir() / f"fmus-fmi3-{source_key(3)}"  # another FMI version: kept
    recent = cache_dir() / "fmus-fmi2-0.0.2-py311-pythonfmu0.7.0-111111111111"  # in use
    for folder in (stale, stale_fmi2, fmi3, recent):
        folder.mkdir(parents=True)
        for name in MODELS:
            (folder / f"{name}.fmu").write_bytes(b"old")
    from fmus.cache import STALE_AFTER_S, cached_fmus

    day_ago = time.time() - STALE_AFTER_S - 60.0
    for folder in (stale, stale_fmi2):
        os.utime(folder, (day_ago, day_ago))
    lines = []
    fmus = cached_fmus(notify=lines.append)
    assert len(lines) == 1 and not stale.exists() and not stale_fmi2.exists()
    assert recent.is_dir()  # another checkout's, used within the day: kept
    assert fmi3.is_dir() and source_key(3) != source_key(2)
    assert all(
        p.stat().st_size > 10_000 and p.parent.name.endswith(source_key()) for p in fmus.values()
    )
    assert cached_fmus(notify=lines.append) == fmus and len(lines) == 1


def test_fmi3_fmus_are_cached_in_their_own_folder(tmp_path, monkeypatch, umask):
    from fmpy import read_model_description

    from fmus.cache import cached_fmus

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    umask(0o022)
    lines = []
    fmus = cached_fmus(notify=lines.append, fmi=3)
    folder = cache_dir() / f"fmus-fmi3-{source_key(3)}"
    assert lines == [f"building the FMI 3.0 FMUs once into {folder} (reused by later runs)"]
    assert oct(folder.stat().st_mode & 0o777) == "0o755"  # the umask's, not mkdtemp's 0700
    assert {oct(p.stat().st_mode & 0o777) for p in fmus.values()} == {"0o644"}
    assert {read_model_description(str(p)).fmiVersion for p in fmus.values()} == {"3.0"}
    assert cached_fmus(notify=lines.append, fmi=3) == fmus and len(lines) == 1
