"""The study's recorded time series, the reference the study test compares with.

``tests/cosim/data/study_reference.npz`` holds, per pedal of the paper's study (key
``f"{pedal:g}"``), every 10th row of the recording (every 50 ms: each 60 ms controller
sample's output and the last row, t = 30 s, are among them) and, under ``rows``, the full
number of rows. Another CPU rounds the last bit differently (5e-16 relative was seen), so a
recording matches when every float column is within ``RTOL`` of the reference, with an
absolute floor of ``RTOL`` times the column's largest magnitude for the columns that pass
through zero, and every flag column is equal. The reference must only change with a
deliberate change of the study's behaviour. Regenerate it with
``python tests/cosim/study_reference.py FMU_DIR`` and review the differences it prints.
"""

import sys
from pathlib import Path

import numpy as np

__all__ = ["DECIMATION", "REFERENCE", "RTOL", "column_differences", "differences"]

REFERENCE = Path(__file__).resolve().parent / "data" / "study_reference.npz"
DECIMATION = 10
"""Every DECIMATION-th row of a recording is stored."""
RTOL = 1e-12
"""Relative tolerance of a float column; its absolute floor is RTOL x the column's peak."""


def column_differences(got: np.ndarray, reference: np.ndarray, label: str) -> list[str]:
    """Return one line per column of `reference` that `got` does not match.

    The line names the column, the instant of its worst row (``time`` of `reference`),
    both values, their difference and what was allowed.

    Parameters
    ----------
    got, reference : structured arrays of the same length
        Recordings; `got` may hold more columns.
    label : str
        What the lines name first, e.g. ``"pedal 0.5"``.
    """
    if len(got) != len(reference):
        return [f"{label}: {len(got)} rows, the reference has {len(reference)}"]
    lines = []
    for name in reference.dtype.names:
        if name not in got.dtype.names:
            lines.append(f"{label}, {name}: not recorded")
            continue
        x, ref = got[name], reference[name]
        if ref.dtype.kind == "b":
            bad = np.flatnonzero(x != ref)
            if bad.size:
                i = bad[0]
                when = reference["time"][i]
                lines.append(f"{label}, {name}: first differs at {when:.3f} s: {x[i]} != {ref[i]}")
            continue
        allowed = RTOL * np.abs(ref) + RTOL * np.max(np.abs(ref))
        excess = np.abs(x - ref) - allowed
        i = int(np.argmax(np.nan_to_num(excess, nan=np.inf)))
        if excess[i] > 0 or np.isnan(excess[i]):
            value, expected, when = float(x[i]), float(ref[i]), reference["time"][i]
            lines.append(
                f"{label}, {name}: worst at {when:.3f} s: {value!r}, reference {expected!r} "
                f"(difference {abs(value - expected):.3g}, allowed {allowed[i]:.3g})"
            )
    return lines


def differences(results) -> list[str]:
    """Return the lines naming every column of the study's `results` off the reference.

    Parameters
    ----------
    results : list of cosim.study.settings.StudyResult
        The study of every pedal of the reference (:func:`cosim.study.runs.run_study`).
    """
    with np.load(REFERENCE) as stored:
        reference = {key: stored[key] for key in stored.files}
    rows = int(reference.pop("rows"))
    got = {f"{r.pedal:g}": r.recording for r in results}
    if set(got) != set(reference):
        return [f"pedals {sorted(got)}, the reference has {sorted(reference)}"]
    lines = []
    for pedal, recording in got.items():
        if len(recording) != rows:
            lines.append(f"pedal {pedal}: {len(recording)} rows, the reference has {rows}")
            continue
        lines += column_differences(recording[::DECIMATION], reference[pedal], f"pedal {pedal}")
    return lines


def main(argv: list[str]) -> int:
    """Rewrite the reference from the study run with the FMUs in ``argv[1]``."""
    from cosim.study.locate import find_fmus
    from cosim.study.runs import run_study

    results = run_study(find_fmus(argv[1]))
    if REFERENCE.is_file():
        print("\n".join(differences(results)) or "within the tolerance of the old reference")
    rows = {len(r.recording) for r in results}
    if len(rows) != 1:
        raise SystemExit(f"study_reference.py: error: runs of unequal length {sorted(rows)}")
    series = {f"{r.pedal:g}": r.recording[::DECIMATION] for r in results}
    np.savez_compressed(REFERENCE, rows=np.array(rows.pop()), **series)
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size / 1e3:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
