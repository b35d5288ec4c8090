"""Exit of processes that loaded the FMUs: the wrapper patch, C hosts, valgrind, ecos then FMPy.

pythonfmu 0.7.0 and pythonfmu3 0.3.4 release their interpreter holder twice at process exit
(``fmus/wrapper_patch.py``); the build patches the Linux wrapper binaries. These tests check
the pinned hashes, count clean exits of C hosts that return normally from ``main``, and let
valgrind (memcheck) look at the exit of a C host and of a Python process that runs the
exported ``.ssp`` in ecos and then in FMPy's SSP runner (docs/fmus.md, "Exit of a host").
"""

import hashlib
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

if not sys.platform.startswith("linux"):
    pytest.skip("the wrapper patch and the C hosts are Linux-only", allow_module_level=True)
pytest.importorskip("fmpy")
from fmpy import extract, read_model_description
from test_c_host import PLATFORM, compile_host, host_arguments, host_environment

from fmus.host_env import HOST_VARIABLES
from fmus.models import MODELS
from fmus.references import reference_inputs
from fmus.wrapper_patch import PATCHES, WrapperPatchWarning, patch_fmu, patched_binary

RUNS = 20  # normal exits counted per FMU and FMI version
STEPS = 20
H = 0.01


def _package_binary(fmi: int) -> Path:
    """The wrapper binary shipped in the installed pythonfmu / pythonfmu3 package."""
    package = __import__("pythonfmu" if fmi == 2 else "pythonfmu3")
    return (
        Path(package.__file__).parent
        / "resources"
        / "binaries"
        / PLATFORM[fmi]
        / ("libpythonfmu-export.so")
    )


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def invalid_accesses(log: str) -> list[str]:
    """Return the first line and frame of each invalid read, write or free in a memcheck log.

    The loader's own ``strncmp`` reads in ``dl-load.c`` (a known glibc false positive of
    memcheck, not this program) are left out.
    """
    found = []
    for block in re.split(r"\n==\d+== \n", log):
        lines = [re.sub(r"^==\d+== ", "", line) for line in block.splitlines()]
        head = next((x for x in lines if re.match(r"Invalid (read|write|free)", x)), None)
        frames = [x.strip() for x in lines if x.strip().startswith(("at 0x", "by 0x"))]
        if head and not any("dl-load.c" in f for f in frames):
            found.append(f"{head} {frames[0] if frames else ''}")
    return found


# -- the patch --------------------------------------------------------------------------------
@pytest.mark.parametrize("fmi", [2, 3])
def test_wrapper_patch_is_pinned_to_the_installed_binaries(fmi):
    original = _package_binary(fmi).read_bytes()
    patch = PATCHES[_sha(original)]
    new = patched_binary(original)
    assert _sha(new) == patch.patched_sha256 and len(new) == len(original)
    changed = [i for i, (a, b) in enumerate(zip(original, new, strict=True)) if a != b]
    assert len(changed) == sum(len(old) for _, old, _ in patch.edits)
    assert new[patch.edits[0][0]] == new[patch.edits[1][0]] == 0xC3  # both functions: ret
    assert patched_binary(new) is None  # a patched (or any other) binary is not touched
    assert patched_binary(original[:-1] + bytes([original[-1] ^ 1])) is None


def test_patch_fmu_leaves_an_unknown_binary_with_a_warning(tmp_path):
    fmu = tmp_path / "Other.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("binaries/linux64/Other.so", b"not a pinned wrapper")
        archive.writestr("modelDescription.xml", b"<fmiModelDescription/>")
    with pytest.warns(WrapperPatchWarning, match="left unpatched"):
        [note] = patch_fmu(fmu)
    assert "Other.so" in note
    with zipfile.ZipFile(fmu) as archive:
        assert archive.read("binaries/linux64/Other.so") == b"not a pinned wrapper"


@pytest.mark.integration
@pytest.mark.parametrize("fmi", [2, 3])
def test_built_fmus_carry_the_patched_wrapper(built_fmus, built_fmus3, fmi):
    patch = PATCHES[_sha(_package_binary(fmi).read_bytes())]
    for path in (built_fmus if fmi == 2 else built_fmus3).values():
        with zipfile.ZipFile(path) as archive:
            linux = [n for n in archive.namelist() if n.startswith(f"binaries/{PLATFORM[fmi]}/")]
            assert [_sha(archive.read(n)) for n in linux] == [patch.patched_sha256]


# -- C hosts returning normally from main -----------------------------------------------------
@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    folder = tmp_path_factory.mktemp("exit_hosts")
    return {fmi: compile_host(fmi, folder) for fmi in (2, 3)}


@pytest.fixture(scope="module")
def extracted(built_fmus, built_fmus3, tmp_path_factory):
    """(model, FMI version) -> extracted FMU folder."""
    found = {}
    for fmi, built in ((2, built_fmus), (3, built_fmus3)):
        for name, path in built.items():
            found[name, fmi] = Path(extract(str(path), str(tmp_path_factory.mktemp(name))))
    return found


