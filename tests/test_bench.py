"""bench/: the runner's registry, its modules and the sections of BENCHMARKS.md agree.

No timing here: the benchmarks run with ``python3 tasks.py bench``.
"""

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"


@pytest.fixture(scope="module")
def runner():
    """``bench/run_all.py`` imported as the runner imports it (bench/ on sys.path)."""
    sys.path.insert(0, str(BENCH))
    try:
        import run_all

        yield run_all
    finally:
        sys.path.remove(str(BENCH))


def test_bench_every_module_is_registered_and_exposes_title_and_run(runner):
    files = sorted(p.stem for p in BENCH.glob("bench_*.py"))
    assert sorted(runner.BENCHMARKS) == files, "register each bench/bench_*.py in BENCHMARKS"
    modules = runner.modules()
    titles = [m.TITLE for m in modules]
    assert len(set(titles)) == len(titles)
    for module in modules:
        assert isinstance(module.TITLE, str) and module.TITLE
        assert callable(module.run)


def test_bench_markdown_has_the_sections_of_the_registry_in_order(runner):
    text = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8")
    headings = re.findall(r"^## (.+)$", text, flags=re.MULTILINE)
    expected = [*runner.SUMMARY_HEADINGS, *(m.TITLE for m in runner.modules())]
    assert headings == expected, "run `python3 tasks.py bench` to rewrite BENCHMARKS.md"


def _sections():
    from _report import Aim, Section

    return [
        Section(
            "A (`bench/a.py`)", "body a", {"x / y": 0.5}, (Aim("x < y", "0.50", True),), "P1", "L"
        ),
        Section("B (`bench/b.py`)", "body b", {}, (Aim("x < z", "1.20", False),), "P2"),
    ]


def test_bench_render_shows_every_aim_and_figure_with_its_machine(runner):
    text = runner.render(_sections(), "- machine: test")
    assert re.findall(r"^## (.+)$", text, flags=re.MULTILINE) == [
        *runner.SUMMARY_HEADINGS,
        "A (`bench/a.py`)",
        "B (`bench/b.py`)",
    ]
    assert (
        "| A | x < y | 0.50 | met | P1 |" in text
        and "| B | x < z | 1.20 | **missed** | P2 |" in text
    )
    assert "| A | x / y | 0.5 | P1 |" in text
    assert "## A (`bench/a.py`)\n\nMeasured on: P1; load average (1 min) L.\n\nbody a\n" in text
    assert runner.read(text) == ("- machine: test", _sections())


def test_bench_only_replaces_its_sections_and_summary_rows(runner, monkeypatch):
    import dataclasses
    from types import SimpleNamespace

    monkeypatch.setattr(runner, "modules", lambda: [SimpleNamespace(TITLE=t) for t in "AB"])
    old = [dataclasses.replace(s, title=s.title[0]) for s in _sections()]
    text = runner.render(old, "- machine: P1")
    again = dataclasses.replace(old[0], body="body a2", figures={"x / y": 0.7}, machine="P3")
    spliced = runner.splice(text, [again])
    assert (
        "| A | x / y | 0.7 | P3 |" in spliced
        and "| B | x < z | 1.20 | **missed** | P2 |" in spliced
    )
    assert (
        "## A\n\nMeasured on: P3; load average (1 min) L.\n\nbody a2\n\n## B\n\nMeasured on: P2."
        in spliced
    )
    rerun = spliced.split("\n\n## ")[0].splitlines()[-2:]
    assert rerun == ["- machine: P1", f"{runner.RERUN}A"]
    twice = runner.splice(spliced, [dataclasses.replace(old[1], machine="P4")])
    assert twice.split("\n\n## ")[0].splitlines()[-1] == f"{runner.RERUN}A; B"


def test_bench_markdown_names_the_machine_of_every_section(runner):
    _, sections = runner.read(_text("BENCHMARKS.md"))
    for section in sections:
        assert re.fullmatch(r".+, \d+ cores, \d{4}-\d\d-\d\d", section.machine), section.title


def test_bench_interleave_takes_turns_starting_with_the_next_contender(runner):
    from _timing import interleave

    calls = []
    walls = interleave({n: (lambda n=n: calls.append(n)) for n in "abc"}, 3, warmup=1)
    assert calls == list("abc" + "abc" + "bca" + "cab")
    assert [len(v) for v in walls.values()] == [3, 3, 3]


def test_readme_speed_paragraph_quotes_the_recorded_run_and_its_cpu(runner):
    """The README's figures are those of BENCHMARKS.md's Key figures (rerun, update both).

    They come from one machine, which the paragraph names (CPU model and cores), and the
    aim it calls missed is missed in that run.
    """
    _, sections = runner.read(_text("BENCHMARKS.md"))
    quoted_sections = [s for s in sections if s.title.startswith(("Peers ", "The paper study"))]
    figures = {k: v for s in quoted_sections for k, v in s.figures.items()}
    readme = " ".join(_text("README.md").split())
    speed = readme[readme.index("**Speed**") :].split("**", 3)[2]

    def quoted(name: str, template: str = "{:.3g}") -> str:  # as the Key figures print it
        return template.format(figures[name])

    for where in ("whole process", "in process"):
        for peer in ("FMU Container", "libcosim", "fmpy.ssp"):
            assert quoted(f"{where}: ours / {peer}") in speed, (where, peer)
    assert f"study takes {quoted('study wall [s]')} s" in speed
    assert f"costs {quoted('in process: ours / library floor')} x the libraries" in speed
    transport = quoted("FMI transport per macro step / the 1.5x budget", "{:.0%}")
    assert f"takes {transport[:-1]} % of" in speed
    (machine,) = {s.machine for s in quoted_sections}
    cpu, date = machine.rsplit(", ", 1)
    assert f"measured on {cpu} ({date})" in speed
    (floor,) = [a for s in quoted_sections for a in s.aims if "library floor" in a.text]
    assert ("not the 1.5 x we aimed at" in speed) == (not floor.met)
    (coupling,) = [s for s in sections if s.title.startswith("Communication step")]
    assert coupling.machine == machine  # the same run
    step = coupling.figures
    assert f"{step['one start, ours: 60 ms / 5 ms']:.3g} x the time of one at 5 ms" in speed
    assert f"{step['1000-scenario sweep on 2 workers [s]']:.3g} s on 2 workers" in speed
    (sweep,) = coupling.aims
    assert ("missing the aim of 3 minutes" in speed) == (not sweep.met)


def _text(name: str) -> str:
    return (ROOT / name).read_text(encoding="utf-8")
