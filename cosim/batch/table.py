"""The result table of a batch: typed rows as a DataFrame, read from and written to files."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cosim.batch.journal import read_journal
from cosim.batch.scenarios import METRICS, PROVENANCE_COLUMNS
from hmcvt_ports.files import replace_atomically

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["read_table", "result_table", "write_parquet"]


def result_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> pd.DataFrame:
    """Return rows as the result table, by scenario, each column typed.

    Parameters
    ----------
    rows : sequence of mapping
        Column -> value, as a run gives it or as the journal wrote it (text).
    columns : sequence of str
        :func:`cosim.batch.scenarios.table_columns`.
    """
    import pandas as pd  # lazy: optional extra pandas

    table = pd.DataFrame(list(rows), columns=list(columns))
    return _typed(table).sort_values("scenario", ignore_index=True)


def _typed(table: pd.DataFrame) -> pd.DataFrame:
    """Return the table with the types of its columns, whether read from text or not."""
    from pandas.api.types import is_object_dtype, is_string_dtype  # lazy: optional extra pandas

    steps = [k for k in PROVENANCE_COLUMNS if k.endswith("_s")]
    numeric = [*METRICS, *steps, "wall_time_s", "stop_time_s"]
    words = [k for k in PROVENANCE_COLUMNS if k not in steps]  # a commit may be all digits
    text = {"": None, "True": 1.0, "False": 0.0}  # start_complete, a flag: 1.0 / 0.0
    table[numeric] = table[numeric].replace(text).astype(float)
    table["scenario"] = table["scenario"].astype(int)
    for name in ("error", *words):
        table[name] = table[name].fillna("").astype(str)
    for name in ("algorithm", "until"):
        table[name] = table[name].astype(str)
    # step_size_s: a number, or "coupling" (each run at its controller period)
    skip = [*numeric, *words, "scenario", "error", "algorithm", "until"]
    for name in table.columns.difference(skip):
        column = table[name]
        if is_object_dtype(column) or is_string_dtype(column):
            table[name] = _parsed(column)
    return table


def _parsed(column: pd.Series) -> pd.Series:
    """Return a parameter column of text as numbers or booleans where all values are."""
    import pandas as pd  # lazy: optional extra pandas

    words = {"True": True, "False": False}
    if column.map(lambda v: isinstance(v, str) and v in words).all():
        return column.map(words).astype(bool)
    try:
        return pd.to_numeric(column)
    except (ValueError, TypeError):
        return column


def read_table(path: str | Path) -> pd.DataFrame:
    """Return the result table of a batch's output file (``.csv`` or ``.parquet``).

    Rows by scenario; metrics as floats (NaN where empty), ``error`` as text.
    """
    import pandas as pd  # lazy: optional extra pandas

    path = Path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    columns, rows = read_journal(path)
    return result_table(rows, columns)


def write_parquet(journal: str | Path, out: str | Path) -> Path:
    """Write the rows of a journal as a Parquet file, by scenario; atomically.

    Returns
    -------
    Path
        ``out``.
    """
    out, table = Path(out), read_table(journal)
    replace_atomically(out, lambda path: table.to_parquet(path, index=False))
    return out
