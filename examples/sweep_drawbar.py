"""A sweep through the Python API: engine speed drop and start time against the drawbar pull.

Usage: ``python examples/sweep_drawbar.py [--fmu-dir DIR] [--out DIR] [--stop-time S]
[--scheduler ADDRESS]``. Runs 3 pedals x 7 drawbar pulls (20 to 32 kN) on a local Dask
cluster of two workers (or the scheduler given), writes ``sweep_drawbar.csv`` and the
figures ``sweep_drawbar_drop.png`` and ``sweep_drawbar_start.png`` into the output folder
(default ``results/``) and prints the table. The figures in docs/img/ (README,
docs/sweep.md) are this script's, run with the defaults.
"""

import argparse
import sys
from pathlib import Path

from cosim import PAPER_PEDALS, BatchOptions, SweepSpec, plot_sweep, run_sweep

DRAWBAR = "plant.vehicle_drawbar_force=20000:32000:7"
"""The drawbar pulls [N]: the calibrated 26.5 kN in the middle."""


def main(argv: list[str]) -> int:
    """Run the sweep, write the table and the figures, print the summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=None)
    parser.add_argument("--out", type=Path, default=Path("results"))
    parser.add_argument("--stop-time", type=float, default=None)
    parser.add_argument("--scheduler", default=None)
    args = parser.parse_args(argv)
    spec = SweepSpec.from_options(
        pedals=list(PAPER_PEDALS), params=[DRAWBAR], stop_time_s=args.stop_time
    )
    args.out.mkdir(parents=True, exist_ok=True)
    options = BatchOptions(
        fmu_dir=args.fmu_dir,
        out=args.out / "sweep_drawbar.csv",
        overwrite=True,
        workers=None if args.scheduler else 2,
        scheduler=args.scheduler,
        progress=sys.stderr.isatty(),
    )
    table = run_sweep(spec, options)
    x = "plant.vehicle_drawbar_force"
    for metric, stem in (("engine_speed_drop_rpm", "drop"), ("start_time_s", "start")):
        plot_sweep(table, metric, x, "pedal").savefig(
            args.out / f"sweep_drawbar_{stem}.png", dpi=110
        )
    failed = int((table["error"] != "").sum())
    print(f"{len(table)} starts, {failed} failed; table and figures in {args.out}")
    print(table[["pedal", x, "start_time_s", "engine_speed_drop_rpm", "error"]].to_string())
    return 0


if __name__ == "__main__":  # needed: the local cluster's workers are spawned processes
    sys.exit(main(sys.argv[1:]))
