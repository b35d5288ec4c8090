"""The files a run writes into its results folder: atomic, with units, replacing the last run's.

A run's files are written into a staging folder beside them and renamed into place as a set
once all exist, so a reader never sees a half-written file nor a mix of two runs, also after
Ctrl-C. The folder's ``manifest.json`` lists what the last run wrote; the next run replaces
exactly those files (nothing else). Each CSV (FMPy's convention, see
:func:`cosim.engine.recorder.write_csv`) gets a sidecar ``<stem>.units.json`` naming every
column's unit, display unit (with its factor) and meaning, from the FMUs' modelDescriptions.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import weakref
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description

from cosim.engine.recorder import write_csv
from cosim.errors import ConfigurationError
from cosim.interrupt import held

__all__ = [
    "MANIFEST",
    "ResultsFolder",
    "column_units",
]

MANIFEST = "manifest.json"
"""The list of files the last run wrote into a results folder."""


def column_units(fmus: Mapping[str, Path], names: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Return unit, display unit and meaning of recorded columns, from the modelDescriptions.

    Parameters
    ----------
    fmus : mapping of str to Path
        Instance name -> FMU file.
    names : sequence of str
        Columns ``instance.variable`` (``time`` is added first).

    Returns
    -------
    dict
        Column -> ``{"unit", "display_unit", "display_factor", "description"}``; the
        value in the display unit is ``display_factor * value`` (the unit is SI).
    """
    info: dict[str, dict[str, Any]] = {
        "time": {"unit": "s", "display_unit": "", "display_factor": 1.0, "description": "time"}
    }
    models = {}
    for name in names:
        instance, _, variable = name.partition(".")
        if instance not in models:
            md = read_model_description(str(fmus[instance]))
            factors = {
                (u.name, d.name): float(d.factor)
                for u in md.unitDefinitions
                for d in u.displayUnits
            }
            models[instance] = ({v.name: v for v in md.modelVariables}, factors)
        variables, factors = models[instance]
        v = variables[variable]
        unit = v.unit or ("" if v.type == "Boolean" else "1")
        display = v.displayUnit or ""
        info[name] = {
            "unit": unit,
            "display_unit": display,
            "display_factor": factors.get((unit, display), 1.0),
            "description": v.description or "",
        }
    return info


class ResultsFolder:
    """A results folder for one run: its files staged beside, then replacing the last run's.

    Each file is written into a hidden staging folder inside the results folder. Once the
    run has written all of them, :meth:`commit` removes the files the previous run listed in
    the folder's manifest, renames the new ones into place and writes the manifest, with
    Ctrl-C held meanwhile (:func:`cosim.interrupt.held`): the folder holds all of the
    previous run's files or all of this one's, never a mix. Files of other commands in the
    folder are never touched. A run that ends without a commit (an error, Ctrl-C) leaves the
    folder as it was; its staging folder is removed when the object is collected, or at exit.

    Parameters
    ----------
    path : path
        The folder; created with its parents.

    Raises
    ------
    ConfigurationError
        If ``path`` exists and is not a folder.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise ConfigurationError([f"results folder {self.path} exists and is not a folder"])
        self.path.mkdir(parents=True, exist_ok=True)
        self.files: list[str] = []
        self._staging: Path | None = None
        self._discard: Callable[[], None] = lambda: None

    def _stage(self) -> Path:
        """Return the staging folder, made on first use."""
        if self._staging is None:
            try:
                self._staging = Path(tempfile.mkdtemp(prefix=".hmcvt-run-", dir=self.path))
            except OSError as err:  # name the folder asked for, not the temporary one
                raise OSError(err.errno, err.strerror, str(self.path)) from err
            self._discard = weakref.finalize(self, shutil.rmtree, self._staging, True)
        return self._staging

    def _write(self, name: str, write: Callable[[Path], None]) -> Path:
        """Write ``name`` into the staging folder; return where :meth:`commit` puts it."""
        if Path(name).name != name or name == MANIFEST:
            raise ConfigurationError([f"results file name must be a plain file name, got {name!r}"])
        if name in self.files:
            raise ConfigurationError([f"results file {name} written twice in one run"])
        write(self._stage() / name)
        self.files.append(name)
        return self.path / name

    def _previous(self) -> list[str]:
        """Return the files the manifest lists (only plain names: files in this folder)."""
        try:
            listed = json.loads((self.path / MANIFEST).read_text(encoding="utf-8"))["files"]
        except (OSError, ValueError, KeyError, TypeError):
            listed = []
        if not isinstance(listed, list):
            return []
        return [n for n in listed if isinstance(n, str) and Path(n).name == n]

    def commit(self) -> list[Path]:
        """Replace the previous run's files by this run's, as one set; return them."""
        staging = self._stage()
        text = json.dumps({"files": self.files}, indent=1) + "\n"
        (staging / MANIFEST).write_text(text, encoding="utf-8")
        with held():
            for name in self._previous():
                if name not in self.files:
                    (self.path / name).unlink(missing_ok=True)
            for name in [*self.files, MANIFEST]:
                os.replace(staging / name, self.path / name)
        self._discard()
        return [self.path / name for name in self.files]

    def write_csv(
        self, name: str, recording: np.ndarray, units: Mapping[str, Mapping[str, Any]]
    ) -> Path:
        """Write a recording as ``name`` (FMPy CSV) and its units as ``<stem>.units.json``."""
        path = self._write(name, lambda p: write_csv(p, recording))
        columns = {n: dict(units[n]) for n in recording.dtype.names}
        self.write_json(f"{Path(name).stem}.units.json", columns)
        return path

    def write_json(self, name: str, value: Any) -> Path:
        """Write ``value`` as indented JSON."""
        text = json.dumps(value, indent=2) + "\n"
        return self._write(name, lambda p: p.write_text(text, encoding="utf-8"))

    def write_text(self, name: str, text: str) -> Path:
        """Write ``text`` (UTF-8), e.g. a table's CSV."""
        return self._write(name, lambda p: p.write_text(text, encoding="utf-8"))

    def save_figure(self, name: str, figure: Any, *, dpi: int = 120) -> Path:
        """Save a matplotlib figure as PNG."""
        return self._write(name, lambda p: figure.savefig(p, dpi=dpi, format="png"))
