"""The result journal: complete lines only, exact floats, safe resume."""

import pytest

from cosim.batch.journal import Journal, read_journal
from cosim.errors import ConfigurationError

COLUMNS = ("scenario", "pedal", "error")


def test_rows_are_one_line_each_with_exact_floats(tmp_path):
    path = tmp_path / "j.csv"
    journal, rows = Journal.open(path, COLUMNS)
    with journal:
        journal.write({"scenario": 0, "pedal": 0.1 + 0.2, "error": 'a, "b"\n  log line'})
        journal.write({"scenario": 1, "pedal": None, "error": ""})
    assert rows == []
    assert len(path.read_text().splitlines()) == 3
    header, found = read_journal(path)
    assert header == list(COLUMNS)
    assert float(found[0]["pedal"]) == 0.1 + 0.2  # repr: the float itself
    assert found[0]["error"] == 'a, "b"   log line'
    assert found[1] == {"scenario": "1", "pedal": "", "error": ""}


def test_an_incomplete_last_line_is_dropped_and_cut_off_on_resume(tmp_path):
    path = tmp_path / "j.csv"
    path.write_text("scenario,pedal,error\n0,0.5,\n1,0.")  # killed while writing row 1
    assert read_journal(path)[1] == [{"scenario": "0", "pedal": "0.5", "error": ""}]
    journal, rows = Journal.open(path, COLUMNS, resume=True)
    with journal:
        journal.write({"scenario": 1, "pedal": 0.25, "error": ""})
    assert len(rows) == 1
    assert path.read_text() == "scenario,pedal,error\n0,0.5,\n1,0.25,\n"


def test_an_existing_journal_is_kept_unless_resumed_or_overwritten(tmp_path):
    path = tmp_path / "j.csv"
    path.write_text("scenario,pedal,error\n0,0.5,\n")
    with pytest.raises(ConfigurationError, match="exists: resume it"):
        Journal.open(path, COLUMNS)
    with pytest.raises(ConfigurationError, match="its columns are scenario, pedal, error"):
        Journal.open(path, ("scenario", "pedal", "plant.vehicle_mass", "error"), resume=True)
    journal, rows = Journal.open(path, COLUMNS, overwrite=True)
    journal.close()
    assert rows == [] and path.read_text() == "scenario,pedal,error\n"


def test_a_file_that_is_not_a_journal_is_refused(tmp_path):
    path = tmp_path / "j.csv"
    path.write_text("scenario,pedal,error\n0,0.5\n")
    with pytest.raises(ConfigurationError, match="line 2: 2 values for 3 columns"):
        read_journal(path)


def test_a_journal_without_rows_is_started_again(tmp_path):
    path = tmp_path / "j.csv"
    path.write_text("scenario,pedal,error\n")  # a study that stopped before its first run
    journal, rows = Journal.open(path, COLUMNS)
    with journal:
        journal.write({"scenario": 0, "pedal": 0.5, "error": ""})
    assert rows == [] and path.read_text() == "scenario,pedal,error\n0,0.5,\n"
