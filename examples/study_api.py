"""The paper's start-up study through the Python API.

Usage: ``python examples/study_api.py [FMU_DIR] [OUT_DIR]`` (FMUs from
``hmcvt build-fmus``; without FMU_DIR they are found as ``hmcvt simulate`` finds them).
Runs the start at 25, 50 and 75 % pedal and once more at 60 % with a 10 % heavier drawbar
pull, prints the paper-vs-simulation table and each run's metrics, and writes CSV files
and figures into OUT_DIR.
"""

import sys
from pathlib import Path

from cosim import (
    PAPER_PEDALS,
    comparison_table,
    find_fmus,
    run_start,
    run_study,
    study_figures,
    write_csv,
)


def main(argv):
    """Run the study; print the table and the metrics; write results into OUT_DIR."""
    fmus = find_fmus(argv[1] if len(argv) > 1 else None)
    results = run_study(fmus, PAPER_PEDALS)  # in this process, one by one
    heavy = run_start(fmus, 0.6, overrides={"plant.vehicle_drawbar_force": 29150.0})
    print(comparison_table([r.metrics for r in [*results, heavy]]))
    for r in [*results, heavy]:
        rec = r.recording  # structured array, "time" first, columns "instance.variable" (SI)
        print(f"pedal {r.pedal:.2f} ({r.label}): {r.metrics}")
        print(f"    final output speed {rec['plant.output_speed'][-1]:.2f} rad/s")
    if len(argv) > 2:
        out = Path(argv[2])
        out.mkdir(parents=True, exist_ok=True)
        for r in results:
            write_csv(out / f"start_pedal{round(100 * r.pedal)}.csv", r.recording)
        for stem, figure in study_figures([*results, heavy]).items():
            figure.savefig(out / f"{stem}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
