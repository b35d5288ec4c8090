"""The documented follow-ups of the quick start, run exactly as written in the docs."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[3]
VENV_BIN = Path(sys.executable).parent


def _blocks(doc: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", (ROOT / doc).read_text(), flags=re.S)


@pytest.fixture
def workdir(built_fmus, tmp_path) -> Path:
    """A folder with ``fmus/`` holding the built FMUs, as after the quick start."""
    (tmp_path / "fmus").mkdir()
    for name, path in built_fmus.items():
        (tmp_path / "fmus" / f"{name}.fmu").symlink_to(path)
    return tmp_path


def test_python_snippet_of_docs_cosim_runs_as_written(workdir):
    (snippet,) = [b for b in _blocks("docs/cosim.md", "python") if "run_study" in b]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "XDG_CACHE_HOME": str(workdir / "cache")}
    done = subprocess.run(
        [sys.executable, "-c", snippet], cwd=workdir, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0].startswith("pedal") and "pedal 60 %, plant.vehicle_drawbar_force=29150" in lines
    assert any(line.startswith("pedal 60 %: start ") for line in lines)
    assert 150.0 < float(lines[-1]) < 200.0  # rad/s, the governed engine under load
    assert not (workdir / "cache").exists()  # ./fmus was used, nothing was built


def test_fmpy_show_plot_commands_of_the_docs_work_after_the_quick_start(workdir):
    commands = sorted(
        {
            line.strip()
            for doc in ("README.md", "docs/fmus.md")
            for line in (ROOT / doc).read_text().splitlines()
            if re.fullmatch(
                r"\s*fmpy simulate fmus/\w+\.fmu --show-plot( --output-variables [\w ]+)?", line
            )
        }
    )
    assert len(commands) == 3  # the three FMUs
    browser = workdir / "browser.py"  # a headless "browser": fetches the page plotly serves
    browser.write_text(
        "import sys, urllib.request\n"
        "open(sys.argv[1].rsplit(':', 1)[1] + '.html', 'wb')"
        ".write(urllib.request.urlopen(sys.argv[1]).read())\n"
    )
    env = {**os.environ, "BROWSER": f"{sys.executable} {browser} %s &"}
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env['PATH']}"
    for command in commands:
        done = subprocess.run(
            command.split(), cwd=workdir, env=env, capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, (command, done.stderr)
    pages = [p.read_text() for p in workdir.glob("*.html")]
    assert len(pages) == 3 and all("plotly" in page for page in pages)
