"""The house rules of imports: each layer imports only layers below it, and no module circles.

The layers, bottom to top, are declared in :data:`LAYERS`; packages on one row are siblings that
never import each other. An import inside a function is allowed only for an optional extra or
for the CLI's start-up time, and carries a one-line reason (``# lazy: ...``) on its line or the
line above.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOPS = ("hmcvt_ports", "hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim")

#: bottom first; a row's packages are siblings that never import each other
LAYERS: tuple[tuple[str, ...], ...] = (
    ("hmcvt_ports",),
    ("hmcvt_plant", "fuzzy_ctrl"),
    ("fmus",),
    ("cosim.errors", "cosim.interrupt"),
    ("cosim.engine",),
    ("cosim.exchange",),
    ("cosim.study",),
    ("cosim.batch", "cosim.identify"),
    ("cosim.cli",),
    ("cosim.__main__",),
    ("cosim",),
)


def _modules() -> dict[str, Path]:
    found = {}
    for top in TOPS:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


MODULES = _modules()


def _layer(module: str) -> tuple[int, str]:
    """The layer row and the package of ``module`` (the longest declared prefix)."""
    best = None
    for row, packages in enumerate(LAYERS):
        for package in packages:
            if module == package or module.startswith(package + "."):
                if best is None or len(package) > len(best[1]):
                    best = (row, package)
    assert best is not None, f"{module} belongs to no layer of LAYERS"
    return best


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    is_package = MODULES[module].name == "__init__.py"
    base = base if is_package else base[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join([*base, node.module] if node.module else base)


def _imports(module: str) -> list[tuple[str, ast.stmt, bool]]:
    """(imported project module, node, inside a function) for each import of ``module``."""
    tree = ast.parse(MODULES[module].read_text())
    found = []

    def visit(node: ast.AST, local: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = local or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.Import):
                targets = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = _resolve(module, child)
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                    for a in child.names
                ]
            else:
                visit(child, inside)
                continue
            for target in targets:
                found.append((target, child, local))

    visit(tree, False)
    return found


def _project(target: str) -> str | None:
    """The project module ``target`` names (itself or its nearest enclosing module)."""
    while target and target not in MODULES:
        target = target.rpartition(".")[0]
    return target or None


def test_every_module_sits_in_a_layer():
    for module in MODULES:
        _layer(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_run_only_downward(module):
    row, package = _layer(module)
    for target, node, _ in _imports(module):
        target = _project(target)
        if target is None or target == module:
            continue
        target_row, target_package = _layer(target)
        if target_package == package or module == "cosim":
            continue
        assert target_row < row, (
            f"{module} (line {node.lineno}) imports {target}: {target_package} is not below "
            f"{package} in tests/test_layers.py LAYERS"
        )


def _graph() -> dict[str, set[str]]:
    graph = {}
    for module in MODULES:
        targets = {_project(t) for t, _, _ in _imports(module)}
        graph[module] = {t for t in targets if t and t != module and t in MODULES}
    return graph


def test_no_import_circle():
    graph = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if nxt.startswith(node + ".") and MODULES[node].name == "__init__.py":
                continue  # a package's __init__ re-exporting its own modules
            if state.get(nxt) == 1:
                cycle = [*stack[stack.index(nxt) :], nxt]
                pytest.fail("import circle: " + " -> ".join(cycle))
            if state.get(nxt) is None:
                walk(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            walk(module)


@pytest.mark.parametrize("module", sorted(MODULES))
def test_function_local_imports_say_why(module):
    lines = MODULES[module].read_text().splitlines()
    for _, node, local in _imports(module):
        if not local:
            continue
        here, above = lines[node.lineno - 1], lines[node.lineno - 2] if node.lineno > 1 else ""
        assert "# lazy:" in here or above.strip().startswith("# lazy:"), (
            f"{MODULES[module].relative_to(ROOT)}:{node.lineno}: an import inside a function "
            "needs a one-line reason ('# lazy: optional extra ...' or '# lazy: start-up time')"
        )
