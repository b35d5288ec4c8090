"""Checksums of the study's recorded time series, the reference the study test compares with.

``tests/cosim/data/study_checksums.json`` holds, per pedal of the paper's study, the SHA-256
of every recorded column (raw float64 / bool bytes). It was written before the port
declarations moved into the libraries (issue 8) and must only change with a deliberate
change of the study's behaviour. Regenerate it with
``python tests/cosim/study_reference.py FMU_DIR`` and review the diff.
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

__all__ = ["REFERENCE", "checksums"]

REFERENCE = Path(__file__).resolve().parent / "data" / "study_checksums.json"


def checksums(results) -> dict[str, dict[str, str]]:
    """Return pedal (as ``f"{pedal:g}"``) -> column -> SHA-256 of the column's bytes."""
    return {
        f"{r.pedal:g}": {
            name: hashlib.sha256(np.ascontiguousarray(r.recording[name]).tobytes()).hexdigest()
            for name in r.recording.dtype.names
        }
        for r in results
    }


def main(argv: list[str]) -> int:
    """Rewrite the reference from the study run with the FMUs in ``argv[1]``."""
    from cosim.study import find_fmus, run_study

    REFERENCE.write_text(json.dumps(checksums(run_study(find_fmus(argv[1]))), indent=1) + "\n")
    print(f"wrote {REFERENCE}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
