"""``hmcvt`` under bad input: one line ``hmcvt <cmd>: error: ...``, exit status 2, nothing written.

The cases the other CLI tests (test_cli.py, test_cli_outputs.py, test_identify_cli.py,
test_overrides.py) leave out: malformed ``.ssp`` archives, broken FMUs (refused before any of
their code is loaded) on every command that takes them, also inside an ``.ssp``, an output
path under a regular file (unwritable also for root, unlike a chmod), unknown option values,
ragged and dangling CSV files, non-finite and mistyped ``--set`` values on every command that
takes them.
"""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from zip_archives import edit_zip, make_zip

from cosim.cli.main import main
from cosim.study.strategies import strategies

#: argparse's refusal of an unknown strategy names the registry's (fuzzy_ctrl.strategies)
STRATEGY_CHOICES = f"(choose from {', '.join(repr(name) for name in strategies())})"


def _fails(capsys, argv: list[str], *names: str) -> str:
    """Run `argv`; check exit status 2 and one error line naming `names`; return it."""
    try:
        status = main(argv)
    except SystemExit as exit_:  # argparse's own refusals
        status = exit_.code
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.startswith(f"hmcvt {argv[0]}: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and all(n in err for n in names), err
    return err


def _listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


# -- malformed archives -----------------------------------------------------------------------
def _write_archive(path: Path, kind: str) -> None:
    if kind == "not a zip":
        path.write_text("SystemStructure.ssd, honestly")
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "truncated":
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", "<a/>" * 5000)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    else:
        with zipfile.ZipFile(path, "w") as zf:
            if kind == "no SystemStructure.ssd":
                zf.writestr("resources/readme.txt", "no system here")
            else:  # bad XML
                zf.writestr("SystemStructure.ssd", "<ssd:SystemStructureDescription <<")


ARCHIVES = {
    "not a zip": "is not a readable zip archive",
    "empty": "is not a readable zip archive",
    "truncated": "is not a readable zip archive",
    "no SystemStructure.ssd": "has no SystemStructure.ssd at its top level",
    "bad XML": "broken.ssp: SystemStructure.ssd is not well-formed XML",
}


@pytest.mark.parametrize("kind", ARCHIVES)
def test_simulate_ssp_malformed_archive_exits_2_and_writes_nothing(capsys, tmp_path, kind):
    archive = tmp_path / "broken.ssp"
    _write_archive(archive, kind)
    out = tmp_path / "out"
    err = _fails(capsys, ["simulate", "--ssp", str(archive), "--out", str(out)], ARCHIVES[kind])
    assert "broken.ssp" in err and "hmcvt_ssp_" not in err  # the user's file, not a temporary
    assert not out.exists() and _listing(tmp_path) == ["broken.ssp"]


@pytest.fixture(scope="module")
def fmu_dir(built_fmus) -> Path:
    return Path(built_fmus["HmcvtPlant"]).parent


# -- broken FMUs --------------------------------------------------------------------------------
LIBRARY = "binaries/linux64/HmcvtPlant.so"
BROKEN = {
    "truncated library": f"{LIBRARY} is truncated or damaged",
    "garbage library": f"{LIBRARY} is not an ELF shared library",
    "FMI 3.0 library": f"{LIBRARY} does not export fmi2Instantiate, fmi2DoStep",
    "another model's library": "binaries/linux64/ holds FuzzyStartController.so",
    "no library for this platform": f"no {LIBRARY} (the library of modelIdentifier",
    "not a zip": "not a valid FMI 2.0 or 3.0 FMU (File is not a zip file)",
    "no modelDescription.xml": "There is no item named 'modelDescription.xml'",
}


def _break(kind: str, good: Path, target: Path, fmi3_library: bytes) -> None:
    if kind == "not a zip":  # a download cut short
        target.write_bytes(good.read_bytes()[:4096])
    elif kind == "no modelDescription.xml":
        make_zip(target, {"readme.txt": b"an archive, not an FMU"})
    else:
        library = {
            "truncated library": lambda b: b[: len(b) // 2],
            "garbage library": lambda b: bytes(len(b)),
            "FMI 3.0 library": lambda b: fmi3_library,
        }.get(kind, lambda b: None)
        add = {"binaries/linux64/FuzzyStartController.so": b""}
        edit_zip(good, target, {LIBRARY: library}, add if kind == "another model's library" else {})


@pytest.fixture(scope="module")
def broken(fmu_dir, built_fmus3, tmp_path_factory) -> dict[str, Path]:
    """Kind -> a copy of the FMU folder whose HmcvtPlant.fmu is broken that way."""
    with zipfile.ZipFile(built_fmus3["HmcvtPlant"]) as fmu3:
        fmi3_library = fmu3.read("binaries/x86_64-linux/HmcvtPlant.so")
    folders = {}
    for k, kind in enumerate(BROKEN):
        folders[kind] = folder = tmp_path_factory.mktemp(f"broken{k}")
        for fmu in fmu_dir.glob("*.fmu"):
            shutil.copy(fmu, folder)
        _break(kind, fmu_dir / "HmcvtPlant.fmu", folder / "HmcvtPlant.fmu", fmi3_library)
    return folders


def _fmu_commands(fmus: Path, out: Path) -> dict[str, list[str]]:
    dirs, short = ["--fmu-dir", str(fmus)], ["--stop-time", "0.1"]
    return {
        "simulate": ["simulate", "--pedal", "0.5", *short, "--out", str(out / "r"), *dirs],
        "export-ssp": ["export-ssp", "--out", str(out / "study.ssp"), *dirs],
        "export-fmu": ["export-fmu", "--out", str(out / "start.fmu"), *dirs],
        "sweep": ["sweep", "--pedal", "0.5", *short, "--out", str(out / "sweep.csv"), *dirs],
        "sensitivity": [
            *("sensitivity", "--param", "plant.vehicle_mass=5000:7000", "--samples", "2"),
            *("--method", "morris", "--out", str(out / "runs.csv"), *short, *dirs),
        ],
        "identify": ["identify", "--out", str(out / "i"), *dirs],
    }


@pytest.mark.integration
def test_truncated_library_is_one_line_not_a_bus_error(broken, tmp_path):
    """The process itself: a library the loader maps would die of SIGBUS (exit 135)."""
    argv = _fmu_commands(broken["truncated library"], tmp_path)["simulate"]
    done = subprocess.run(
        [sys.executable, "-m", "cosim", *argv], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and BROKEN["truncated library"] in done.stderr


@pytest.mark.integration
@pytest.mark.parametrize("kind", BROKEN)
@pytest.mark.parametrize("command", _fmu_commands(Path(), Path()))
def test_broken_fmu_exits_2_on_every_command_before_loading_it(
    capsys, broken, tmp_path, command, kind
):
    plant = broken[kind] / "HmcvtPlant.fmu"
    _fails(capsys, _fmu_commands(broken[kind], tmp_path)[command], f"{plant}: ", BROKEN[kind])
    assert _listing(tmp_path) == []


@pytest.mark.integration
@pytest.mark.parametrize("kind", ["truncated library", "not a zip"])
def test_ssp_with_a_broken_fmu_inside_exits_2_naming_the_archive(
    capsys, fmu_dir, broken, tmp_path, kind
):
    good = tmp_path / "good.ssp"
    assert main(["export-ssp", "--out", str(good), "--fmu-dir", str(fmu_dir)]) == 0
    inside = (broken[kind] / "HmcvtPlant.fmu").read_bytes()
    bad = edit_zip(good, tmp_path / "bad.ssp", {"resources/HmcvtPlant.fmu": lambda b: inside})
    capsys.readouterr()
    argv = ["simulate", "--ssp", str(bad), "--out", str(tmp_path / "r")]
    err = _fails(capsys, argv, f"{bad}: resources/HmcvtPlant.fmu: ", BROKEN[kind])
    assert "hmcvt_ssp_" not in err and not (tmp_path / "r").exists()


# -- an output path under a regular file --------------------------------------------------------


def _outputs(fmu_dir: Path, blocker: Path) -> dict[str, list[str]]:
    fmus = ["--fmu-dir", str(fmu_dir)]
    short = ["--stop-time", "0.1"]
    return {
        "table": ["table", "--out", str(blocker / "table.txt")],
        "build-fmus": ["build-fmus", "--out", str(blocker / "fmus")],
        "simulate": ["simulate", "--pedal", "0.5", *short, "--out", str(blocker / "r"), *fmus],
        "export-ssp": ["export-ssp", "--out", str(blocker / "study.ssp"), *fmus],
        "export-fmu": ["export-fmu", "--out", str(blocker / "start.fmu"), *fmus],
        "compare": [
            "compare",
            "--pedal",
            "0.5",
            "--drawbar",
            "1",
            "--mass",
            "1",
            *short,
            *fmus,
            "--out",
            str(blocker / "cmp"),
        ],
    }


@pytest.mark.integration
@pytest.mark.parametrize(
    "command", ["table", "build-fmus", "simulate", "export-ssp", "export-fmu", "compare"]
)
def test_output_under_a_regular_file_exits_2_before_any_work(capsys, fmu_dir, tmp_path, command):
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    argv = _outputs(fmu_dir, blocker)[command]
    _fails(capsys, argv, "a_file")
    assert _listing(tmp_path) == ["a_file"] and blocker.read_text() == "in the way"


# -- unknown option values ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "allowed"),
    [
        (["simulate", "--algorithm", "newton"], "(choose from 'gauss-seidel', 'jacobi')"),
        (["simulate", "--strategy", "bangbang"], STRATEGY_CHOICES),
        (["simulate", "--fmi", "4"], "(choose from 2, 3)"),
        (["export-ssp", "--out", "x.ssp", "--fmi", "1"], "(choose from 2, 3)"),
        (["build-fmus", "--fmi", "4"], "(choose from 2, 3)"),
        (["table", "--format", "xml"], "(choose from 'text', 'csv', 'fis', 'fcl')"),
        (["table", "--centroid", "middle"], "(choose from 'exact', 'discrete')"),
        (["identify", "--bench", "loose"], "(choose from 'held', 'free')"),
        (["compare", "--strategy", strategies()[0], "magic"], STRATEGY_CHOICES),
        (
            ["export-fmu", "--out", "x.fmu", "--step", "fast"],
            "a step in seconds or 'coupling', got 'fast'",
        ),
    ],
)
def test_unknown_option_value_is_one_line_naming_the_choices(capsys, argv, allowed):
    err = _fails(capsys, argv, allowed, f"see hmcvt {argv[0]} --help")
    assert "usage:" not in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["compare", "--held-out", "2"], "held-out scenarios must be an integer >= 3, got 2"),
        (["compare", "--held-out", "9", "--mass", "1.1"], "--mass sets the grid; --held-out"),
        (["compare", "--workers", "2"], "--workers needs --held-out N"),
        (["compare", "--held-out", "9", "--tuned", "nowhere.txt"], "nowhere.txt: cannot be read"),
    ],
)
def test_compare_held_out_refusals_name_the_value(capsys, argv, message):
    _fails(capsys, argv, message)


