"""fmus.build (vendoring, CLI) and fmus.docs."""

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli.main import main
from fmus.errors import FmuBuildError
from fmus.models import MODELS
from fmus.vendor import rewrite_imports

DOC = Path(__file__).resolve().parents[2] / "docs" / "fmus.md"


def test_rewrite_imports_prefixes_project_packages_only():
    source = (
        "import math\n"
        "import numpy as np\n"
        "from hmcvt_plant.model import Plant\n"
        "import hmcvt_plant.units\n"
        "import fuzzy_ctrl.mf as mf\n"
        "from . import errors\n"
        "def f():\n"
        "    from fmus._base import (\n"
        "        Port,\n"
        "    )\n"
    )
    out = rewrite_imports(source, "v_1", "x.py")
    assert "import math\nimport numpy as np\n" in out
    assert "from v_1.hmcvt_plant.model import Plant\n" in out
    assert "import v_1.hmcvt_plant.units; from v_1 import hmcvt_plant\n" in out
    assert "import v_1.fuzzy_ctrl.mf as mf\n" in out
    assert "from . import errors\n" in out
    assert "    from v_1.fmus._base import Port\n" in out


@pytest.mark.parametrize(
    "line", ["import scipy.linalg", "from matplotlib import pyplot", "import cosim"]
)
def test_rewrite_imports_refuses_non_runtime_imports(line):
    with pytest.raises(FmuBuildError, match="may import only numpy"):
        rewrite_imports(line + "\n", "v_1", "x.py")


def _fmus_in(folder: Path) -> dict[str, tuple[str, str, int]]:
    """File name -> (FMI version, modelIdentifier, mode) of the FMUs in `folder`."""
    from fmpy import read_model_description

    found = {}
    for path in sorted(folder.glob("*.fmu")):
        md = read_model_description(str(path))
        found[path.name] = (md.fmiVersion, md.coSimulation.modelIdentifier, path.stat().st_mode)
    return found


def _expected(version: str, mode: int) -> dict[str, tuple[str, str, int]]:
    return {f"{n}.fmu": (version, n, stat.S_IFREG | mode) for n in MODELS}


@pytest.mark.integration
def test_cli_build_fmus_keeps_fmi2_and_fmi3_apart_and_builds_both_in_one_call(
    tmp_path, capsys, umask
):
    from fmus.keys import build_key, source_key

    umask(0o022)
    one = tmp_path / "one"
    assert main(["build-fmus", "--out", str(one)]) == 0  # the default: FMI 2.0
    assert _fmus_in(one) == _expected("2.0", 0o644)
    before = {p.name: p.read_bytes() for p in one.glob("*.fmu")}
    assert main(["build-fmus", "--fmi", "3", "--out", str(one)]) == 0
    assert {p.name: p.read_bytes() for p in one.glob("*.fmu")} == before  # untouched
    assert _fmus_in(one / "fmi3") == _expected("3.0", 0o644)
    capsys.readouterr()
    both = tmp_path / "both"
    assert main(["build-fmus", "--fmi", "3", "2", "--out", str(both)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        *(f"{n} (FMI 2.0): {both / f'{n}.fmu'}" for n in MODELS),
        *(f"{n} (FMI 3.0): {both / 'fmi3' / f'{n}.fmu'}" for n in MODELS),
    ]
    assert _fmus_in(both) == _expected("2.0", 0o644)
    assert _fmus_in(both / "fmi3") == _expected("3.0", 0o644)
    assert sorted(p.name for p in both.iterdir()) == sorted([*before, "fmi3"])  # no leftovers
    for fmi, folder in ((2, both), (3, both / "fmi3")):
        assert {build_key(p) for p in folder.glob("*.fmu")} == {source_key(fmi)}
    with pytest.raises(SystemExit) as info:  # argparse: usage line, exit status 2
        main(["build-fmus", "--fmi", "2", "4", "--out", str(tmp_path)])
    assert info.value.code == 2 and "invalid choice: 4" in capsys.readouterr().err


@pytest.mark.integration
def test_build_fmu_honours_a_private_umask(tmp_path, umask):
    from fmus.build import build_fmu

    umask(0o077)
    fmu = build_fmu("PedalSource", tmp_path)
    assert stat.S_IMODE(fmu.stat().st_mode) == 0o600  # what the user asked for


def test_build_key_of_a_file_that_is_no_fmu_of_ours_is_none(tmp_path):
    import zipfile

    from fmus.keys import build_key

    (tmp_path / "text.fmu").write_text("not a zip")
    with zipfile.ZipFile(tmp_path / "foreign.fmu", "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription/>")
    for name in ("text.fmu", "foreign.fmu", "missing.fmu"):
        assert build_key(tmp_path / name) is None


@pytest.mark.integration
@pytest.mark.parametrize("name", list(MODELS))
def test_docs_variable_tables_are_those_of_the_built_fmus(built_fmus, name):
    from fmpy import read_model_description

    from fmus.docs import variable_table

    assert variable_table(read_model_description(str(built_fmus[name]))) in DOC.read_text()


def test_generated_doc_tables_are_current():
    from fmus.docs import update_docs

    assert update_docs(check=True) == []


def test_generated_doc_tables_report_stale_and_missing_sections(tmp_path):
    from fmus.docs import DOCS_DIR, update_docs

    for name in ("fmus.md", "conventions.md", "controller.md", "tune.md"):
        (tmp_path / name).write_text((DOCS_DIR / name).read_text())
    stale = (tmp_path / "fmus.md").read_text().replace("| `sigma_cmd` |", "| `sigma_cmd!` |")
    (tmp_path / "fmus.md").write_text(stale)
    assert update_docs(tmp_path, check=True) == [
        f"{tmp_path / 'fmus.md'}: generated sections are stale; run `python -m fmus.docs`"
    ]
    assert update_docs(tmp_path) == []
    assert (tmp_path / "fmus.md").read_text() == (DOCS_DIR / "fmus.md").read_text()
    (tmp_path / "conventions.md").write_text("no markers")
    assert len(update_docs(tmp_path, check=True)) == len(MODELS)


@pytest.mark.integration
@pytest.mark.parametrize("fmi", [2, 3])
def test_fmu_modules_load_from_their_bytecode_without_compiling(
    built_fmus, built_fmus3, tmp_path, fmi
):
    # a host extracts the FMU anew in every process: its modules must not be compiled again
    fmu = str((built_fmus if fmi == 2 else built_fmus3)["PedalSource"])
    script = f"import fmpy; fmpy.simulate_fmu({fmu!r}, stop_time=0.1)"
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    done = subprocess.run(
        [sys.executable, "-v", "-c", script], capture_output=True, text=True, env=env, check=True
    )
    loaded = re.findall(r"^# code object from '?(\S+?)'?$", done.stderr, flags=re.MULTILINE)
    from_fmu = [path for path in loaded if "/resources/" in path]
    assert len(from_fmu) >= 10  # the slave, the vendored package, pythonfmu's helpers
    assert all(path.endswith(f".{sys.implementation.cache_tag}.pyc") for path in from_fmu), [
        path for path in from_fmu if path.endswith(".py")
    ]
