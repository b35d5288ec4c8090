"""The run options of a batch: checked once, every problem named with what is allowed."""

import dataclasses
from pathlib import Path

import pytest

from cosim.batch.options import BatchOptions, require_extra, worker_count
from cosim.errors import ConfigurationError


def test_defaults_run_on_a_local_cluster_in_memory():
    options = BatchOptions()
    assert (options.out, options.journal_file, options.workers, options.scheduler) == (None,) * 4
    assert (options.resume, options.overwrite, options.progress, options.reuse) == (
        False,
        False,
        False,
        True,
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.workers = 2


def test_paths_are_paths_and_rows_go_to_the_csv_of_the_output(tmp_path):
    options = BatchOptions(fmu_dir=str(tmp_path), out=str(tmp_path / "s.csv"))
    assert options.fmu_dir == tmp_path and options.out == tmp_path / "s.csv"
    assert options.journal_file == tmp_path / "s.csv"
    pytest.importorskip("pyarrow")
    parquet = BatchOptions(out=tmp_path / "s.parquet")
    assert (parquet.out, parquet.journal_file) == (tmp_path / "s.parquet", tmp_path / "s.csv")


@pytest.mark.parametrize(
    ("options", "problem"),
    [
        ({"out": Path("s.json")}, "the output file must end in .csv or .parquet, got 's.json'"),
        ({"out": 3}, "out must be a path or None, got 3"),
        ({"fmu_dir": 1.5}, "fmu_dir must be a path or None, got 1.5"),
        ({"workers": 0}, "workers must be an integer >= 1, got 0"),
        ({"workers": True}, "workers must be an integer >= 1, got True"),
        ({"workers": 1.5}, "workers must be an integer >= 1, got 1.5"),
        ({"scheduler": ""}, "scheduler must be the address of a Dask scheduler"),
        ({"workers": 2, "scheduler": "tcp://h:8786"}, "give workers (a local cluster) or a"),
        ({"resume": True}, "resume and overwrite need an output file (out)"),
        ({"overwrite": True}, "resume and overwrite need an output file (out)"),
        ({"progress": "yes"}, "progress must be True or False, got 'yes'"),
        ({"reuse": 0}, "reuse must be True or False, got 0"),
    ],
)
def test_a_bad_value_is_named_with_what_is_allowed(options, problem):
    with pytest.raises(ConfigurationError) as err:
        BatchOptions(**options)
    (found,) = err.value.problems  # one value, one problem
    assert problem in found


def test_every_problem_is_reported_at_once_in_the_order_of_the_fields():
    with pytest.raises(ConfigurationError) as err:
        BatchOptions(progress=None, workers=-1, out="s.txt")
    assert [p.split()[:2] for p in err.value.problems] == [
        ["the", "output"],
        ["workers", "must"],
        ["progress", "must"],
    ]


def test_worker_count_is_the_cpus_without_a_number():
    assert worker_count(3) == 3
    assert worker_count(None) >= 1
    with pytest.raises(ConfigurationError, match="workers must be an integer >= 1, got -2"):
        worker_count(-2)


def test_a_missing_extra_names_the_modules_and_the_install_line():
    require_extra("json", "csv")  # installed: nothing to say
    with pytest.raises(ConfigurationError) as err:
        require_extra("json", "no_such_module_here", extra="sweep")
    assert err.value.problems == [
        "this needs the sweep extra (missing: no_such_module_here): "
        "pip install 'hmcvt-cosim[sweep]'"
    ]