# -- data and parameter files -------------------------------------------------------------------
def _step_csv(path: Path, edit=None) -> Path:
    lines = ["t,u,y"] + [f"{0.01 * k:.2f},{float(k >= 10)},0.0" for k in range(40)]
    if edit is not None:
        edit(lines)
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    ("case", "message"),
    [
        ("ragged", "bad.csv: line 6 has 4 fields, the header has 3"),
        ("short row", "bad.csv: line 7 has 2 fields, the header has 3"),
        ("dangling link", "bad.csv: no such file"),
    ],
)
def test_identify_data_ragged_or_dangling_csv_exits_2(capsys, tmp_path, case, message):
    good = _step_csv(tmp_path / "good.csv")
    bad = tmp_path / "bad.csv"
    if case == "dangling link":  # unreadable also for root (a chmod is not)
        os.symlink(tmp_path / "gone" / "data.csv", bad)
    else:
        edit = {"ragged": lambda ls: ls.__setitem__(5, ls[5] + ",7")}.get(case)
        _step_csv(bad, edit or (lambda ls: ls.__setitem__(6, "0.05,1")))
    argv = ["identify", "--data", str(bad), "--data", str(good), "--time", "t", "--input", "u"]
    _fails(capsys, [*argv, "--output", "y", "--out", str(tmp_path / "out")], message)
    assert not (tmp_path / "out").exists()


