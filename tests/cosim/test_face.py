"""The public Python face: ``from cosim import ...`` has what a script needs, loaded lazily."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

import cosim

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", cosim.__all__)
def test_every_name_of_the_face_resolves_to_its_module(name):
    value = getattr(cosim, name)
    assert value is not None
    module = cosim._HOME[name]
    home = sys.modules[module]
    assert getattr(home, cosim._RENAMED.get(name, name)) is value


def test_an_unknown_name_is_an_attribute_error_naming_it():
    with pytest.raises(AttributeError, match="'run_strat'"):
        cosim.run_strat  # noqa: B018


def test_importing_the_face_loads_nothing_heavy():
    code = "import sys, cosim; print(sorted({'numpy', 'fmpy', 'matplotlib'} & set(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert done.stdout.strip() == "[]", done.stderr


def _imported_project_modules(source: str) -> set[str]:
    tree = ast.parse(source)
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
    return {m for m in found if m.split(".")[0] == "cosim"}


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.py")), ids=lambda p: p.name)
def test_the_examples_use_only_the_face(path):
    assert _imported_project_modules(path.read_text(encoding="utf-8")) <= {"cosim"}


#: the map for contributors names the modules themselves
DOCS = [p for p in sorted((ROOT / "docs").glob("*.md")) if p.name != "architecture.md"]


@pytest.mark.parametrize("path", [*DOCS, ROOT / "README.md"], ids=lambda p: p.name)
def test_the_docs_python_snippets_use_only_the_face(path):
    blocks = re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)
    deeper = [line for b in blocks for line in b.splitlines() if re.search(r"\bcosim\.\w", line)]
    assert not [line for line in deeper if "import" in line], deeper
