"""Count abnormal exits of a plain user script that runs one start on the three FMUs.

The script is ``examples/plain_fmpy.py``: it loads the three FMI 2.0 FMUs with fmpy's
``FMU2Slave``, runs one 30 s start at pedal 0.5, frees the instances and returns normally
from ``main`` (no ``os._exit``). Each run is a fresh Python process; a run is clean when it
exits with status 0 after printing its result line. docs/fmus.md ("Exit of a host")
records the count of 200 runs; tests/fmus/test_exit.py runs a few.

Usage: ``python tests/fmus/count_exits.py [--runs 200] [--fmu-dir DIR]`` (without
``--fmu-dir`` the FMUs are built into a temporary folder first).
"""

import argparse
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

__all__ = ["count_exits"]

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "plain_fmpy.py"


def count_exits(fmu_dir: Path, runs: int, timeout_s: float = 120.0) -> Counter:
    """Run the plain script `runs` times; return how each run ended.

    Returns
    -------
    Counter
        ``"clean"`` for status 0 with the result line printed, else ``"status N"`` (a
        negative N is the signal that ended it), ``"no result line"`` or ``"timeout"``.
    """
    ends: Counter = Counter()
    for _ in range(runs):
        try:
            done = subprocess.run(
                [sys.executable, str(SCRIPT), str(fmu_dir), "0.5"],
                capture_output=True,
                text=True,
                timeout=timeout_s,
                check=False,
            )
        except subprocess.TimeoutExpired:
            ends["timeout"] += 1
            continue
        if done.returncode != 0:
            ends[f"status {done.returncode}"] += 1
        elif not done.stdout.startswith("pedal 0.50: sigma_cmd reaches 1 at"):
            ends["no result line"] += 1
        else:
            ends["clean"] += 1
    return ends


def main(argv: list[str] | None = None) -> int:
    """Count the exits and print them; exit status 1 if any run ended abnormally."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--fmu-dir", type=Path, default=None)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="exits_") as tmp:
        fmu_dir = args.fmu_dir
        if fmu_dir is None:
            from fmus.build import build_all

            fmu_dir = Path(next(iter(build_all(Path(tmp)).values()))).parent
        began = time.perf_counter()
        ends = count_exits(fmu_dir, args.runs)
        wall = time.perf_counter() - began
    print(f"{ends['clean']} of {args.runs} runs clean ({dict(ends)}; {wall:.0f} s)")
    return 0 if ends["clean"] == args.runs else 1


if __name__ == "__main__":
    sys.path.insert(0, str(SCRIPT.parents[1]))  # the project, for fmus.build
    sys.exit(main())
