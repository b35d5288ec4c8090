"""Build the three self-contained FMUs and their reference results."""

import ast
import functools
import hashlib
import importlib
import importlib.util
import json
import py_compile
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.errors import FmuBuildError

__all__ = [
    "BUILD_INFO_ARCNAME",
    "FMI_VERSIONS",
    "MODELS",
    "REFERENCE_DIR",
    "REFERENCE_TIME_S",
    "ModelSpec",
    "adapter_class",
    "build_all",
    "build_digest",
    "build_fmu",
    "build_key",
    "check_fmi",
    "reference_inputs",
    "rewrite_imports",
    "vendor_name",
    "version_folder",
    "write_reference",
]

#: Reference results, one folder per model (STYLE.md section 7).
REFERENCE_DIR = Path(__file__).resolve().parent / "reference"

#: Where build_fmu stores the reference files inside the FMU.
REFERENCE_ARCDIR = "extra/org.fmi-standard.fmi-ls-ref"

BUILD_INFO_ARCNAME = "extra/hmcvt-cosim/build.json"
"""The FMU's build record: ``{"build_key": fmus.cache.source_key(fmi), "fmi_version": fmi}``."""

_PROJECT = ("hmcvt_ports", "hmcvt_plant", "fuzzy_ctrl", "fmus", "cosim")
_RUNTIME = frozenset(sys.stdlib_module_names) | {"numpy", "pythonfmu", "pythonfmu3"}

FMI_VERSIONS = (2, 3)
"""The FMI versions the FMUs are built for: 2 (pythonfmu 0.7.0), 3 (pythonfmu3 0.3.4)."""

#: The shell module of each FMI version, inside `fmus`, and its class.
_SHELLS = {2: ("_fmi2", "Fmi2Shell"), 3: ("_fmi3", "Fmi3Shell")}


@dataclass(frozen=True)
class ModelSpec:
    """What goes into one FMU.

    Parameters
    ----------
    name : str
        modelIdentifier, equal to the adapter class name.
    adapter : str
        Module name of the adapter inside `fmus` (e.g. ``"pedal_source"``); the FMU
        vendors every project module that this module imports, transitively.
    """

    name: str
    adapter: str


MODELS: dict[str, ModelSpec] = {
    "HmcvtPlant": ModelSpec("HmcvtPlant", "plant"),
    "FuzzyStartController": ModelSpec("FuzzyStartController", "controller"),
    "PedalSource": ModelSpec("PedalSource", "pedal_source"),
}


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


def version_folder(root: str | Path, fmi: int) -> Path:
    """Return where the FMUs of FMI version `fmi` go under `root`.

    FMI 2.0: `root` itself (``fmus/HmcvtPlant.fmu``); FMI 3.0: ``root/fmi3``
    (``fmus/fmi3/HmcvtPlant.fmu``). The two variants keep the file name of their
    modelIdentifier, in a folder per version as the Reference-FMUs ship theirs, so they
    never overwrite each other (``hmcvt build-fmus --out ROOT``, ``--fmu-dir ROOT``).
    """
    fmi = check_fmi(fmi)
    return Path(root) if fmi == 2 else Path(root) / f"fmi{fmi}"


def check_fmi(fmi: object) -> int:
    """Return `fmi` if it is one of :data:`FMI_VERSIONS`; raise FmuBuildError otherwise."""
    if fmi not in FMI_VERSIONS or isinstance(fmi, bool):
        raise FmuBuildError(f"FMI version must be one of {FMI_VERSIONS}, got {fmi!r}")
    return int(fmi)


def _sources(spec: ModelSpec, fmi: int) -> dict[str, bytes]:
    """Return the files to vendor (relative path -> content).

    These are the project modules reachable by imports from the adapter and from the
    shell of FMI version `fmi`, their packages' ``__init__.py`` and the libraries'
    non-Python data files.
    """
    todo, seen = [f"fmus.{spec.adapter}", f"fmus.{_SHELLS[fmi][0]}"], {}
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


