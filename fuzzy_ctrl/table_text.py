"""Text of the ``hmcvt table`` command: query table or controller files."""

from fuzzy_ctrl import io_fcl, io_fis
from fuzzy_ctrl.controller import StartController
from fuzzy_ctrl.errors import ControllerError
from fuzzy_ctrl.mamdani import CENTROID_MODES
from fuzzy_ctrl.params import ControllerParams, default_controller_params
from fuzzy_ctrl.query_table import format_table, query_table
from fuzzy_ctrl.rate import DEVIATION_RANGE, INTENTION_RANGE

__all__ = ["TABLE_FORMATS", "table_text"]

#: Output formats of :func:`table_text`.
TABLE_FORMATS = ("text", "csv", "fis", "fcl")


def table_text(
    fmt: str = "text", centroid: str = "exact", params: ControllerParams | None = None
) -> str:
    """Return the query table or the FIS definition of a controller's rate system as text.

    Parameters
    ----------
    fmt : {"text", "csv", "fis", "fcl"}
        Aligned table (rows I = 0..8, columns E = -5..5, output-universe units
        0..10), CSV, MATLAB ``.fis`` or IEC 61131-7 FCL.
    centroid : {"exact", "discrete"}
        Centroid of the table (``"discrete"``: MATLAB's 101 points).
    params : ControllerParams or None
        Whose sets (``sets_*``); None: the defaults (the paper's Table 1 on the tuned sets;
        ``paper_calibration()`` gives the paper's evenly spaced ones).

    Returns
    -------
    str
        The text (ends with a newline).
    """
    if fmt not in TABLE_FORMATS:
        raise ControllerError(f"table format must be one of {list(TABLE_FORMATS)}, got {fmt!r}")
    if centroid not in CENTROID_MODES:
        raise ControllerError(
            f"centroid mode must be one of {list(CENTROID_MODES)}, got {centroid!r}"
        )
    fis = StartController(params or default_controller_params()).rate_fis
    if fmt == "fis":
        return io_fis.to_text(fis)
    if fmt == "fcl":
        return io_fcl.to_text(fis)
    table = query_table(fis, centroid=centroid)
    return format_table(table, int(INTENTION_RANGE[0]), int(DEVIATION_RANGE[0]), csv=fmt == "csv")
