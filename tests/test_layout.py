"""The repository's shape: tests mirror the packages, and no source file outgrows 500 lines."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("hmcvt_ports", "hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim")
MAX_LINES = 500


def _packages() -> set[Path]:
    return {p.parent.relative_to(ROOT) for top in TOPS for p in (ROOT / top).rglob("__init__.py")}


def test_each_test_folder_matches_a_package():
    folders = {p.parent.relative_to(ROOT / "tests") for p in (ROOT / "tests").rglob("test_*.py")}
    folders.discard(Path("."))  # tests of the whole repository (docs, packaging, layers)
    strays = sorted(str(f) for f in folders if f not in _packages())
    assert not strays, f"test folders without a package of the same path: {strays}"


def test_each_package_with_modules_has_its_test_folder():
    missing = sorted(
        str(p)
        for p in _packages()
        if any(m.name != "__init__.py" for m in (ROOT / p).glob("*.py"))
        and not list((ROOT / "tests" / p).glob("test_*.py"))
    )
    assert not missing, f"packages whose tests/<package>/ holds no test_*.py: {missing}"


@pytest.mark.parametrize("top", TOPS)
def test_no_source_file_is_over_500_lines(top):
    long = {
        str(p.relative_to(ROOT)): n
        for p in sorted((ROOT / top).rglob("*.py"))
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert not long, f"split these along their concerns (at most {MAX_LINES} lines): {long}"
