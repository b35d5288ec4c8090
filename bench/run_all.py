"""Run every benchmark of bench/ and rewrite BENCHMARKS.md.

Usage::

    python bench/run_all.py [--fmu-dir DIR] [--rounds N] [--only NAME ...]

``python3 tasks.py bench`` builds the FMUs into a temporary folder and runs this. Without
``--fmu-dir`` the FMUs come from :func:`cosim.study.locate.find_fmus` (``./fmus``, else the user
cache). A run of all benchmarks rewrites BENCHMARKS.md; with ``--only`` the named ones run
and replace their sections and their rows of the summary, and the header lists them.

A benchmark is a module ``bench/<name>.py`` listed in :data:`BENCHMARKS` that defines
``TITLE`` (its heading in BENCHMARKS.md) and ``run(ctx: _report.Context) -> _report.Section``
(its Markdown, its key figures and its aims). Every figure is a ratio of contenders timed
side by side in one run (:func:`_timing.interleave`); every section names the CPU (model
and cores) and the date of its run, and an aim is met or missed as measured in that run.
"""

import argparse
import compileall
import dataclasses
import datetime
import importlib
import os
import platform
import re
import shutil
import sys
import tempfile
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import ModuleType

from _report import LOAD, MEASURED_ON, ROOT, Aim, Context, Section, cpu_model, table
from _timing import BenchError

__all__ = [
    "BENCHMARKS",
    "DISTRIBUTIONS",
    "RERUN",
    "SUMMARY_HEADINGS",
    "main",
    "modules",
    "read",
    "render",
    "splice",
]

BENCHMARKS = (
    "bench_peers",
    "bench_study",
    "bench_coupling",
    "bench_master",
    "bench_sweep",
    "bench_tune",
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

RERUN = "- rerun alone since, on the machine each names (`--only`): "
"""How the header line listing the sections rerun after the full run starts."""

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
        f"- machine: {cpu_model()}, {platform.platform()}\n"
        f"- Python {platform.python_version()}; {versions}\n"
        f"- date: {datetime.date.today().isoformat()}"
    )


def measured_on() -> str:
    """Return what a section's machine line says: CPU model, cores, date."""
    return f"{cpu_model()}, {datetime.date.today().isoformat()}"


def load_average() -> str:
    """Return the 1-minute load average as text (empty where the OS has none)."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except (AttributeError, OSError):
        return "n/a"


def render(sections: list[Section], header: str) -> str:
    """Return BENCHMARKS.md: header, summary of aims and key figures, sections.

    Parameters
    ----------
    sections : list of Section
        Each with its ``machine``.
    header : str
        Markdown lines naming the machine of the run, versions, date, duration and load
        (:func:`machine`), and the sections rerun alone (:data:`RERUN`).
    """
    aims = [
        [_short(s.title), a.text, a.measured, "met" if a.met else "**missed**", s.machine]
        for s in sections
        for a in s.aims
    ]
    figures = [
        [_short(s.title), k, f"{v:.3g}", s.machine] for s in sections for k, v in s.figures.items()
    ]
    return f"""# Benchmarks

Written by `python3 tasks.py bench` (`bench/run_all.py`); do not edit by hand. Every figure
is a ratio of contenders measured side by side in one run, on the machine its section names
(CPU model, cores, date: a ratio measured on one CPU may differ on another). They take turns
round by round (each round starting with the next contender), so the noise of this shared
machine hits all of them alike; each section says whether it reports medians or best-of-N,
and where given, the spread (slowest / fastest round - 1) shows how much the rounds varied.
Read the ratios, not the last digit. An aim is met or missed as measured in that run. The
project's packages are byte-compiled first, as an installation would be
(`compile_project`). A benchmark is a module `bench/<name>.py` with `TITLE` and `run(ctx) ->
Section`, listed in `BENCHMARKS` of `bench/run_all.py`; pytest never collects `bench/`, and
a test checks that the sections below are those of that registry.

{header}

## {SUMMARY_HEADINGS[0]}

{table(["benchmark", "aim", "measured", "result", "measured on"], aims)}

