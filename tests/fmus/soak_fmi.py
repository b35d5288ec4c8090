"""Soak the FMUs with FMI call-sequence fuzzing: 10,000 programs per FMU, outside CI.

Runs :func:`fmi_fuzz.fuzz` on the three FMUs of each FMI version in batches (one worker
subprocess per batch, each batch its own seed, ``--jobs`` batches at a time) and prints
one line per FMU: programs run, FMI calls, OK and discarded steps, refused values,
replayed calls, crashes, hangs, programs with a broken promise, wall time. docs/fmus.md
("Fuzzing") records its output.

Usage: ``python tests/fmus/soak_fmi.py [--sequences 10000] [--fmi 2 3] [--jobs 2]
[--batch 1000] [--seed 1000] [--fmu-dir DIR] [--json FILE]`` (without ``--fmu-dir`` the
FMUs are built into a temporary folder; with it, the folder holds the FMUs of one FMI
version and ``--fmi`` names it).
"""

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fmi_fuzz import FuzzSummary, fuzz

MODELS = ("HmcvtPlant", "FuzzyStartController", "PedalSource")


def soak(
    fmus: dict[tuple[str, int], Path], sequences: int, batch: int, seed: int, jobs: int, work: Path
) -> dict[tuple[str, int], FuzzSummary]:
    """Fuzz each FMU with `sequences` programs in batches; (model, FMI) -> merged summary."""
    batches = [
        (key, path, seed + k, min(batch, sequences - k * batch))
        for key, path in fmus.items()
        for k in range((sequences + batch - 1) // batch)
    ]
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        done = [(key, pool.submit(fuzz, path, s, n, work)) for key, path, s, n in batches]
        merged = {key: FuzzSummary(fmu=str(path)) for key, path in fmus.items()}
        for key, future in done:
            part, total = future.result(), merged[key]
            total.sequences += part.sequences
            total.calls += part.calls
            total.seconds += part.seconds
            total.max_sequence_s = max(total.max_sequence_s, part.max_sequence_s)
            total.crashes += part.crashes
            total.hangs += part.hangs
            total.mismatches += part.mismatches
            total.mismatch_count += part.mismatch_count
            total.stats.update(part.stats)
    return merged


def main(argv: list[str] | None = None) -> int:
    """Run the soak, print the table; exit status 1 if anything went wrong."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=10_000, help="programs per FMU")
    parser.add_argument("--fmi", type=int, nargs="+", choices=(2, 3), default=[2, 3])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes at a time")
    parser.add_argument("--batch", type=int, default=1000, help="programs per worker")
    parser.add_argument("--seed", type=int, default=1000, help="seed of the first batch")
    parser.add_argument("--fmu-dir", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None, help="also write the summaries")
    args = parser.parse_args(argv)
    if args.fmu_dir is not None and len(args.fmi) != 1:
        parser.error("--fmu-dir holds the FMUs of one FMI version: give one --fmi")
    from fmus.build import build_all

    with tempfile.TemporaryDirectory(prefix="soak_") as tmp:
        work = Path(tmp)
        fmus = {}
        for fmi in args.fmi:
            folder = args.fmu_dir
            if folder is None:
                folder = Path(build_all(work / f"fmi{fmi}", fmi=fmi)["PedalSource"]).parent
            fmus.update({(m, fmi): folder / f"{m}.fmu" for m in MODELS})
        began = time.perf_counter()
        merged = soak(fmus, args.sequences, args.batch, args.seed, args.jobs, work)
        wall = time.perf_counter() - began
    columns = "FMI  FMU                   programs   calls  OK steps  discarded  refused"
    print(columns + "  replayed  crashes  hangs  broken  worker s")
    bad = 0
    for (model, fmi), s in merged.items():
        st = s.stats
        bad += len(s.crashes) + len(s.hangs) + s.mismatch_count
        print(
            f"{fmi:<4} {model:<20} {s.sequences:>9} {s.calls:>8} {st['step OK']:>9} "
            f"{st['step discarded']:>10} {st['value refused']:>8} {st['calls replayed']:>9} "
            f"{len(s.crashes):>8} {len(s.hangs):>6} {s.mismatch_count:>7} {s.seconds:>9.0f}"
        )
    print(f"wall time {wall:.0f} s with {args.jobs} workers at a time")
    if args.json is not None:
        # asdict would rebuild the Counter from its (name, count) pairs: give the counts as such
        rows = [
            dict(dataclasses.asdict(s), stats=dict(s.stats), model=m, fmi=f)
            for (m, f), s in merged.items()
        ]
        args.json.write_text(json.dumps(rows, indent=1))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the project, for fmus.build
    sys.exit(main())
