"""How a batch runs: the FMUs, the output file, the cluster; checked once, before any run."""

from __future__ import annotations

import importlib.util
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import ConfigurationError

__all__ = ["OUT_SUFFIXES", "BatchOptions", "read_toml", "require_extra", "worker_count"]

OUT_SUFFIXES = (".csv", ".parquet")
"""Output files a batch writes: the CSV journal itself, or Parquet written from it."""


def _missing_extra(modules: tuple[str, ...], extra: str) -> str | None:
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if not missing:
        return None
    return (
        f"this needs the {extra} extra (missing: {', '.join(missing)}): "
        f"pip install 'hmcvt-cosim[{extra}]'"
    )


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Return a TOML file's table; a missing, unreadable or malformed file names itself."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigurationError([f"cannot read the {what} {path}: {err.strerror}"]) from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigurationError([f"{path}: not valid TOML: {err}"]) from err


def require_extra(*modules: str, extra: str = "sweep") -> None:
    """Raise a clear error if an optional dependency of this project is not installed.

    Raises
    ------
    ConfigurationError
        Naming the missing modules and the extra that installs them.
    """
    problem = _missing_extra(modules, extra)
    if problem:
        raise ConfigurationError([problem])


def _workers_problem(workers: object) -> str | None:
    if workers is None or (
        isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1
    ):
        return None
    return f"workers must be an integer >= 1, got {workers!r}"


def worker_count(workers: int | None) -> int:
    """Return the worker processes of a local cluster: ``workers``, or one per CPU.

    Raises
    ------
    ConfigurationError
        If ``workers`` is not an integer >= 1.
    """
    problem = _workers_problem(workers)
    if problem:
        raise ConfigurationError([problem])
    if workers is not None:
        return workers
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


@dataclass(frozen=True)
class BatchOptions:
    """How the scenarios of a batch run, the same for sweeps and sensitivity analyses.

    What each run computes is the study's (:class:`cosim.study.settings.StudySettings`:
    stop time, step, algorithm, which every row names); these options say where the FMUs
    come from, where the rows go and on which cluster they run.

    Parameters
    ----------
    fmu_dir : path or None
        Folder with the three FMUs (:func:`cosim.study.locate.find_fmus`); they are shipped to
        every worker.
    out : path or None
        Result file, ``.csv`` or ``.parquet`` (:data:`OUT_SUFFIXES`; Parquet needs the
        ``parquet`` extra); each row is appended to the CSV (:attr:`journal_file`) when its
        run ends, so an interrupted batch keeps its finished rows; a ``.parquet`` is written
        from it at the end. None: the table is kept in memory only.
    resume : bool
        Skip the scenarios already in ``out`` (which must be the output of this study).
    overwrite : bool
        Start ``out`` again if it exists (else an existing ``out`` is refused unless
        ``resume``); wins over ``resume``.
    workers : int or None, >= 1
        Worker processes of a local cluster; None: one per CPU of this machine.
    scheduler : str or None
        Address of an existing Dask scheduler (``tcp://host:8786``) instead of a local
        cluster; its workers need this project installed (docs/sweep.md).
    progress : bool
        Show a progress bar (tqdm, on stderr) with runs done, failed and the time left.
    reuse : bool
        Each worker keeps its FMU instances loaded between runs
        (:class:`cosim.engine.pool.InstancePool`); False loads them for every run (the
        benchmark's reference).

    Raises
    ------
    ConfigurationError
        Naming every bad value and what is allowed.
    """

    fmu_dir: Path | None = None
    out: Path | None = None
    resume: bool = False
    overwrite: bool = False
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = False
    reuse: bool = True

    def __post_init__(self) -> None:
        for name in ("fmu_dir", "out"):
            if isinstance(getattr(self, name), str | os.PathLike):
                object.__setattr__(self, name, Path(getattr(self, name)))
        problems = self._problems()
        if problems:
            raise ConfigurationError(problems)

    def _problems(self) -> list[str]:
        """Return what is wrong with the options, in the order of the fields."""
        found = [
            f"{name} must be a path or None, got {getattr(self, name)!r}"
            for name in ("fmu_dir", "out")
            if not isinstance(getattr(self, name), Path | None)
        ]
        if isinstance(self.out, Path) and self.out.suffix not in OUT_SUFFIXES:
            found.append(
                f"the output file must end in {' or '.join(OUT_SUFFIXES)}, got {str(self.out)!r}"
            )
        elif isinstance(self.out, Path) and self.out.suffix == ".parquet":
            found += filter(None, [_missing_extra(("pyarrow",), "parquet")])
        found += self._not_bools("resume", "overwrite")
        if self.out is None and (self.resume or self.overwrite):
            found.append("resume and overwrite need an output file (out)")
        found += filter(None, [_workers_problem(self.workers)])
        scheduler = self.scheduler
        if scheduler is not None and not (isinstance(scheduler, str) and scheduler):
            found.append(
                "scheduler must be the address of a Dask scheduler (e.g. tcp://host:8786) "
                f"or None, got {scheduler!r}"
            )
        if self.workers is not None and scheduler is not None:
            found.append("give workers (a local cluster) or a scheduler, not both")
        return found + self._not_bools("progress", "reuse")

    def _not_bools(self, *names: str) -> list[str]:
        return [
            f"{name} must be True or False, got {getattr(self, name)!r}"
            for name in names
            if not isinstance(getattr(self, name), bool)
        ]

    @property
    def journal_file(self) -> Path | None:
        """The CSV the rows go to as their runs end; None without ``out``.

        ``x.csv`` is itself; ``x.parquet`` is ``x.csv`` (the Parquet file is written from
        it when the batch ends or stops).
        """
        return None if self.out is None else self.out.with_suffix(".csv")
