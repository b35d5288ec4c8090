"""Build the FMUs: the vendored sources and entry module, pythonfmu or pythonfmu3, the extras.

Each FMU is staged (:mod:`fmus.entry`, :mod:`fmus.vendor`), built by the FMI version's
builder, given its reference files (:mod:`fmus.references`) and build record
(:mod:`fmus.keys`), its bytecode (:mod:`fmus.bytecode`) and the wrapper patch
(:mod:`fmus.wrapper_patch`), and renamed into place whole.
"""

import shutil
import sys
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path

from pythonfmu import FmuBuilder as Fmi2Builder
from pythonfmu3 import FmuBuilder as Fmi3Builder

from fmus.bytecode import add_bytecode
from fmus.docs import DOCS_DIR, update_docs
from fmus.entry import stage
from fmus.errors import FmuBuildError
from fmus.keys import BUILD_INFO_ARCNAME, build_info
from fmus.models import MODELS, check_fmi
from fmus.references import REFERENCE_ARCDIR, reference_files, write_reference
from fmus.wrapper_patch import patch_fmu
from hmcvt_ports.files import replace_atomically

__all__ = ["build_all", "build_fmu"]


def build_fmu(
    name: str, out_dir: str | Path = "fmus", *, fmi: int = 2, embed_reference: bool = True
) -> Path:
    """Build one FMU and return its path.

    FMI 2.0 with pythonfmu 0.7.0, FMI 3.0 with pythonfmu3 0.3.4, from the same adapter;
    the Linux wrapper binary is then patched (:func:`fmus.wrapper_patch.patch_fmu`) and
    the bytecode added (:func:`fmus.bytecode.add_bytecode`).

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
        record :data:`fmus.keys.BUILD_INFO_ARCNAME` (:func:`fmus.keys.build_key`).
    """
    fmi = check_fmi(fmi)
    if name not in MODELS:
        raise FmuBuildError(f"unknown FMU {name!r}; known: {sorted(MODELS)}")
    spec, out_dir = MODELS[name], Path(out_dir)
    reference = reference_files(name) if embed_reference else {}
    out_dir.mkdir(parents=True, exist_ok=True)
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    with tempfile.TemporaryDirectory(prefix="hmcvt_fmu_") as tmp:
        script, package = stage(spec, Path(tmp), fmi)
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
                archive.writestr(BUILD_INFO_ARCNAME, build_info(fmi))
        add_bytecode(fmu, Path(tmp) / "bytecode")
        patch_fmu(fmu)
        # complete in the temporary folder, then renamed into place: never a partial FMU
        target = out_dir / f"{name}.fmu"
        replace_atomically(target, lambda path: shutil.copyfile(fmu, path))
    return target


def _build_fmi2(script: Path, fmu: Path, package: Path) -> Path:
    return Path(
        Fmi2Builder.build_FMU(
            script,
            dest=fmu,
            project_files=[package],
            needsExecutionTool="false",
            canGetAndSetFMUstate="true",
            canSerializeFMUstate="true",
        )
    )


def _build_fmi3(script: Path, fmu: Path, package: Path) -> Path:
    # pythonfmu3 writes <modelIdentifier>.fmu into the folder `dest`; its defaults of
    # needsExecutionTool and canHandleVariableCommunicationStepSize are wrong, so every
    # option is given
    built = Fmi3Builder.build_FMU(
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
        passes :func:`fmus.models.version_folder`).
    names : iterable of str, optional
        Keys of `MODELS` (default: all three).
    update_reference : bool
        Rebuild ``fmus/reference/<name>/`` from a fresh FMI 2.0 build (both versions embed
        the same reference results) and rewrite the generated tables of the docs
        (:func:`fmus.docs.update_docs`; source tree only; review the diff). The closed-loop
        reference of the three (``fmus/reference/HmcvtStart/``) is the study's to write:
        ``hmcvt build-fmus --update-reference`` then calls
        :func:`cosim.study.reference.write_closed_loop_reference`.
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
        if not DOCS_DIR.is_dir():
            raise FmuBuildError(f"--update-reference needs the source tree; {DOCS_DIR} is missing")
        problems = update_docs(DOCS_DIR)
        if problems:
            raise FmuBuildError("; ".join(problems))
        for name in selected:  # all first: each FMU's build key covers the new references
            with tempfile.TemporaryDirectory(prefix="hmcvt_ref_") as tmp:
                write_reference(name, build_fmu(name, tmp, embed_reference=False))
    return {name: build_fmu(name, out_dir, fmi=fmi) for name in selected}