# The entry modules named in resources/slavemodule.txt compose the FMU class from the FMI
# version's shell and the adapter (docs/architecture.md).
#
# FMI 2.0: pythonfmu 0.7.0's fmi2Instantiate (findClass in PySlaveInstance.cpp) imports the
# module (a normal import the first time, cached after), runs its code again with the
# module's dict as globals and a fresh dict as locals, takes from the module the class of
# those locals with the deepest Fmi2Slave ancestry, and then Py_DECREFs the module's dict,
# a borrowed reference: every instantiation steals one reference from the dict. A dict
# that only its module holds is freed at the first instantiation and the module's
# attributes vanish (`findClass ... has no attribute`, then a crash). When run by findClass
# (globals() is not locals()) the module therefore gives back exactly that one reference
# with Py_IncRef, so the dict's reference count stays equal to its real references
# (tests/fmus/test_reload.py).
_ENTRY_FMI2 = '''"""FMI 2.0 entry module of {name}, generated by fmus/build.py."""

if globals() is not locals():  # run by pythonfmu's findClass, which Py_DECREFs globals()
    import ctypes

    ctypes.PYFUNCTYPE(None, ctypes.py_object)(("Py_IncRef", ctypes.pythonapi))(globals())

from {vendor}.fmus.{shell_module} import {shell}  # noqa: E402
from {vendor}.fmus.{adapter} import {name} as Model  # noqa: E402

__all__ = ["{name}"]


class {name}({shell}, Model):
    """{name} as an FMI 2.0 co-simulation FMU."""
'''

# FMI 3.0: pythonfmu3 0.3.4 imports the module and takes the class named on the first line
# that matches `class X(... Fmi3Slave ...):` (its builder uses the same pattern); its
# findClass keeps its references right.
_ENTRY_FMI3 = '''"""FMI 3.0 entry module of {name}, generated by fmus/build.py."""

from pythonfmu3 import Fmi3Slave

from {vendor}.fmus.{shell_module} import {shell}
from {vendor}.fmus.{adapter} import {name} as Model

__all__ = ["{name}"]


class {name}({shell}, Model, Fmi3Slave):
    """{name} as an FMI 3.0 co-simulation FMU."""
'''

_ENTRIES = {2: _ENTRY_FMI2, 3: _ENTRY_FMI3}


def _stage(spec: ModelSpec, staging: Path, fmi: int) -> tuple[Path, Path]:
    """Write the vendored package and the entry script; return both paths."""
    files = _sources(spec, fmi)
    vendor = vendor_name(spec, files, fmi)
    for relative, content in files.items():
        target = staging / vendor / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.suffix == ".py":
            content = rewrite_imports(content.decode("utf-8"), vendor, relative).encode()
        target.write_bytes(content)
    (staging / vendor / "__init__.py").write_text(f'"""Vendored code of {spec.name}."""\n')
    script = staging / f"{vendor}_slave.py"
    shell_module, shell = _SHELLS[fmi]
    script.write_text(
        _ENTRIES[fmi].format(
            name=spec.name,
            vendor=vendor,
            adapter=spec.adapter,
            shell_module=shell_module,
            shell=shell,
        )
    )
    return script, staging / vendor