def _host_command(exe: Path, unzipdir: Path, name: str) -> tuple[list[str], str]:
    """The host's arguments for STEPS steps of `name` with its reference inputs, and stdin."""
    md = read_model_description(str(unzipdir))
    vr = {v.name: str(v.valueReference) for v in md.modelVariables}
    table = reference_inputs(name)
    inputs = [] if table is None else list(table.dtype.names[1:])
    rows = [] if table is None else table[:STEPS]
    stdin = "".join(" ".join(repr(float(r[n])) for n in inputs) + "\n" for r in rows)
    first_output = vr[md.outputs[0].variable.name]
    in_vrs = ",".join(vr[n] for n in inputs) or "-"
    args = [str(exe), *host_arguments(unzipdir), repr(H), str(STEPS), in_vrs, first_output]
    return [*args, "-"], stdin


def _clean_exits(exe: Path, unzipdir: Path, name: str, runs: int) -> int:
    command, stdin = _host_command(exe, unzipdir, name)
    clean = 0
    for _ in range(runs):
        done = subprocess.run(
            command,
            input=stdin,
            capture_output=True,
            text=True,
            env=host_environment(),
            timeout=60,
            check=False,
        )
        clean += done.returncode == 0 and done.stdout.splitlines()[-1:] == ["freed"]
    return clean


@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", list(MODELS))
def test_c_host_returning_from_main_exits_cleanly(hosts, extracted, name, fmi):
    # the counts are recorded in docs/fmus.md ("Exit of a host")
    assert _clean_exits(hosts[fmi], extracted[name, fmi], name, RUNS) == RUNS


# -- valgrind ---------------------------------------------------------------------------------
def _valgrind(command: list[str], stdin: str, env: dict[str, str], log: Path) -> tuple[int, str]:
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (python3 tasks.py test installs it on Debian)")
    env = {**env, "PYTHONMALLOC": "malloc"}  # let memcheck see Python's own allocations
    done = subprocess.run(
        [valgrind, "--error-limit=no", f"--log-file={log}", *command],
        input=stdin,
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=False,
    )
    return done.returncode, done.stdout + done.stderr


def _unpatched(unzipdir: Path, fmi: int, dest: Path) -> Path:
    """A copy of an extracted FMU with the package's original (unpatched) wrapper binary."""
    copy = Path(shutil.copytree(unzipdir, dest))
    [library] = (copy / "binaries" / PLATFORM[fmi]).glob("*.so")
    shutil.copyfile(_package_binary(fmi), library)
    return copy


@pytest.mark.integration
@pytest.mark.slow
@pytest.mark.parametrize(("fmi", "patched"), [(2, True), (3, True), (2, False)])
def test_valgrind_sees_no_invalid_access_at_exit_of_a_patched_c_host(
    hosts, extracted, tmp_path, fmi, patched
):
    unzipdir = extracted["PedalSource", fmi]
    if not patched:  # the control: valgrind does see pythonfmu 0.7.0's double release
        unzipdir = _unpatched(unzipdir, fmi, tmp_path / "unpatched")
    command, stdin = _host_command(hosts[fmi], unzipdir, "PedalSource")
    status, out = _valgrind(command, stdin, host_environment(), tmp_path / "memcheck.txt")
    assert status == 0 and out.splitlines()[-1] == "freed", out[-2000:]
    found = invalid_accesses((tmp_path / "memcheck.txt").read_text())
    if patched:
        assert found == []
    else:
        assert any("finalizePythonInterpreter" in f for f in found), found


ECOS_THEN_FMPY = textwrap.dedent(
    """
    import sys
    from ecospy import EcosSimulation
    from fmpy.ssp.simulation import simulate_ssp

    ssp = sys.argv[1]
    sim = EcosSimulation(ssp_path=ssp, step_size=0.005)
    sim.init()
    sim.step_until(0.2)
    print("ecos", sim.get_real("plant::engine_speed"), flush=True)
    sim.terminate()
    del sim  # ecos unloads the FMU binaries here
    simulate_ssp(ssp, stop_time=0.2)
    print("end of script", flush=True)
    """
)


@pytest.mark.integration
@pytest.mark.slow
def test_ecos_then_fmpy_process_exits_with_a_sound_heap(built_fmus, tmp_path):
    try:
        import ecospy  # noqa: F401  (loads libecos, which needs Debian's libtbb12)
    except (ImportError, OSError) as err:
        pytest.skip(f"ecospy or libtbb12 is not installable here: {err}")
    from cosim.study.export import export_study_ssp
    from cosim.study.settings import StudySettings

    folder = Path(built_fmus["HmcvtPlant"]).parent
    ssp = export_study_ssp(
        tmp_path / "study.ssp", fmu_dir=folder, settings=StudySettings(stop_time_s=1.0)
    )
    command = [sys.executable, "-c", ECOS_THEN_FMPY, str(ssp)]
    env = {k: v for k, v in host_environment().items() if k not in HOST_VARIABLES}
    status, out = _valgrind(command, "", env, tmp_path / "memcheck.txt")
    assert status == 0 and "end of script" in out, out[-3000:]
    assert invalid_accesses((tmp_path / "memcheck.txt").read_text()) == []


@pytest.mark.integration
@pytest.mark.slow
def test_plain_python_script_running_a_start_exits_cleanly(built_fmus):
    """examples/plain_fmpy.py returning normally; docs/fmus.md records 200 runs, CI runs 3."""
    from count_exits import count_exits

    assert count_exits(Path(built_fmus["HmcvtPlant"]).parent, 3) == {"clean": 3}