## {SUMMARY_HEADINGS[1]}

{table(["benchmark", "figure", "value", "measured on"], figures)}

""" + "\n".join(s.markdown() for s in sections)


def _short(title: str) -> str:
    """Return a section's title without its module, as the summary names it."""
    return title.split(" (")[0]


def _rows(text: str, heading: str) -> list[list[str]]:
    """Return the cells of the body rows of the table under ``## heading``."""
    part = text.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in part.splitlines() if line.startswith("| ")]
    return [[cell.strip() for cell in line.strip("|").split(" | ")] for line in lines[1:]]


def read(text: str) -> tuple[str, list[Section]]:
    """Return the header and the sections of a BENCHMARKS.md that :func:`render` wrote.

    Raises
    ------
    SystemExit
        When a section does not name its machine (a file of an older format).
    """
    header = "\n".join(
        line
        for line in text.split(f"\n## {SUMMARY_HEADINGS[0]}\n")[0].splitlines()
        if line.startswith("- ")
    )
    aims, figures = {}, {}
    for name, aim, measured, result, _ in _rows(text, SUMMARY_HEADINGS[0]):
        aims.setdefault(name, []).append(Aim(aim, measured, result == "met"))
    for name, figure, value, _ in _rows(text, SUMMARY_HEADINGS[1]):
        figures.setdefault(name, {})[figure] = float(value)
    sections = []
    for part in re.split(r"^## ", text, flags=re.MULTILINE)[3:]:
        title, rest = part.split("\n\n", 1)
        line, body = rest.split("\n\n", 1)
        if not line.startswith(MEASURED_ON):
            raise SystemExit(f"run_all.py: error: {title!r} names no machine: run all benchmarks")
        short, (machine, _, load) = _short(title), line[len(MEASURED_ON) : -1].partition(LOAD)
        found = figures.get(short, {}), tuple(aims.get(short, ()))
        sections.append(Section(title, body.strip(), *found, machine, load))
    return header, sections


def splice(text: str, sections: list[Section]) -> str:
    """Return BENCHMARKS.md `text` with `sections` in place of their old ones.

    The sections keep the order of :data:`BENCHMARKS`, and the header's :data:`RERUN` line
    lists every section replaced since the full run.
    """
    header, old = read(text)
    new = {s.title: s for s in sections}
    merged = {s.title: s for s in old} | new
    order = [m.TITLE for m in modules()]
    lines = header.splitlines()
    again = {_short(t) for t in new}
    again.update(*(line[len(RERUN) :].split("; ") for line in lines if line.startswith(RERUN)))
    lines = [line for line in lines if not line.startswith(RERUN)]
    lines.append(RERUN + "; ".join(_short(t) for t in order if _short(t) in again))
    return render([merged[t] for t in order if t in merged], "\n".join(lines))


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
    from cosim.study.locate import find_fmus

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
            t0, before = time.perf_counter(), load_average()
            section = module.run(Context(fmu_dir, work, args.rounds))
            print(f"{module.__name__}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        except BenchError as err:  # a contender failed or computed something else
            print(f"run_all.py: error: {module.__name__}: {err}", file=sys.stderr)
            return 1
        finally:
            shutil.rmtree(work, ignore_errors=True)
        if section.title != module.TITLE:
            raise SystemExit(f"{module.__name__}: section title {section.title!r} is not TITLE")
        load = f"{before} before, {load_average()} after"
        section = dataclasses.replace(section, machine=measured_on(), load=load)
        sections.append(section)
        print(section.markdown(), flush=True)
    took = time.perf_counter() - began
    load = f"load average (1 min, {os.cpu_count()} cores) {load_before} before, "
    load += f"{load_average()} after"
    if args.only is None:
        text = render(sections, f"{header}\n- whole run: {took:.0f} s; {load}")
    else:
        text = splice(OUT.read_text(encoding="utf-8"), sections)
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)} ({took:.0f} s)")
    for aim in (a for s in sections for a in s.aims):
        print(f"aim {'met' if aim.met else 'MISSED'} on {cpu_model()}: {aim.text}: {aim.measured}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