def build_fmu(
    name: str, out_dir: str | Path = "fmus", *, fmi: int = 2, embed_reference: bool = True
) -> Path:
    """Build one FMU and return its path.

    FMI 2.0 with pythonfmu 0.7.0, FMI 3.0 with pythonfmu3 0.3.4, from the same adapter;
    the Linux wrapper binary is then patched (:func:`fmus.wrapper_patch.patch_fmu`).

    Parameters
    ----------
    name : str
        A key of `MODELS`.
    out_dir : path
        Folder that receives ``<name>.fmu``.
    fmi : {2, 3}
        FMI version.
    embed_reference : bool
        Copy ``fmus/reference/<name>/`` into the FMU (it must be complete), and the build
        record :data:`BUILD_INFO_ARCNAME` (:func:`build_key`).
    """
    from fmus.wrapper_patch import patch_fmu

    fmi = check_fmi(fmi)
    if name not in MODELS:
        raise FmuBuildError(f"unknown FMU {name!r}; known: {sorted(MODELS)}")
    spec, out_dir = MODELS[name], Path(out_dir)
    reference = _reference_files(name) if embed_reference else {}
    out_dir.mkdir(parents=True, exist_ok=True)
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    with tempfile.TemporaryDirectory(prefix="hmcvt_fmu_") as tmp:
        script, package = _stage(spec, Path(tmp), fmi)
        (Path(tmp) / "built").mkdir()
        try:
            fmu = _BUILDERS[fmi](script, Path(tmp) / "built" / f"{name}.fmu", package)
        finally:
            sys.path[:] = saved_path
            for module in set(sys.modules) - saved_modules:
                if module.startswith("hmcvt_fmu_"):
                    del sys.modules[module]
        with zipfile.ZipFile(fmu, "a") as archive:
            for arcname, path in reference.items():
                archive.write(path, f"{REFERENCE_ARCDIR}/{arcname}")
            if embed_reference:  # the build key covers the reference files
                archive.writestr(BUILD_INFO_ARCNAME, _build_info(fmi))
        add_bytecode(fmu, Path(tmp) / "bytecode")
        patch_fmu(fmu)
        # complete in the temporary folder, then renamed into place: never a partial FMU
        from cosim.study.results import replace_atomically

        target = out_dir / f"{name}.fmu"
        replace_atomically(target, lambda path: shutil.copyfile(fmu, path))
    return target


def _build_info(fmi: int) -> str:
    from fmus.cache import source_key

    return json.dumps({"build_key": source_key(fmi), "fmi_version": fmi}, indent=1) + "\n"


def build_key(fmu: str | Path) -> str | None:
    """Return the build key an FMU of this project carries (:data:`BUILD_INFO_ARCNAME`).

    None for an FMU without one (not built by :func:`build_fmu`, or by an older version)
    or one that cannot be read.
    """
    try:
        with zipfile.ZipFile(fmu) as archive:
            key = json.loads(archive.read(BUILD_INFO_ARCNAME)).get("build_key")
    except (OSError, KeyError, ValueError, AttributeError, zipfile.BadZipFile):
        return None
    return key if isinstance(key, str) else None


def add_bytecode(fmu: Path, work: Path) -> None:
    """Add to ``fmu`` the bytecode of its modules, for the Python that builds it.

    A host extracts an FMU into a new folder for each process, so Python would compile the
    FMU's modules at every load (about 0.05 s of a whole-process run per FMU here). Each
    ``resources/**/X.py`` gets ``__pycache__/X.<cache tag>.pyc``, checked against the hash of
    its source (PEP 552): Python uses it only while it matches the source; a Python of another
    version ignores it and compiles as before.

    Parameters
    ----------
    fmu : Path
        The FMU archive, changed in place.
    work : Path
        A folder for the compiled files (created).
    """
    tag = sys.implementation.cache_tag
    if tag is None:  # an implementation without bytecode files
        return
    with zipfile.ZipFile(fmu) as archive:
        sources = [
            n for n in archive.namelist() if n.startswith("resources/") and n.endswith(".py")
        ]
        archive.extractall(work, sources)
    with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        for name in sources:
            folder, _, file = name.rpartition("/")
            compiled = work / f"{name}c"
            py_compile.compile(
                str(work / name),
                cfile=str(compiled),
                dfile=name,
                doraise=True,
                invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH,
            )
            archive.write(compiled, f"{folder}/__pycache__/{file[:-3]}.{tag}.pyc")


