"""Benchmark: the paper's study end to end, as a user runs it (one whole process)."""

import json

from _report import Aim, Context, Section, table
from _timing import BenchError, command, interleave, median

__all__ = ["TITLE", "run"]

TITLE = "The paper study end to end (`bench/bench_study.py`)"

AIM_WALL_S = 3.0
"""Issue 12: the 3-start study under 3 s as a whole process without plots."""


def run(ctx: Context) -> Section:
    """Time ``hmcvt simulate --no-plots`` against the bare start-up of ``hmcvt``."""
    from cosim.study.settings import PAPER_PEDALS, StudySettings

    hmcvt, out = ctx.tool("hmcvt"), ctx.work_dir / "results"
    contenders = {
        "study": command(hmcvt, "simulate", "--no-plots", "--fmu-dir", ctx.fmu_dir, "--out", out),
        "start-up": command(hmcvt, "simulate", "--help"),
    }
    walls = median(interleave(contenders, ctx.rounds))
    rows = json.loads((out / "metrics.json").read_text())
    if [r["pedal"] for r in rows] != list(PAPER_PEDALS) or not all(
        r["start_complete"] for r in rows
    ):
        raise BenchError(f"hmcvt simulate did not complete the paper's starts: {rows}")
    simulated_s = len(PAPER_PEDALS) * StudySettings().stop_time_s
    wall, startup = walls["study"], walls["start-up"]
    figures = {
        "study wall [s]": wall,
        "real-time factor (simulated / wall)": simulated_s / wall,
        "start-up / study": startup / wall,
    }
    body = f"""
`hmcvt simulate --no-plots --fmu-dir DIR --out TMP` as a whole process: the paper's
{len(PAPER_PEDALS)} starts (pedal {", ".join(f"{p:g}" for p in PAPER_PEDALS)}),
{StudySettings().stop_time_s:g} s each at {1000 * StudySettings().step_size_s:g} ms, FMU
loading, CSV and metrics.json writing included; against `hmcvt simulate --help` (the
interpreter and the imports of the command line, no simulation). Medians of {ctx.rounds}
interleaved rounds.

{
        table(
            ["run", "wall", "derived"],
            [
                [
                    "the study",
                    f"{wall:.2f} s",
                    f"real-time factor {simulated_s:g} s / wall = {simulated_s / wall:.0f}",
                ],
                [
                    "`hmcvt simulate --help`",
                    f"{startup:.2f} s",
                    f"{100 * startup / wall:.0f} % of the study",
                ],
            ],
        )
    }

Aim: under {AIM_WALL_S:g} s; this run: {wall:.2f} s ({"met" if wall < AIM_WALL_S else "missed"}).
"""
    aim = Aim(
        f"the 3-start study as a whole process < {AIM_WALL_S:g} s",
        f"{wall:.2f} s",
        wall < AIM_WALL_S,
    )
    return Section(TITLE, body, figures, (aim,))
