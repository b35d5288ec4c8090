"""The wheel: built quietly, carrying every package folder and data file of the checkout."""

import zipfile
from pathlib import Path, PurePosixPath

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.integration
def test_wheel_builds_without_warnings_and_carries_the_reference_files(project_wheel):
    noise = [line for line in project_wheel.log.splitlines() if "Warning" in line]
    noise += [line for line in project_wheel.log.splitlines() if "deprecat" in line]
    assert noise == [], project_wheel.log
    names = zipfile.ZipFile(project_wheel.path).namelist()
    for model in ("HmcvtPlant", "FuzzyStartController", "PedalSource", "HmcvtStart"):
        assert f"fmus/reference/{model}/readme.md" in names


@pytest.mark.integration
def test_wheel_carries_every_package_folder_and_file_of_the_checkout(
    project_wheel, top_packages, package_files
):
    """Every package folder and file under the checkout's packages is in the wheel; no other.

    Package folders are every folder with an ``__init__.py`` under a top-level package,
    found by walking the checkout, so a new subpackage the packaging configuration misses
    fails here; files are those git has (tracked or not, not ignored), data included.
    """
    names = set(zipfile.ZipFile(project_wheel.path).namelist())
    inits = [
        p.relative_to(ROOT).as_posix()
        for t in top_packages
        for p in (ROOT / t).rglob("__init__.py")
    ]
    missing = sorted(n for n in {*inits, *package_files} if n not in names)
    missing_folders = sorted({str(PurePosixPath(n).parent) for n in missing})
    assert missing == [], (
        f"the wheel lacks {len(missing)} file(s) of the checkout, in {', '.join(missing_folders)} "
        f"(pyproject.toml: [tool.setuptools.packages.find], package-data): "
        f"{', '.join(missing[:20])}"
    )
    stray = sorted(
        n for n in names if n.split("/")[0] not in top_packages and ".dist-info/" not in n
    )
    assert stray == [], f"the wheel carries files outside the packages {top_packages}: {stray}"
