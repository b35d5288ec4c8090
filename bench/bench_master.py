"""Benchmark: the study's starts in this process and on worker processes."""

import os

from _report import Context, Section, table
from _timing import interleave, median

__all__ = ["TITLE", "run"]

TITLE = "Starts in process and on workers (`bench/bench_master.py`)"

MANY_PEDALS = tuple(round(0.25 + 0.05 * i, 2) for i in range(12))
ROUNDS = 3
"""Rounds of this benchmark (its contenders take 2 s to 9 s each)."""


def run(ctx: Context) -> Section:
    """Time ``run_study`` with 1 and 2 workers on 3 and 12 starts, side by side."""
    from cosim.study.locate import find_fmus
    from cosim.study.runs import run_study
    from cosim.study.settings import PAPER_PEDALS

    fmus = find_fmus(ctx.fmu_dir, 2)
    workers = min(2, os.cpu_count() or 1)
    sets = {"3": PAPER_PEDALS, "12": MANY_PEDALS}
    contenders = {
        (n, w): (lambda p=pedals, w=w: run_study(fmus, p, workers=w))
        for n, pedals in sets.items()
        for w in sorted({1, workers})
    }
    rounds = min(ctx.rounds, ROUNDS)
    walls = median(interleave(contenders, rounds, warmup=0))
    rows, figures = [], {}
    for n in sets:
        one = walls[n, 1]
        rows.append([f"{n} starts, workers=1", f"{one:.2f} s", f"{one / int(n):.2f} s per start"])
        if workers > 1:
            two = walls[n, workers]
            figures[f"{n} starts: speed-up of workers={workers} (wall 1 / wall {workers})"] = (
                one / two
            )
            rows.append(
                [
                    f"{n} starts, workers={workers}",
                    f"{two:.2f} s",
                    f"speed-up {one / two:.2f} over workers=1",
                ]
            )
    body = f"""
The study's starts (pedal, controller and plant FMUs, {len(PAPER_PEDALS)} or
{len(MANY_PEDALS)} pedal openings, 30 s each at 5 ms) through `cosim.study.runs.run_study`:
`workers=1` runs the starts one after the other in this process, `workers={workers}` in
{workers} spawned worker processes (start-up of a worker and FMU loading included). Medians of
{rounds} interleaved rounds, no warm-up round.

{table(["run", "wall", "derived"], rows)}

Most of a start's time is Python inside the FMUs (the plant's RK4 sub-steps, the controller's
intention inference) and fmpy's call wrappers; the peers section compares it with the
libraries alone. Profile with `python -m cProfile -s cumtime` on a script calling
`cosim.study.runs.run_start`.
"""
    return Section(TITLE, body, figures)
