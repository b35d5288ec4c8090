"""Vendoring: the project modules an FMU needs, under a package name unique to its sources.

An FMU carries its own copy of every project module its adapter and shell import
(transitively), under a top-level package ``hmcvt_fmu_<model>_<hash>`` whose imports are
rewritten to it, so two FMUs or two builds never share a module in ``sys.modules`` and a host
that has this project installed still runs the FMU's copy.
"""

import ast
import hashlib
import importlib.util
import sys
from pathlib import Path

from fmus.errors import FmuBuildError
from fmus.models import SHELLS, ModelSpec

__all__ = ["rewrite_imports", "vendor_name", "vendored_sources"]

_PROJECT = ("hmcvt_ports", "hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim")
_RUNTIME = frozenset(sys.stdlib_module_names) | {"numpy", "pythonfmu", "pythonfmu3"}


def _package_dir(package: str) -> Path:
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        raise FmuBuildError(f"package {package!r} not found; install the project first")
    return Path(next(iter(spec.submodule_search_locations)))


def _module_file(module: str) -> Path | None:
    top, *rest = module.split(".")
    base = _package_dir(top).joinpath(*rest)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _project_imports(module: str, path: Path) -> set[str]:
    """Return the project modules that `module` (at `path`) may import."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names if _is_module(f"{base}.{a.name}"))
    return {m for m in found if m.split(".")[0] in _PROJECT}


def _is_module(name: str) -> bool:
    return name.split(".")[0] in _PROJECT and _module_file(name) is not None


def vendored_sources(spec: ModelSpec, fmi: int) -> dict[str, bytes]:
    """Return the files to vendor (relative path -> content).

    These are the project modules reachable by imports from the adapter and from the
    shell of FMI version `fmi`, their packages' ``__init__.py`` and the libraries'
    non-Python data files.
    """
    todo, seen = [f"fmus.{spec.adapter}", f"fmus.{SHELLS[fmi][0]}"], {}
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        if module.split(".")[0] == "cosim":
            raise FmuBuildError(f"FMU code must not import {module!r}: cosim is host-side")
        path = _module_file(module)
        if path is None:
            raise FmuBuildError(f"module {module!r} not found (needed by {spec.name})")
        seen[module] = path
        parts = module.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        todo.extend(_project_imports(module, path))
    files = {}
    for module, path in seen.items():
        root = _package_dir(module.split(".")[0])
        files[f"{module.split('.')[0]}/{path.relative_to(root).as_posix()}"] = path.read_bytes()
    for top in {m.split(".")[0] for m in seen} - {"fmus"}:
        root = _package_dir(top)
        for path in sorted(root.rglob("*")):
            if path.is_file() and path.suffix not in (".py", ".pyc"):
                files[f"{top}/{path.relative_to(root).as_posix()}"] = path.read_bytes()
    return files


def vendor_name(spec: ModelSpec, files: dict[str, bytes], fmi: int = 2) -> str:
    """Return the unique top-level package name of a model's vendored code.

    The name carries a hash of the sources, so two FMUs (or two builds of
    one FMU from different sources) never share a module in `sys.modules`,
    and a host that has this project installed still runs the FMU's copy.
    An FMI 3.0 variant ends in ``_fmi3``: the FMI 2.0 and 3.0 variants of one
    model may run in one process (a mixed system) and must not share a module.
    """
    digest = hashlib.sha256()
    for path in sorted(files):
        digest.update(path.encode() + b"\0" + files[path] + b"\0")
    suffix = "" if fmi == 2 else f"_fmi{fmi}"
    return f"hmcvt_fmu_{spec.name.lower()}_{digest.hexdigest()[:10]}{suffix}"


def rewrite_imports(source: str, vendor: str, where: str) -> str:
    """Prefix imports of project packages with `vendor`; refuse other imports."""
    tree = ast.parse(source, filename=where)
    data = source.encode("utf-8")
    starts = [0]
    for line in data.splitlines(keepends=True):
        starts.append(starts[-1] + len(line))
    edits: list[tuple[int, int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module]
        else:
            continue
        tops = {n.split(".")[0] for n in names}
        foreign = tops - _RUNTIME - set(_PROJECT)
        if foreign or "cosim" in tops:
            raise FmuBuildError(
                f"{where}:{node.lineno} imports {sorted(foreign | (tops & {'cosim'}))}; FMU code "
                "may import only numpy, the standard library and the vendored packages"
            )
        if not tops & set(_PROJECT):
            continue
        if isinstance(node, ast.ImportFrom):
            new = ast.unparse(ast.ImportFrom(f"{vendor}.{node.module}", node.names, 0))
        else:
            parts = []
            for a in node.names:
                if a.name.split(".")[0] not in _PROJECT:
                    parts.append(ast.unparse(ast.Import([a])))
                elif a.asname or "." not in a.name:
                    alias = a.asname or a.name
                    parts.append(f"import {vendor}.{a.name} as {alias}")
                else:
                    top = a.name.split(".")[0]
                    parts.append(f"import {vendor}.{a.name}; from {vendor} import {top}")
            new = "; ".join(parts)
        begin = starts[node.lineno - 1] + node.col_offset
        end = starts[node.end_lineno - 1] + node.end_col_offset
        edits.append((begin, end, new))
    for begin, end, new in sorted(edits, reverse=True):
        data = data[:begin] + new.encode("utf-8") + data[end:]
    return data.decode("utf-8")
