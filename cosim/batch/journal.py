"""Result rows written as they come: an append-only CSV of complete, flushed lines."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from cosim.errors import ConfigurationError
from hmcvt_ports.files import replace_atomically

__all__ = ["OUT_SUFFIXES", "Journal", "cell_text", "journal_path", "read_journal", "write_parquet"]

OUT_SUFFIXES = (".csv", ".parquet")
"""Output files a study writes: the CSV journal itself, or Parquet written from it."""


def journal_path(out: str | Path) -> Path:
    """Return the CSV the rows go to for the output file ``out``.

    ``x.csv`` is itself; ``x.parquet`` is ``x.csv`` (the Parquet file is written from it
    when the study ends or stops).

    Raises
    ------
    ConfigurationError
        For another suffix, or ``.parquet`` without pyarrow.
    """
    out = Path(out)
    if out.suffix not in OUT_SUFFIXES:
        raise ConfigurationError(
            [f"the output file must end in {' or '.join(OUT_SUFFIXES)}, got {str(out)!r}"]
        )
    if out.suffix == ".parquet":
        from cosim.batch.scenarios import require_extra

        require_extra("pyarrow", extra="parquet")
    return out.with_suffix(".csv")


def cell_text(value: Any) -> str:
    """Return a value as the journal writes it: None empty, floats exactly (``repr``)."""
    if value is None:
        return ""
    text = repr(value) if isinstance(value, float) else str(value)
    return " ".join(text.splitlines())  # one row, one line


def _line(values: Sequence[Any]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([cell_text(v) for v in values])
    return buffer.getvalue()


class Journal:
    """An append-only CSV of result rows, each written whole and flushed to disk.

    Each row is one line, written with one ``write`` and then flushed and synced: a run
    killed at any instant leaves complete rows and at most one incomplete last line, which
    :func:`read_journal` drops (and :meth:`open` cuts off when resuming).

    Use :meth:`open`.
    """

    def __init__(self, path: Path, columns: Sequence[str], handle: io.TextIOBase) -> None:
        self.path = path
        self.columns = tuple(columns)
        self._handle = handle

    @classmethod
    def open(
        cls,
        path: str | Path,
        columns: Sequence[str],
        *,
        resume: bool = False,
        overwrite: bool = False,
    ) -> tuple[Journal, list[dict[str, str]]]:
        """Open a journal for appending; return it and the rows it already holds.

        Parameters
        ----------
        path : path
            The CSV (its folder is created).
        columns : sequence of str
            The header.
        resume : bool
            Keep an existing file's rows (its header must be ``columns``).
        overwrite : bool
            Start an existing file again.

        Raises
        ------
        ConfigurationError
            If the file holds rows and neither ``resume`` nor ``overwrite`` is given, or
            its header differs when resuming.
        """
        path = Path(path)
        rows: list[dict[str, str]] = []
        exists = path.is_file() and path.stat().st_size > 0
        if exists and not (resume or overwrite) and _holds_no_rows(path, columns):
            overwrite = True  # the header of a study that never finished a run
        if exists and not (resume or overwrite):
            raise ConfigurationError(
                [f"{path} exists: resume it (--resume) or start it again (--overwrite)"]
            )
        if exists and resume and not overwrite:
            found, rows = read_journal(path, repair=True)
            if tuple(found) != tuple(columns):
                raise ConfigurationError(
                    [
                        f"{path} is not the output of this study, cannot resume it: its "
                        f"columns are {', '.join(found)}; this study's are {', '.join(columns)}"
                    ]
                )
        path.parent.mkdir(parents=True, exist_ok=True)
        keep = exists and resume and not overwrite
        handle = path.open("a" if keep else "w", encoding="utf-8")
        journal = cls(path, columns, handle)
        if handle.tell() == 0:
            journal._append(_line(columns))
        return journal, rows

    def _append(self, text: str) -> None:
        self._handle.write(text)
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row (a value per column; missing ones empty) as one synced line."""
        self._append(_line([row.get(c) for c in self.columns]))

    def close(self) -> None:
        """Close the file."""
        self._handle.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _holds_no_rows(path: Path, columns: Sequence[str]) -> bool:
    try:
        header, rows = read_journal(path)
    except ConfigurationError:
        return False
    return tuple(header) == tuple(columns) and not rows


def read_journal(path: str | Path, *, repair: bool = False) -> tuple[list[str], list[dict]]:
    """Return the header and the complete rows of a journal.

    An incomplete last line (a run killed while writing) is left out; ``repair`` also
    cuts it off the file, so that appending goes on after the last complete row.

    Raises
    ------
    ConfigurationError
        If the file cannot be read or is not a journal (no header, a row of another
        width).
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise ConfigurationError([f"cannot read {path}: {err.strerror}"]) from err
    complete = data[: data.rfind(b"\n") + 1]
    if repair and len(complete) < len(data):
        with path.open("r+b") as handle:
            handle.truncate(len(complete))
    try:
        records = list(csv.reader(io.StringIO(complete.decode("utf-8"))))
    except (UnicodeDecodeError, csv.Error) as err:
        raise ConfigurationError([f"{path} is not a CSV result file: {err}"]) from err
    if not records:
        raise ConfigurationError([f"{path} has no header line"])
    header, body = records[0], records[1:]
    for number, record in enumerate(body, 2):
        if len(record) != len(header):
            raise ConfigurationError(
                [f"{path}, line {number}: {len(record)} values for {len(header)} columns"]
            )
    return header, [dict(zip(header, record, strict=True)) for record in body]


def write_parquet(journal: str | Path, out: str | Path) -> Path:
    """Write the rows of a journal as a Parquet file, by scenario; atomically.

    Returns
    -------
    Path
        ``out``.
    """
    from cosim.batch.scenarios import read_table

    out, table = Path(out), read_table(journal)
    replace_atomically(out, lambda path: table.to_parquet(path, index=False))
    return out
