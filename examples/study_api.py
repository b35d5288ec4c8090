"""The paper's start-up study through the Python API.

Usage: ``python examples/study_api.py [FMU_DIR] [OUT_DIR]`` (FMUs from
``hmcvt build-fmus``). Runs the start at 25, 50 and 75 % pedal, prints the
paper-vs-simulation table and writes CSV files and figures.
"""

import sys
from pathlib import Path

from cosim.plots import plot_study
from cosim.recorder import write_csv
from cosim.study import PAPER_PEDALS, comparison_table, find_fmus, run_study


def main(argv):
    """Run the study; print the table; write results into OUT_DIR."""
    fmu_dir = argv[1] if len(argv) > 1 else "fmus"
    out_dir = Path(argv[2]) if len(argv) > 2 else None
    if out_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
    results = run_study(find_fmus(fmu_dir), PAPER_PEDALS)  # in this process, one by one
    print(comparison_table([r.metrics for r in results]))
    for r in results:
        rec = r.recording  # structured array, "time" first, columns "instance.variable"
        print(f"pedal {r.pedal:.2f}: final output speed {rec['plant.output_speed'][-1]:.2f} rad/s")
        if out_dir:
            write_csv(out_dir / f"start_pedal{round(100 * r.pedal)}.csv", rec)
    if out_dir:
        plot_study(results, out_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
