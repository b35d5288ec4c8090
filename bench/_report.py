"""What a benchmark module gets (Context) and returns (Section); Markdown helpers."""

import importlib.util
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

from cosim.study import provenance

__all__ = [
    "LOAD",
    "MEASURED_ON",
    "ROOT",
    "Aim",
    "Context",
    "Section",
    "cpu_model",
    "repository_module",
    "table",
]

ROOT = Path(__file__).resolve().parents[1]
"""The repository (bench/ is one level down)."""


@dataclass(frozen=True)
class Context:
    """Where a benchmark runs.

    Parameters
    ----------
    fmu_dir : Path
        Folder holding the three FMI 2.0 FMUs (``hmcvt build-fmus --out DIR``).
    work_dir : Path
        An empty scratch folder of this benchmark, removed after the run.
    rounds : int, >= 1
        Rounds of interleaved timing (each benchmark may scale it to its cost).
    """

    fmu_dir: Path
    work_dir: Path
    rounds: int = 5

    @staticmethod
    def tool(name: str) -> Path:
        """Return a console script of this Python environment (``hmcvt``, ``fmpy``)."""
        return Path(sys.executable).parent / name


@dataclass(frozen=True)
class Aim:
    """A target of the project (issue 12) and whether this run met it.

    Parameters
    ----------
    text : str
        The aim, e.g. ``"ours / libcosim <= 0.4 (at least 2.5x libcosim)"``.
    measured : str
        The measured figure, formatted.
    met : bool
    """

    text: str
    measured: str
    met: bool


@dataclass(frozen=True)
class Section:
    """One benchmark's part of BENCHMARKS.md.

    Parameters
    ----------
    title : str
        The section heading (the module's ``TITLE``).
    body : str
        Markdown below the heading.
    figures : dict of str to float
        Key figures by name (the ratios), for the summary and for the caller.
    aims : tuple of Aim
    machine : str
        Where and when it was measured, e.g. ``"AMD EPYC, 2 cores, 2026-12-19"``; the
        runner sets it (:func:`cpu_model`).
    load : str
        The machine's 1-minute load average before and after, e.g. ``"0.2 before, 2.1
        after"``; the runner sets it.
    """

    title: str
    body: str
    figures: dict[str, float] = field(default_factory=dict)
    aims: tuple[Aim, ...] = ()
    machine: str = ""
    load: str = ""

    def markdown(self) -> str:
        """Return the section as Markdown: ``## title``, the machine line, the body."""
        load = f"{LOAD}{self.load}" if self.load else ""
        return f"## {self.title}\n\n{MEASURED_ON}{self.machine}{load}.\n\n{self.body.strip()}\n"


MEASURED_ON = "Measured on: "
"""How the line naming a section's machine starts."""
LOAD = "; load average (1 min) "
"""What precedes the load in that line."""


def cpu_model() -> str:
    """Return the CPU's model name and the number of cores, e.g. ``"AMD EPYC, 2 cores"``."""
    return f"{provenance.cpu_model()}, {os.cpu_count()} cores"


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """Return a Markdown table (cells as given, converted with str)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def repository_module(relative_path: str) -> ModuleType:
    """Import a module of the repository by its path, e.g. ``tests/cosim/library_loop.py``.

    The test helpers that bench/ reuses (the library loop, the fuzzy and solve_ivp
    references) live beside the tests, outside the installed packages; their own
    folder is put on ``sys.path`` so that their imports of neighbours work.
    """
    path = ROOT / relative_path
    folder = str(path.parent)
    if folder not in sys.path:
        sys.path.append(folder)
    name = f"bench_uses_{path.stem}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
