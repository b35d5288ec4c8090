"""The closed-loop reference result shipped beside HmcvtStart (fmus/reference)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from cosim.engine.recorder import write_csv
from cosim.engine.system import STUDY_CONNECTIONS
from cosim.study.runs import _run_start
from cosim.study.settings import CLOSED_LOOP_PEDAL, StudySettings
from fmus.references import REFERENCE_DIR

__all__ = [
    "CLOSED_LOOP_REFERENCE_DIR",
    "closed_loop_reference_columns",
    "write_closed_loop_reference",
]

CLOSED_LOOP_REFERENCE_DIR = REFERENCE_DIR / "HmcvtStart"
"""The folder of the closed-loop reference in the source tree."""


def closed_loop_reference_columns() -> list[str]:
    """Return the columns of the closed-loop reference: ``time`` and every connected output."""
    return [
        "time",
        *dict.fromkeys(f"{c.start_component}.{c.start_variable}" for c in STUDY_CONNECTIONS),
    ]


def write_closed_loop_reference(
    fmus: Mapping[str, Path], folder: str | Path = CLOSED_LOOP_REFERENCE_DIR
) -> Path:
    """Write the closed-loop reference result: the 50 % start, every connected signal.

    ``<folder>/HmcvtStart_out.csv`` (FMPy CSV, SI units, every macro step of 5 ms over the
    study's 30 s): what a host that wires the three FMUs as the study does
    (docs/fmus.md, "Use the FMUs in your tool") must reproduce. ``hmcvt build-fmus
    --update-reference`` writes it after the FMUs' own references.

    Parameters
    ----------
    fmus : mapping of str to Path
        The three FMUs by model identifier (``fmus.build.build_all``).
    folder : path
        Where the CSV goes (default: :data:`CLOSED_LOOP_REFERENCE_DIR`).

    Returns
    -------
    Path
        The CSV file.
    """
    result = _run_start(fmus, CLOSED_LOOP_PEDAL, StudySettings(), {}, None)
    path = Path(folder) / "HmcvtStart_out.csv"
    write_csv(path, result.recording[closed_loop_reference_columns()])
    return path