def _build_fmi2(script: Path, fmu: Path, package: Path) -> Path:
    from pythonfmu import FmuBuilder

    return Path(
        FmuBuilder.build_FMU(
            script,
            dest=fmu,
            project_files=[package],
            needsExecutionTool="false",
            canGetAndSetFMUstate="true",
            canSerializeFMUstate="true",
        )
    )


def _build_fmi3(script: Path, fmu: Path, package: Path) -> Path:
    from pythonfmu3 import FmuBuilder

    # pythonfmu3 writes <modelIdentifier>.fmu into the folder `dest`; its defaults of
    # needsExecutionTool and canHandleVariableCommunicationStepSize are wrong, so every
    # option is given
    built = FmuBuilder.build_FMU(
        script,
        dest=fmu.parent,
        project_files=[package],
        needsExecutionTool="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canGetAndSetFMUState="true",
        canSerializeFMUState="true",
        canHandleVariableCommunicationStepSize="true",
    )
    return Path(built)


_BUILDERS = {2: _build_fmi2, 3: _build_fmi3}


def build_all(
    out_dir: str | Path = "fmus",
    *,
    names: Iterable[str] | None = None,
    update_reference: bool = False,
    fmi: int = 2,
) -> dict[str, Path]:
    """Build the FMUs; optionally regenerate their reference results and doc tables first.

    Parameters
    ----------
    out_dir : path
        Folder that receives the ``.fmu`` files, for either version (``hmcvt build-fmus``
        passes :func:`version_folder`).
    names : iterable of str, optional
        Keys of `MODELS` (default: all three).
    update_reference : bool
        Rebuild ``fmus/reference/<name>/`` from a fresh FMI 2.0 build (both versions embed
        the same reference results), with all three FMUs also the closed-loop reference
        ``fmus/reference/HmcvtStart/HmcvtStart_out.csv``, and rewrite the generated tables of
        docs/fmus.md and docs/conventions.md (source tree only; review the diff).
    fmi : {2, 3}
        FMI version of the FMUs.

    Returns
    -------
    dict
        modelIdentifier -> path of the FMU.
    """
    fmi = check_fmi(fmi)
    selected = list(MODELS) if names is None else list(names)
    if update_reference:
        from fmus.docs import DOCS_DIR, update_docs

        if not DOCS_DIR.is_dir():
            raise FmuBuildError(f"--update-reference needs the source tree; {DOCS_DIR} is missing")
        problems = update_docs(DOCS_DIR)
        if problems:
            raise FmuBuildError("; ".join(problems))
        for name in selected:  # all first: each FMU's build key covers the new references
            with tempfile.TemporaryDirectory(prefix="hmcvt_ref_") as tmp:
                write_reference(name, build_fmu(name, tmp, embed_reference=False))
    built = {name: build_fmu(name, out_dir, fmi=fmi) for name in selected}
    if update_reference and set(built) == set(MODELS):
        from cosim.study.reference import write_closed_loop_reference

        write_closed_loop_reference(built, REFERENCE_DIR / "HmcvtStart")
    return built


