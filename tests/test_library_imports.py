"""The bottom layer's imports: no library imports its sibling.

hmcvt_ports imports only the standard library; hmcvt_plant and fuzzy_ctrl are siblings that
import only it, numpy and scipy (docs/architecture.md).
"""

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Package -> the project and third-party top-level modules it may import.
ALLOWED = {
    "hmcvt_ports": {"hmcvt_ports"},
    "hmcvt_plant": {"hmcvt_plant", "hmcvt_ports", "numpy", "scipy"},
    "fuzzy_ctrl": {"fuzzy_ctrl", "hmcvt_ports", "numpy", "scipy"},
}

#: Optional extras, each in the one module that draws with it.
EXTRAS = {("fuzzy_ctrl/plotting.py", "matplotlib"): "the plot extra (imported where it draws)"}


def _imports(path: Path) -> set[str]:
    """Return the top-level modules that `path` imports anywhere (also inside functions)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names)


@pytest.mark.parametrize("package", list(ALLOWED))
def test_bottom_layer_imports_only_what_it_may(package):
    wrong = []
    for path in sorted((ROOT / package).rglob("*.py")):
        where = path.relative_to(ROOT).as_posix()
        extra = {module for (file, module) in EXTRAS if file == where}
        wrong += [f"{where}: {m}" for m in sorted(_imports(path) - ALLOWED[package] - extra)]
    assert wrong == []
