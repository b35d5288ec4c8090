"""Side-by-side timing for bench/: contenders interleaved round by round."""

import statistics
import subprocess
import time
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["BenchError", "best", "command", "interleave", "median", "repeated"]


class BenchError(RuntimeError):
    """A contender failed or did not compute what the others computed."""


def interleave(
    contenders: Mapping[str, Callable[[], object]], rounds: int, *, warmup: int = 0
) -> dict[str, list[float]]:
    """Return the wall times [s] of every call, the contenders taking turns.

    Each round calls every contender once; round ``r`` starts with contender
    ``r mod n`` so that no contender always runs first or after the same one. Machine
    noise (other jobs, frequency changes) therefore hits all of them alike: compare
    them by the ratios of their medians or bests.

    Parameters
    ----------
    contenders : mapping of str to callable
        Name -> a call that does the timed work once.
    rounds : int, >= 1
    warmup : int, >= 0
        Untimed rounds before the timed ones (imports, caches, first loads).

    Returns
    -------
    dict of str to list of float
        Name -> ``rounds`` wall times [s], in the order of ``contenders``.
    """
    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds}")
    names = list(contenders)
    for _ in range(warmup):
        for name in names:
            contenders[name]()
    walls: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        for name in names[r % len(names) :] + names[: r % len(names)]:
            began = time.perf_counter()
            contenders[name]()
            walls[name].append(time.perf_counter() - began)
    return walls


def median(walls: Mapping[str, list[float]]) -> dict[str, float]:
    """Return the median of each contender's wall times [s]."""
    return {name: statistics.median(values) for name, values in walls.items()}


def best(walls: Mapping[str, list[float]]) -> dict[str, float]:
    """Return the smallest of each contender's wall times [s] (best-of-N)."""
    return {name: min(values) for name, values in walls.items()}


def repeated(fn: Callable[[], object], calls: int) -> Callable[[], None]:
    """Return a call that calls ``fn`` ``calls`` times (time per call = wall / calls)."""

    def run() -> None:
        for _ in range(calls):
            fn()

    return run


def command(*argv: str | Path, cwd: Path | None = None) -> Callable[[], None]:
    """Return a call that runs ``argv`` as a whole process and checks its exit status.

    Raises
    ------
    BenchError
        From the call, naming the command and the end of its error output, if it
        exits with a status other than 0.
    """
    args = [str(a) for a in argv]

    def run() -> None:
        done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            tail = done.stderr.strip().splitlines()[-5:]
            raise BenchError(f"{' '.join(args)} exited with {done.returncode}: {tail}")

    return run
