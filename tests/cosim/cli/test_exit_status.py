"""The README's exit-status table holds: each command ends with each status the table lists.

The table is read from the README ("### Exit status"); every (status, command) it claims has a
case here that drives the command to it, and a case the README does not claim fails the test.
"""

import re
import shutil
import signal
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from hmcvt_process import HmcvtProcess
from zip_archives import edit_zip

from cosim.cli.main import _build_parser, main

pytestmark = pytest.mark.integration

README = Path(__file__).resolve().parents[3] / "README.md"


def _commands() -> set[str]:
    (sub,) = [a for a in _build_parser()._actions if a.dest == "command"]
    return set(sub.choices)


def _claims() -> set[tuple[int, str]]:
    section = README.read_text(encoding="utf-8").split("\n### Exit status\n", 1)[1]
    claims = set()
    for line in section.split("\n#", 1)[0].splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].isdigit():
            named = set(re.findall(r"`([a-z-]+)`", cells[2]))
            commands = _commands() if cells[2] == "every command" else named
            claims |= {(int(cells[0]), command) for command in commands}
    return claims


class Folders:
    """The FMU folders and the output folder of one case."""

    def __init__(self, good: Path, faulty: Path, scheduler: str, out: Path) -> None:
        self.good, self.faulty, self.scheduler, self.out = good, faulty, scheduler, out

    def fmus(self, faulty: bool = False) -> list[str]:
        return ["--fmu-dir", str(self.faulty if faulty else self.good)]

    def dask(self, local: bool = False) -> list[str]:
        where = ["--workers", "1"] if local else ["--scheduler", self.scheduler]
        return [*where, "--no-progress"]


STALL = ["--set", "plant.engine_accessory_torque=600"]  # at 75 % the engine stalls at 1.29 s
MORRIS = ["--param", "plant.vehicle_mass=5000:7000", "--samples", "2", "--method", "morris"]
ONE_CASE = ["--strategy", "fuzzy", "--drawbar", "1", "--mass", "1", "--no-plots"]


def _tune(f: Folders, faulty: bool = False) -> list[str]:
    """A one-trial tuning of the ramp law on the 75 % nominal start (its defaults: feasible)."""
    cases = f.out / "cases.toml"
    cases.parent.mkdir(parents=True, exist_ok=True)
    cases.write_text("pedal = [0.75]\npopulation = 2\n")
    argv = ["tune", "--strategy", "ramp", "--trials", "1", "--cases", str(cases)]
    return [*argv, "--out", str(f.out / "t"), *f.dask(local=faulty), *f.fmus(faulty)]


def _pedal_fmu(f: Folders, opening: str = "0.5") -> list[str]:
    """``export-pedal-fmu`` of a two-row trace ending at `opening`."""
    trace = f.out / "trace.csv"
    trace.write_text(f"time,pedal\n0,0\n1,{opening}\n")
    return ["export-pedal-fmu", "--trace", str(trace), "--out", str(f.out / "p.fmu"), *f.fmus()]


