"""fmus.build (vendoring, CLI) and fmus.docs."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.cli import main
from fmus.build import MODELS, rewrite_imports
from fmus.errors import FmuBuildError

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


@pytest.mark.integration
@pytest.mark.parametrize(("argv", "version"), [([], "2.0"), (["--fmi", "3"], "3.0")])
def test_cli_build_fmus_writes_the_three_fmus(tmp_path, capsys, argv, version):
    from fmpy import read_model_description

    assert main(["build-fmus", *argv, "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == sorted(f"{n}.fmu" for n in MODELS)
    assert {read_model_description(str(p)).fmiVersion for p in tmp_path.glob("*.fmu")} == {version}
    assert "PedalSource" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:  # argparse: usage line, exit status 2
        main(["build-fmus", "--fmi", "4", "--out", str(tmp_path)])
    assert info.value.code == 2 and "invalid choice: 4" in capsys.readouterr().err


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

    for name in ("fmus.md", "conventions.md"):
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
