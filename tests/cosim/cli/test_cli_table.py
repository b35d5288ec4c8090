from cosim.cli.main import main
from fuzzy_ctrl import default_controller_params, io_fcl, io_fis, rate_fis


def test_cli_table_prints_query_table(capsys):
    assert main(["table"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["I\\E", *(str(e) for e in range(-5, 6))]
    assert [line.split()[0] for line in lines[1:]] == [str(i) for i in range(9)]


def test_cli_table_csv(capsys):
    assert main(["table", "--csv"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert len(rows) == 10 and all(len(r.split(",")) == 12 for r in rows)


def test_cli_table_writes_fis_and_fcl(tmp_path, capsys):
    fis, fcl = tmp_path / "rate.fis", tmp_path / "rate.fcl"
    assert main(["table", "--format", "fis", "--out", str(fis)]) == 0
    assert main(["table", "--format", "fcl", "--out", str(fcl)]) == 0
    assert capsys.readouterr().out == ""
    assert (
        io_fis.read(fis) == rate_fis(*default_controller_params().sets.peaks()) == io_fcl.read(fcl)
    )


def test_cli_table_fcl_to_stdout(capsys):
    assert main(["table", "--format", "fcl"]) == 0
    assert capsys.readouterr().out.startswith("FUNCTION_BLOCK displacement_ratio_rate")


def test_cli_table_conflicting_options_exit_2(capsys):
    assert main(["table", "--csv", "--format", "fis"]) == 2
    assert "--csv conflicts with --format fis" in capsys.readouterr().err
