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


def test_the_architecture_map_names_every_module():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    missing = []
    for top in TOPS:
        for path in sorted((ROOT / top).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if path.name == "__init__.py" and rel != "cosim/__init__.py":
                continue  # a package's docstring is its map (cosim's is the public face)
            folder = path.parent.relative_to(ROOT).as_posix()
            here = [row for row in rows if row.startswith(f"| `{folder}/")]
            named = (f"`{rel}`" in text) or any(
                f"`{path.stem}`" in row or f"`{path.name}`" in row for row in here
            )
            if not named:
                missing.append(rel)
    assert not missing, f"docs/architecture.md's map does not name: {missing}"
