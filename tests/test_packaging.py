"""The package builds quietly: no deprecation warnings from our packaging configuration."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.integration
def test_wheel_builds_without_warnings_and_carries_the_reference_files(tmp_path):
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--quiet",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    noise = [line for line in done.stderr.splitlines() if "Warning" in line or "deprecat" in line]
    noise = [line for line in noise if "Location" not in line]  # pip's own index notes
    assert noise == []
    (wheel,) = tmp_path.glob("hmcvt_cosim-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for model in ("HmcvtPlant", "FuzzyStartController", "PedalSource", "HmcvtStart"):
        assert f"fmus/reference/{model}/readme.md" in names
    assert "hmcvt_ports/__init__.py" in names
