"""The reference results beside each FMU (fmus/reference/<Model>/): inputs, outputs, manifest.

STYLE.md section 7: ``readme.md`` (written by hand), ``<Model>_in.csv`` and
``<Model>_out.csv`` of the default experiment and the ``fmi-ls-ref.xml`` manifest; the build
embeds them under :data:`REFERENCE_ARCDIR`.
"""

from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.util import write_csv

from fmus.errors import FmuBuildError
from fmus.models import adapter_class

__all__ = [
    "REFERENCE_ARCDIR",
    "REFERENCE_DIR",
    "REFERENCE_TIME_S",
    "reference_files",
    "reference_inputs",
    "write_reference",
]

#: Reference results, one folder per model (STYLE.md section 7).
REFERENCE_DIR = Path(__file__).resolve().parent / "reference"

#: Where the build stores the reference files inside the FMU.
REFERENCE_ARCDIR = "extra/org.fmi-standard.fmi-ls-ref"

#: Sample times of the reference inputs [s] (the default experiments run 10 s).
REFERENCE_TIME_S = np.round(np.arange(0.0, 10.0 + 1e-9, 0.05), 10)


def reference_files(name: str) -> dict[str, Path]:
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
