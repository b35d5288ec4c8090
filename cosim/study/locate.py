"""Finding the study's FMUs: a folder, the FMI version, the controller's period."""

from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description

from cosim.engine.fmu_check import check_fmus
from cosim.engine.system import STUDY_INSTANCES
from cosim.errors import ConfigurationError
from cosim.study.settings import CONTROLLER_PERIOD_PARAMETER
from fmus.models import version_folder

__all__ = [
    "find_fmus",
]


def find_fmus(fmu_dir: str | Path | None = None, fmi: int | None = None) -> dict[str, Path]:
    """Return the study's FMU files by model identifier.

    Parameters
    ----------
    fmu_dir : path or None
        Folder written by ``hmcvt build-fmus --out DIR``: ``HmcvtPlant.fmu``,
        ``FuzzyStartController.fmu`` and ``PedalSource.fmu`` of FMI 2.0 in it, of FMI 3.0
        in its ``fmi3/`` (:func:`fmus.models.version_folder`), or in it if its ``fmi3/``
        holds none (e.g. ``fmus/fmi3`` itself). None: that folder of ``fmus/`` in the
        working directory if it holds FMUs of version `fmi` only (then all three), else
        the user cache (:func:`fmus.cache.cached_fmus`), built once on first use.
    fmi : {2, 3} or None
        FMI version. None: FMI 2.0 when searching; any version (even mixed) in `fmu_dir`.

    Raises
    ------
    ConfigurationError
        Naming every missing file and how to build it, an FMU of another FMI version, or
        one that is not safe to load (:func:`cosim.engine.fmu_check.check_fmus`).
    """
    models = STUDY_INSTANCES.values()
    if fmu_dir is None:
        wanted = 2 if fmi is None else fmi
        local = [version_folder("fmus", wanted) / f"{m}.fmu" for m in models]
        present = [p for p in local if p.is_file()]
        if not present or {_fmi_version(p) for p in present} != {wanted}:
            # lazy: start-up time (fmus.cache imports the builders); the CLI's parser imports us
            from fmus.cache import cached_fmus

            return check_fmus(cached_fmus(fmi=wanted))
        fmu_dir = Path("fmus")
        fmi = wanted
    root = folder = Path(fmu_dir)
    if fmi is not None:
        nested = version_folder(root, fmi)
        if any((nested / f"{m}.fmu").is_file() for m in models) or not any(
            (root / f"{m}.fmu").is_file() for m in models
        ):
            folder = nested
    found = {m: folder / f"{m}.fmu" for m in models}
    missing = [str(p) for p in found.values() if not p.is_file()]
    option = "" if fmi in (None, 2) else f" --fmi {fmi}"
    if missing:
        raise ConfigurationError(
            [f"FMU not found: {p}" for p in missing]
            + [f"build them with `hmcvt build-fmus{option} --out {root}`"]
        )
    check_fmus(found)
    if fmi is not None:
        other = [
            f"{p} is not an FMI {fmi}.0 FMU (FMI {v}.0)"
            for p in found.values()
            if (v := _fmi_version(p)) != fmi
        ]
        if other:
            raise ConfigurationError(
                [*other, f"build FMI {fmi}.0 FMUs with `hmcvt build-fmus{option} --out DIR`"]
            )
    return found


def _fmi_version(fmu: Path) -> int | None:
    """Return the FMI major version of an FMU file (None if it is not readable as one)."""
    try:
        return int(read_model_description(str(fmu)).fmiVersion.split(".")[0])
    except Exception:  # not an FMU: reported by the master with the reason
        return None


def _controller_period_s(controller_fmu: Path) -> float:
    md = read_model_description(str(controller_fmu))
    for var in md.modelVariables:
        if var.name == CONTROLLER_PERIOD_PARAMETER:
            return float(var.start)
    raise ConfigurationError(
        [f"{controller_fmu} has no parameter {CONTROLLER_PERIOD_PARAMETER!r} (sample period)"]
    )
