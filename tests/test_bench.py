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


def test_bench_render_shows_every_aim_and_figure(runner):
    from _report import Aim, Section

    sections = [
        Section("A (`bench/a.py`)", "body a", {"x / y": 0.5}, (Aim("x < y", "0.50", True),)),
        Section("B (`bench/b.py`)", "body b", {}, (Aim("x < z", "1.20", False),)),
    ]
    text = runner.render(sections, "- machine: test", 1.0)
    assert re.findall(r"^## (.+)$", text, flags=re.MULTILINE) == [
        *runner.SUMMARY_HEADINGS,
        "A (`bench/a.py`)",
        "B (`bench/b.py`)",
    ]
    assert "| x < y | 0.50 | met |" in text and "| x < z | 1.20 | **missed** |" in text
    assert "| A | x / y | 0.5 |" in text


def test_bench_interleave_takes_turns_starting_with_the_next_contender(runner):
    from _timing import interleave

    calls = []
    walls = interleave({n: (lambda n=n: calls.append(n)) for n in "abc"}, 3, warmup=1)
    assert calls == list("abc" + "abc" + "bca" + "cab")
    assert [len(v) for v in walls.values()] == [3, 3, 3]


def test_readme_speed_paragraph_quotes_the_recorded_run():
    """The README's figures are those of BENCHMARKS.md (rerun the bench, then update both)."""
    figures = dict(
        re.findall(r"^\| [^|]+ \| ([^|]+?) \| ([-+.e\d]+) \|$", _text("BENCHMARKS.md"), re.M)
    )
    readme = " ".join(_text("README.md").split())
    speed = readme[readme.index("**Speed**") :].split("**", 3)[2]

    def quoted(name: str, template: str = "{:.2f}") -> str:
        return template.format(float(figures[name]))

    for where in ("whole process", "in process"):
        for peer in ("FMU Container", "libcosim", "fmpy.ssp"):
            assert quoted(f"{where}: ours / {peer}") in speed, (where, peer)
    assert f"study takes {quoted('study wall [s]')} s" in speed
    assert f"costs {quoted('in process: ours / library floor')} x the libraries" in speed
    transport = quoted("FMI transport per macro step / the 1.5x budget", "{:.0%}")
    assert f"takes {transport[:-1]} % of" in speed


def _text(name: str) -> str:
    return (ROOT / name).read_text(encoding="utf-8")
