"""The models this project builds as FMUs, the FMI versions, and their classes in process."""

import functools
import importlib
from dataclasses import dataclass
from pathlib import Path

from fmus.errors import FmuBuildError

__all__ = [
    "FMI_VERSIONS",
    "MODELS",
    "SHELLS",
    "ModelSpec",
    "adapter_class",
    "check_fmi",
    "version_folder",
]

FMI_VERSIONS = (2, 3)
"""The FMI versions the FMUs are built for: 2 (pythonfmu 0.7.0), 3 (pythonfmu3 0.3.4)."""

SHELLS = {2: ("_fmi2", "Fmi2Shell"), 3: ("_fmi3", "Fmi3Shell")}
"""The shell module of each FMI version, inside `fmus`, and its class."""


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


def check_fmi(fmi: object) -> int:
    """Return `fmi` if it is one of :data:`FMI_VERSIONS`; raise FmuBuildError otherwise."""
    if fmi not in FMI_VERSIONS or isinstance(fmi, bool):
        raise FmuBuildError(f"FMI version must be one of {FMI_VERSIONS}, got {fmi!r}")
    return int(fmi)


def version_folder(root: str | Path, fmi: int) -> Path:
    """Return where the FMUs of FMI version `fmi` go under `root`.

    FMI 2.0: `root` itself (``fmus/HmcvtPlant.fmu``); FMI 3.0: ``root/fmi3``
    (``fmus/fmi3/HmcvtPlant.fmu``). The two variants keep the file name of their
    modelIdentifier, in a folder per version as the Reference-FMUs ship theirs, so they
    never overwrite each other (``hmcvt build-fmus --out ROOT``, ``--fmu-dir ROOT``).
    """
    fmi = check_fmi(fmi)
    return Path(root) if fmi == 2 else Path(root) / f"fmi{fmi}"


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
    shell_module, shell = SHELLS[fmi]
    base = getattr(importlib.import_module(f"fmus.{shell_module}"), shell)
    return type(name, (base, model), {"__module__": model.__module__, "__doc__": model.__doc__})