def test_set_file_dangling_link_exits_2(capsys, tmp_path):
    link = tmp_path / "identified_model.txt"
    os.symlink(tmp_path / "gone.txt", link)
    _fails(capsys, ["simulate", "--set-file", str(link)], "cannot be read (no such file)")


@pytest.mark.parametrize("command", ["simulate", "export-ssp", "export-fmu", "identify"])
@pytest.mark.parametrize(
    ("item", "message"),
    [
        (
            "plant.vehicle_mass=nan",
            "vehicle_mass must be a finite number within (0, inf) [kg], got nan",
        ),
        (
            "plant.vehicle_mass=-inf",
            "vehicle_mass must be a finite number within (0, inf) [kg], got -inf",
        ),
        ("plant.plant_model=1.5", "plant.plant_model takes an integer [1], got '1.5'"),
        ("plant.vehicle_mass=", "--set takes COMPONENT.VARIABLE=VALUE, got 'plant.vehicle_mass='"),
    ],
)
def test_bad_set_value_exits_2_on_every_command(capsys, tmp_path, command, item, message):
    argv = {
        "simulate": ["simulate", "--out", str(tmp_path / "r")],
        "export-ssp": ["export-ssp", "--out", str(tmp_path / "s.ssp")],
        "export-fmu": ["export-fmu", "--out", str(tmp_path / "s.fmu")],
        "identify": ["identify", "--out", str(tmp_path / "i")],
    }[command]
    _fails(capsys, [*argv, "--fmu-dir", str(tmp_path / "no_fmus"), "--set", item], message)
    assert _listing(tmp_path) == []
