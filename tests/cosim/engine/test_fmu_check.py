"""An FMU refused before its library is loaded: the ELF check and its once-per-content cache."""

import _ctypes
import platform
import shutil
import signal
import struct
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from zip_archives import edit_zip

from cosim.engine import fmu_check
from cosim.engine.fmu_check import check_fmu, library_problem
from cosim.errors import ConfigurationError

linux = pytest.mark.skipif(
    platform.system() != "Linux" or platform.machine().lower() not in ("x86_64", "amd64"),
    reason="the ELF check runs on Linux; these bytes are an x86-64 library",
)
LIBRARY = Path(_ctypes.__file__)  # a 64-bit shared library of this Python, exporting PyInit__ctypes


def _patched(data: bytes, offset: int, fmt: str, value: int) -> bytes:
    out = bytearray(data)
    struct.pack_into(fmt, out, offset, value)
    return bytes(out)


@linux
def test_library_problem_accepts_a_whole_library_exporting_the_functions():
    assert library_problem(LIBRARY.read_bytes(), ("PyInit__ctypes",)) is None


@linux
@pytest.mark.parametrize("fraction", [0.999, 0.9, 0.5, 0.1])
def test_library_problem_refuses_every_truncation(fraction):
    data = LIBRARY.read_bytes()
    cut = data[: int(len(data) * fraction)]
    assert library_problem(cut).startswith(f"is truncated or damaged: {len(cut)} bytes")


@linux
@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (lambda d: d[:63], "is not an ELF shared library (no ELF header)"),
        (lambda d: bytes(len(d)), "is not an ELF shared library (no ELF header)"),
        (lambda d: _patched(d, 4, "<B", 1), "is not a 64-bit little-endian ELF file"),
        (lambda d: _patched(d, 16, "<H", 2), "is not a shared library (ELF type 2)"),
        (lambda d: _patched(d, 18, "<H", 183), "is built for another CPU (ELF machine 183"),
        (lambda d: _patched(d, 58, "<H", 40), "is damaged (unexpected ELF header sizes)"),
    ],
)
def test_library_problem_names_what_is_wrong(edit, problem):
    assert library_problem(edit(LIBRARY.read_bytes())).startswith(problem)


@linux
def test_library_problem_names_the_functions_it_does_not_export():
    problem = library_problem(LIBRARY.read_bytes(), ("PyInit__ctypes", "fmi2DoStep"))
    assert problem == "does not export fmi2DoStep: it is not this FMU's library"


@linux
@pytest.mark.integration
def test_a_truncation_the_check_refuses_kills_a_process_that_loads_it(built_fmus, tmp_path):
    """The independent truth: the dynamic loader itself dies of SIGBUS on this library."""
    member = "binaries/linux64/HmcvtPlant.so"
    data = zipfile.ZipFile(built_fmus["HmcvtPlant"]).read(member)
    library = tmp_path / "HmcvtPlant.so"
    library.write_bytes(data[: len(data) // 2])
    assert "is truncated or damaged" in library_problem(library.read_bytes())
    probe = subprocess.run(
        [sys.executable, "-c", f"import ctypes; ctypes.CDLL({str(library)!r})"],
        capture_output=True,
        timeout=60,
        check=False,
    )
    assert probe.returncode == -signal.SIGBUS


@pytest.mark.integration
def test_check_fmu_runs_once_per_content_and_names_each_path(built_fmus, tmp_path, monkeypatch):
    monkeypatch.setattr(fmu_check, "_CHECKED", {})
    calls = []
    verdict = fmu_check._verdict
    monkeypatch.setattr(fmu_check, "_verdict", lambda path: calls.append(path) or verdict(path))
    plant = built_fmus["HmcvtPlant"]
    copy = shutil.copy(plant, tmp_path / "copy.fmu")
    md = check_fmu(plant)
    assert check_fmu(copy) is md and check_fmu(plant, "plant") is md
    assert calls == [plant]  # the copy has the same content: checked once
    member = "binaries/linux64/HmcvtPlant.so"
    broken = edit_zip(plant, tmp_path / "broken.fmu", {member: lambda b: b[:1000]})
    again = shutil.copy(broken, tmp_path / "again.fmu")
    for path, name in ((broken, "a"), (again, "b")):
        with pytest.raises(ConfigurationError) as err:
            check_fmu(path, name)
        assert str(err.value).startswith(f"component {name!r}: {path}: {member} is truncated")
    assert calls == [plant, broken]