def build_digest(fmi: int = 2) -> str:
    """Return a hash of everything the builds of FMI version `fmi` put into the FMUs.

    It covers every vendored source file (through the models' vendor names), the
    reference files and the wrapper patch, so any change of them changes it.
    """
    from fmus import wrapper_patch

    fmi = check_fmi(fmi)
    digest = hashlib.sha256(Path(wrapper_patch.__file__).read_bytes())
    for name, spec in MODELS.items():
        digest.update(vendor_name(spec, _sources(spec, fmi), fmi).encode() + b"\0")
        for arcname, path in sorted(_reference_files(name).items()):
            digest.update(arcname.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _reference_files(name: str) -> dict[str, Path]:
    """Return the reference files of a model as archive name -> path."""
    folder = REFERENCE_DIR / name
    files = {"readme.md": folder / "readme.md", f"{name}_out.csv": folder / f"{name}_out.csv"}
    if reference_inputs(name) is not None:
        files[f"{name}_in.csv"] = folder / f"{name}_in.csv"
    files["fmi-ls-manifest.xml"] = folder / "fmi-ls-ref.xml"
    missing = [str(p) for p in files.values() if not p.is_file()]
    if missing:
        raise FmuBuildError(
            f"reference files missing: {missing}; run `hmcvt build-fmus --update-reference`"
        )
    return files


#: Sample times of the reference inputs [s] (the default experiments run 10 s).
REFERENCE_TIME_S = np.round(np.arange(0.0, 10.0 + 1e-9, 0.05), 10)


@functools.cache
def adapter_class(name: str, fmi: int = 2) -> type:
    """Return the FMU class of a model for FMI version `fmi`, composed as in its FMU.

    It is the shell of that version over the adapter (its ports, parameters, default
    experiment), for use in process: checks, modelDescriptions, docs.
    """
    fmi = check_fmi(fmi)
    if name not in MODELS:
        raise FmuBuildError(f"unknown FMU {name!r}; known: {sorted(MODELS)}")
    model = getattr(importlib.import_module(f"fmus.{MODELS[name].adapter}"), name)
    shell_module, shell = _SHELLS[fmi]
    base = getattr(importlib.import_module(f"fmus.{shell_module}"), shell)
    return type(name, (base, model), {"__module__": model.__module__, "__doc__": model.__doc__})


def reference_inputs(name: str) -> np.ndarray | None:
    """Return the input signals of a model's reference run (None: no inputs).

    Each input port's ``reference`` breakpoints, interpolated linearly at
    :data:`REFERENCE_TIME_S`; a structured array, ``time`` first.
    """
    inputs = adapter_class(name).ports.inputs
    if not inputs:
        return None
    t = REFERENCE_TIME_S
    table = np.zeros(len(t), dtype=[("time", float)] + [(p.name, float) for p in inputs])
    table["time"] = t
    for port in inputs:
        if not port.reference:
            raise FmuBuildError(f"{name}: input {port.name!r} declares no reference signal")
        times, values = zip(*port.reference, strict=True)
        table[port.name] = np.interp(t, times, values)
    return table


def write_reference(name: str, fmu: str | Path) -> Path:
    """Simulate `fmu` (default experiment) and rewrite its reference files.

    ``readme.md`` is written by hand and kept; the CSV files and
    ``fmi-ls-ref.xml`` are regenerated. Returns the reference folder.
    """
    from fmpy import read_model_description, simulate_fmu
    from fmpy.util import write_csv

    folder = REFERENCE_DIR / name
    if not (folder / "readme.md").is_file():
        raise FmuBuildError(f"{folder / 'readme.md'} is missing; write it before the CSV files")
    inputs = reference_inputs(name)
    outputs = [
        v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"
    ]
    related = []
    if inputs is not None:
        write_csv(folder / f"{name}_in.csv", inputs)
        related.append((f"{name}_in.csv", "input", "Input of the default experiment"))
    result = simulate_fmu(str(fmu), input=inputs, output=outputs)
    # Booleans as 0/1: fmpy.util.read_csv reads numbers only
    write_csv(folder / f"{name}_out.csv", result.astype([(n, float) for n in result.dtype.names]))
    related.append((f"{name}_out.csv", "result", "Output of the default experiment"))
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiReferences",
        '    xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"',
        '    xmlns:fmi-ls="http://fmi-standard.org/fmi-ls-manifest"',
        '    fmi-ls:fmi-ls-name="org.fmi-standard.fmi-ls-ref"',
        '    fmi-ls:fmi-ls-version="1.0.0-alpha.1">',
        *(
            f'    <Related type="text/csv" source="{src}" role="{role}" description="{text}"/>'
            for src, role, text in related
        ),
        "</fmiReferences>",
    ]
    (folder / "fmi-ls-ref.xml").write_text("\n".join(lines) + "\n")
    return folder