Case = Callable[[Folders], list[str]]
RUNS: dict[tuple[int, str], Case] = {
    (0, "table"): lambda f: ["table", "--csv"],
    (0, "host-env"): lambda f: ["host-env"],
    (0, "build-fmus"): lambda f: ["build-fmus", "--out", str(f.out)],
    (0, "simulate"): lambda f: [
        *("simulate", "--pedal", "0.75", "--stop-time", "2", "--no-plots", *STALL),
        *("--out", str(f.out), *f.fmus()),
    ],
    (0, "export-ssp"): lambda f: ["export-ssp", "--out", str(f.out / "s.ssp"), *f.fmus()],
    (0, "export-fmu"): lambda f: ["export-fmu", "--out", str(f.out / "s.fmu"), *f.fmus()],
    (0, "export-pedal-fmu"): _pedal_fmu,
    (0, "identify"): lambda f: ["identify", "--out", str(f.out), *f.fmus()],
    (0, "compare"): lambda f: [
        *("compare", *ONE_CASE, "--pedal", "0.75", "--stop-time", "9"),
        *("--out", str(f.out), *f.fmus()),
    ],
    (0, "sweep"): lambda f: [
        *("sweep", "--pedal", "0.75", "--stop-time", "2", "--param", STALL[1]),
        *("--out", str(f.out / "s.csv"), *f.dask(), *f.fmus()),
    ],
    (0, "sensitivity"): lambda f: [
        *("sensitivity", "--pedal", "0.75", *MORRIS, "--stop-time", "9", *f.dask(), *f.fmus()),
    ],
    (0, "tune"): _tune,
    (1, "tune"): lambda f: _tune(f, faulty=True),
    (1, "simulate"): lambda f: [
        *("simulate", "--pedal", "0.5", "--stop-time", "1", "--no-plots"),
        *("--out", str(f.out), *f.fmus(faulty=True)),
    ],
    (1, "identify"): lambda f: ["identify", "--out", str(f.out), *f.fmus(faulty=True)],
    (1, "compare"): lambda f: [
        *("compare", *ONE_CASE, "--pedal", "0.5", "--stop-time", "1"),
        *("--out", str(f.out), *f.fmus(faulty=True)),
    ],
    (1, "sweep"): lambda f: [
        *("sweep", "--pedal", "0.3", "0.5", "--stop-time", "1", "--out", str(f.out / "s.csv")),
        *f.dask(local=True),
        *f.fmus(faulty=True),
    ],
    (1, "sensitivity"): lambda f: [
        *("sensitivity", "--pedal", "0.5", *MORRIS, "--stop-time", "1", *f.dask(local=True)),
        *f.fmus(faulty=True),
    ],
    (2, "table"): lambda f: ["table", "--format", "xml"],
    (2, "host-env"): lambda f: ["host-env", "--shell", "fish"],
    (2, "build-fmus"): lambda f: ["build-fmus", "--fmi", "4"],
    (2, "simulate"): lambda f: ["simulate", "--pedal", "2", *f.fmus()],
    (2, "export-ssp"): lambda f: ["export-ssp", "--out", "s.ssp", "--pedal", "2", *f.fmus()],
    (2, "export-fmu"): lambda f: ["export-fmu", "--out", "s.fmu", "--pedal", "-1", *f.fmus()],
    (2, "export-pedal-fmu"): lambda f: _pedal_fmu(f, "1.5"),
    (2, "identify"): lambda f: ["identify", "--pedal", "1.5", *f.fmus()],
    (2, "compare"): lambda f: ["compare", "--drawbar", "0", *f.fmus()],
    (2, "sweep"): lambda f: ["sweep", "--param", "plant.vehicle_mas=1:2:3", *f.fmus()],
    (2, "sensitivity"): lambda f: ["sensitivity", "--samples", "0", *f.fmus()],
    (2, "tune"): lambda f: ["tune", "--strategy", "pi", "--trials", "0", "--out", str(f.out)],
}
"""The case of each (status, command) but 130 (a Ctrl-C while ``hmcvt`` imports). Statuses 0
and 2 run in this process; 1 in an ``hmcvt`` process: the faulty plant's modules have the
names of the good one's, which this process (and the test cluster's workers) has loaded."""


def test_the_readme_table_and_these_cases_name_the_same_statuses():
    interrupted = {(130, command) for command in _commands()}
    assert _claims() == set(RUNS) | interrupted


@pytest.fixture(scope="module")
def faulty_dir(built_fmus, tmp_path_factory) -> Path:
    """The FMUs, the plant's model refusing every 5 ms step (a valid FMU whose runs fail)."""
    folder = tmp_path_factory.mktemp("faulty")
    for fmu in built_fmus.values():
        shutil.copy(fmu, folder)
    limit = b'600.0, "s", "largest step accepted'  # numerics_max_communication_step
    edit_zip(
        built_fmus["HmcvtPlant"],
        folder / "HmcvtPlant.fmu",
        {"resources/*/hmcvt_plant/params.py": lambda b: b.replace(limit, b"0.001" + limit[5:])},
    )
    return folder


@pytest.mark.parametrize(("status", "command"), sorted(_claims()))
def test_each_command_ends_with_each_status_of_the_readme_table(
    capsys, monkeypatch, built_fmus, faulty_dir, dask_cluster, tmp_path, status, command
):
    folders = Folders(built_fmus["HmcvtPlant"].parent, faulty_dir, dask_cluster, tmp_path / "o")
    folders.out.mkdir()
    if (status, command) == (130, "host-env"):
        # it loads no numpy and ends in milliseconds: no moment to aim at from outside, so
        # the Ctrl-C comes while it runs
        def interrupted() -> dict[str, str]:
            signal.pthread_kill(threading.get_ident(), signal.SIGINT)
            return {}

        monkeypatch.setattr("fmus.host_env.host_environment", interrupted)
        assert main(["host-env"]) == 130
        assert capsys.readouterr().err.splitlines() == ["hmcvt host-env: interrupted"]
        return
    if status in (1, 130):
        argv = RUNS[status, command](folders) if status == 1 else [command, "--out", "x"]
        run = HmcvtProcess(argv, tmp_path)
        if status == 130:
            assert run.wait_for(run.importing)
            run.ctrl_c()
        assert run.finish() == status, run.err
        if status == 130:
            assert run.err == [f"hmcvt {command}: interrupted"]
        else:
            assert "exceeds numerics_max_communication_step = 0.001 s" in "\n".join(run.err)
            assert not any("Traceback" in line for line in run.err), run.err
        return
    try:
        got = main(RUNS[status, command](folders))
    except SystemExit as exit_:  # argparse's refusals
        got = exit_.code
    err = capsys.readouterr().err
    assert got == status, err
    assert "Traceback" not in err
    if status == 2:
        assert err.startswith(f"hmcvt {command}: error: ") and err.count("\n") == 1, err
