"""Run every benchmark of bench/ and rewrite BENCHMARKS.md.

Usage::

    python bench/run_all.py [--fmu-dir DIR] [--rounds N] [--only NAME ...]

``python3 tasks.py bench`` builds the FMUs into a temporary folder and runs this. Without
``--fmu-dir`` the FMUs come from :func:`cosim.study.find_fmus` (``./fmus``, else the user
cache). With ``--only`` the named benchmarks run and their sections are printed;
BENCHMARKS.md is rewritten only by a run of all of them.

A benchmark is a module ``bench/<name>.py`` listed in :data:`BENCHMARKS` that defines
``TITLE`` (its heading in BENCHMARKS.md) and ``run(ctx: _report.Context) -> _report.Section``
(its Markdown, its key figures and its aims). Every figure is a ratio of contenders timed
side by side in this one run (:func:`_timing.interleave`).
"""

import argparse
import compileall
import datetime
import importlib
import os
import platform
import shutil
import sys
import tempfile
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import ModuleType

from _report import ROOT, Context, Section, table
from _timing import BenchError

from cosim.provenance import cpu_model

__all__ = ["BENCHMARKS", "DISTRIBUTIONS", "SUMMARY_HEADINGS", "main", "modules", "render"]

BENCHMARKS = (
    "bench_peers",
    "bench_study",
    "bench_master",
    "bench_sweep",
    "bench_accuracy",
    "bench_plant",
    "bench_fuzzy",
)
"""The benchmark modules in the order of BENCHMARKS.md; add a new one with one line."""

DISTRIBUTIONS = (
    "numpy",
    "scipy",
    "fmpy",
    "pythonfmu",
    "libcosimpy",
    "fmu-manipulation-toolbox",
    "scikit-fuzzy",
    "pyfuzzylite",
)
"""Packages whose versions the header of BENCHMARKS.md names."""

SUMMARY_HEADINGS = ("Aims (issue 12)", "Key figures")
"""The headings of BENCHMARKS.md before the benchmarks' sections."""

OUT = ROOT / "BENCHMARKS.md"


def modules(names: tuple[str, ...] = BENCHMARKS) -> list[ModuleType]:
    """Import the benchmark modules (cheap: their heavy imports are inside ``run``)."""
    return [importlib.import_module(name) for name in names]


def _version(name: str) -> str:
    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"


def machine() -> str:
    """Return the Markdown lines naming the machine, the versions and the date."""
    versions = ", ".join(f"{name} {_version(name)}" for name in DISTRIBUTIONS)
    return (
        f"- machine: {cpu_model()}, {os.cpu_count()} cores, {platform.platform()}\n"
        f"- Python {platform.python_version()}; {versions}\n"
        f"- date: {datetime.date.today().isoformat()}"
    )


def load_average() -> str:
    """Return the 1-minute load average as text (empty where the OS has none)."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except (AttributeError, OSError):
        return "n/a"


def render(sections: list[Section], header: str, took_s: float, load: str = "") -> str:
    """Return BENCHMARKS.md: header, summary of aims and key figures, sections.

    Parameters
    ----------
    sections : list of Section
    header : str
        Markdown lines naming the machine (:func:`machine`).
    took_s : float
        Wall time of the whole run [s].
    load : str
        The machine's load before and after the run (:func:`load_average`).
    """
    aims = [
        [a.text, a.measured, "met" if a.met else "**missed**"] for s in sections for a in s.aims
    ]
    figures = [
        [s.title.split(" (")[0], k, f"{v:.3g}"] for s in sections for k, v in s.figures.items()
    ]
    return f"""# Benchmarks

Written by `python3 tasks.py bench` (`bench/run_all.py`); do not edit by hand. Every figure
is a ratio of contenders measured side by side in this one run: they take turns round by
round (each round starting with the next contender), so the noise of this shared machine
hits all of them alike; each section says whether it reports medians or best-of-N, and
where given, the spread (slowest / fastest round - 1) shows how much the rounds varied. Read
the ratios, not the last digit. The project's packages are byte-compiled first, as an
installation would be (`compile_project`). A benchmark is a module `bench/<name>.py` with
`TITLE` and `run(ctx) -> Section`, listed in `BENCHMARKS` of `bench/run_all.py`; pytest never
collects `bench/`, and a test checks that the sections below are those of that registry.

{header}
- whole run: {took_s:.0f} s; {load}

## {SUMMARY_HEADINGS[0]}

{table(["aim", "measured", "this run"], aims)}

## {SUMMARY_HEADINGS[1]}

{table(["benchmark", "figure", "value"], figures)}

""" + "\n".join(s.markdown() for s in sections)


PACKAGES = ("cosim", "fmus", "fuzzy_ctrl", "hmcvt_plant", "hmcvt_ports")
"""The project's packages (compiled by :func:`compile_project`)."""


def compile_project() -> None:
    """Write the bytecode of the project's packages, as pip does when it installs them.

    The peers import fmpy, numpy and libcosimpy from site-packages, compiled at install;
    an editable checkout on a machine that sets ``PYTHONDONTWRITEBYTECODE`` (this one
    does) would otherwise compile ours in every whole-process run (about 0.06 s).
    """
    for package in PACKAGES:
        if not compileall.compile_dir(ROOT / package, quiet=1):
            raise SystemExit(f"run_all.py: error: cannot compile {package}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, default=None, help="folder of the three FMUs")
    parser.add_argument("--rounds", type=int, default=5, help="timing rounds (default 5)")
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, default=None, metavar="NAME")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    from cosim.study import find_fmus

    compile_project()
    fmus = find_fmus(args.fmu_dir, 2)
    fmu_dir = Path(next(iter(fmus.values()))).parent.resolve()
    header = machine()
    print(header, flush=True)
    load_before = load_average()
    began = time.perf_counter()
    sections = []
    for module in modules(tuple(args.only or BENCHMARKS)):
        work = Path(tempfile.mkdtemp(prefix=f"hmcvt_{module.__name__}_"))
        try:
            t0 = time.perf_counter()
            section = module.run(Context(fmu_dir, work, args.rounds))
            print(f"{module.__name__}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        except BenchError as err:  # a contender failed or computed something else
            print(f"run_all.py: error: {module.__name__}: {err}", file=sys.stderr)
            return 1
        finally:
            shutil.rmtree(work, ignore_errors=True)
        if section.title != module.TITLE:
            raise SystemExit(f"{module.__name__}: section title {section.title!r} is not TITLE")
        sections.append(section)
        print(section.markdown(), flush=True)
    took = time.perf_counter() - began
    load = f"load average (1 min, {os.cpu_count()} cores) {load_before} before, "
    load += f"{load_average()} after"
    if args.only is None:
        OUT.write_text(render(sections, header, took, load), encoding="utf-8")
        print(f"wrote {OUT.relative_to(ROOT)} ({took:.0f} s)")
    for aim in (a for s in sections for a in s.aims):
        print(f"aim {'met' if aim.met else 'MISSED'}: {aim.text}: {aim.measured}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
