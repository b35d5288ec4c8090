"""The study on the FMI 3.0 variants, and on a system that mixes FMI 2.0 and 3.0 FMUs.

The FMI 3.0 FMUs run the same adapters over the same libraries, so the master's recording
must be bit-identical to the FMI 2.0 study run in the same session on the same machine (the
``fmi2_study`` fixture; ``tests/cosim/study/test_study.py`` compares that with the stored
reference).
"""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.cli.main import main
from cosim.engine.master import simulate
from cosim.engine.system import PLANT
from cosim.errors import ConfigurationError
from cosim.exchange.ssp import read_ssp, simulate_ssp
from cosim.study.export import export_study_ssp
from cosim.study.locate import find_fmus
from cosim.study.runs import run_start, run_study, scenario_system
from cosim.study.settings import StudySettings

pytestmark = pytest.mark.integration


def _folder(built: dict[str, Path]) -> Path:
    folders = {Path(p).parent for p in built.values()}
    assert len(folders) == 1
    return folders.pop()


def _unequal(a: np.ndarray, b: np.ndarray) -> list[str]:
    """Names of the columns of recording `a` not bit-identical to those of `b`."""
    assert a.dtype == b.dtype
    return [name for name in a.dtype.names if not np.array_equal(a[name], b[name])]


def test_study_on_fmi3_fmus_is_bit_identical_to_fmi2(built_fmus3, fmi2_study):
    three = run_study(find_fmus(_folder(built_fmus3), fmi=3))
    pairs = zip(three, fmi2_study, strict=True)
    unequal = {r.pedal: _unequal(r.recording, two.recording) for r, two in pairs}
    assert unequal == {r.pedal: [] for r in fmi2_study}


def test_mixed_fmi2_and_fmi3_system_is_bit_identical(built_fmus, built_fmus3, fmi2_study):
    mixed = {**built_fmus, "HmcvtPlant": built_fmus3["HmcvtPlant"]}  # only the plant FMI 3
    (two,) = [r for r in fmi2_study if r.pedal == 0.5]
    assert _unequal(run_start(mixed, 0.5).recording, two.recording) == []


def test_fmi3_jacobi_equals_fmi2_jacobi(built_fmus, built_fmus3):
    settings = StudySettings(stop_time_s=5.0, algorithm="jacobi")
    two = run_start(built_fmus, 0.75, settings).recording
    three = run_start(built_fmus3, 0.75, settings).recording
    assert _unequal(two, three) == []


def test_cli_simulate_fmi3_prints_what_fmi2_prints(built_fmus, built_fmus3, tmp_path, capsys):
    common = ["simulate", "--json", "--no-plots", "--pedal", "0.75", "--stop-time", "10"]
    rows = []
    for built, fmi in ((built_fmus, "2"), (built_fmus3, "3")):
        argv = [*common, "--fmi", fmi, "--fmu-dir", str(_folder(built)), "--out", str(tmp_path)]
        assert main(argv) == 0
        rows.append(json.loads(capsys.readouterr().out))
    made = [[row.pop("provenance") for row in version] for version in rows]
    assert rows[0] == rows[1]
    assert made[0][0]["fmu_build_key"] != made[1][0]["fmu_build_key"]  # pythonfmu, pythonfmu3
    assert {**made[0][0], "fmu_build_key": None} == {**made[1][0], "fmu_build_key": None}


def test_fmus_of_both_versions_are_found_in_the_layout_of_build_fmus(
    built_fmus, built_fmus3, tmp_path, monkeypatch
):
    import shutil

    root = tmp_path / "fmus"  # as `hmcvt build-fmus --fmi 2 3` writes it
    (root / "fmi3").mkdir(parents=True)
    for built, folder in ((built_fmus, root), (built_fmus3, root / "fmi3")):
        for name, path in built.items():
            shutil.copyfile(path, folder / f"{name}.fmu")
    in_root = {name: root / f"{name}.fmu" for name in built_fmus}
    in_fmi3 = {name: root / "fmi3" / f"{name}.fmu" for name in built_fmus}
    assert find_fmus(root, 2) == find_fmus(root) == in_root
    assert find_fmus(root, 3) == find_fmus(root / "fmi3", 3) == in_fmi3
    monkeypatch.chdir(tmp_path)  # without a folder: ./fmus for FMI 2.0, ./fmus/fmi3 for 3.0
    relative = {name: path.relative_to(tmp_path) for name, path in in_fmi3.items()}
    assert find_fmus(fmi=3) == relative
    (root / "fmi3" / "PedalSource.fmu").unlink()
    with pytest.raises(ConfigurationError) as info:
        find_fmus(root, 3)
    assert info.value.problems == [
        f"FMU not found: {root / 'fmi3' / 'PedalSource.fmu'}",
        f"build them with `hmcvt build-fmus --fmi 3 --out {root}`",
    ]


def test_fmi_version_mismatch_is_a_clear_error(built_fmus, tmp_path, capsys):
    argv = ["simulate", "--fmi", "3", "--fmu-dir", str(_folder(built_fmus)), "--out", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("hmcvt simulate: error:") and "not an FMI 3.0 FMU (FMI 2.0)" in err
    with pytest.raises(ConfigurationError, match="FMI version must be one of 2, 3, got 4"):
        StudySettings(fmi_version=4)


def test_ssp_of_fmi3_fmus_round_trips_through_our_master(built_fmus3, tmp_path):
    settings = StudySettings(stop_time_s=3.0, fmi_version=3)
    path = export_study_ssp(
        tmp_path / "study3.ssp", fmu_dir=_folder(built_fmus3), settings=settings
    )
    with zipfile.ZipFile(path) as archive:
        ssd = archive.read("SystemStructure.ssd").decode()
    assert "ssc:Float64" not in ssd and "<ssc:Real" in ssd  # SSP 1.0 types
    system = read_ssp(path, tmp_path / "unpacked")
    assert system.experiment.stop_time_s == 3.0
    with zipfile.ZipFile(system.component(PLANT).fmu) as fmu:
        assert b'fmiVersion="3.0"' in fmu.read("modelDescription.xml")
    expected = simulate(scenario_system(built_fmus3, 0.5, settings))
    got = simulate_ssp(path)
    assert _unequal(got, expected) == []


def test_libcosim_refuses_an_ssp_of_fmi3_fmus(built_fmus3, tmp_path):
    # docs/fmus.md, "Which variant in which host": libcosim reads FMI 1.0 / 2.0 FMUs
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution

    settings = StudySettings(stop_time_s=1.0, fmi_version=3)
    path = export_study_ssp(
        tmp_path / "study3.ssp", fmu_dir=_folder(built_fmus3), settings=settings
    )
    with pytest.raises(AssertionError, match="Unable to create execution"):
        CosimExecution.from_ssp_file(ssp_path=str(path))
