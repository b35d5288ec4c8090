"""Stop the exit-time double release in the pinned pythonfmu wrapper binaries (Linux).

pythonfmu 0.7.0 (FMI 2.0) and pythonfmu3 0.3.4 (FMI 3.0) keep their embedded interpreter
in a static ``std::shared_ptr<PyState>``. At process exit the C++ static destructor
releases it (and finalises Python); afterwards ``_dl_fini`` runs the library destructor
``onLibraryUnload``, which calls ``finalizePythonInterpreter`` (``pyState = nullptr``) on
the destroyed ``shared_ptr``: a second release of its freed control block (valgrind:
"Invalid read of size 4 in finalizePythonInterpreter", 8 bytes inside a freed block of
128 bytes). The library is never unloaded before exit (its STB_GNU_UNIQUE symbols make it
NODELETE), so on Linux that destructor's only effect is the second release.

The patch makes both functions return at once (2 bytes: ``jmp`` -> ``ret`` in
``onLibraryUnload``, ``ret`` at the entry of ``finalizePythonInterpreter``); the static
destructor then releases the interpreter exactly once, as it already did first. Only the
pinned binaries (SHA-256 of the whole file) are patched and every replaced byte is checked
first; any other binary is left unchanged with a warning. docs/fmus.md has the
measurements.
"""

import hashlib
import shutil
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

__all__ = ["PATCHES", "WrapperPatch", "WrapperPatchWarning", "patch_fmu", "patched_binary"]

#: Linux folders of the wrapper binary in an FMU: FMI 2.0, FMI 3.0.
LINUX_BINARIES = ("binaries/linux64/", "binaries/x86_64-linux/")


class WrapperPatchWarning(UserWarning):
    """A wrapper binary is not one of the pinned ones and was left unpatched."""


@dataclass(frozen=True)
class WrapperPatch:
    """The patch of one pinned wrapper binary.

    Parameters
    ----------
    label : str
        Which package's binary it is.
    edits : tuple of (int, bytes, bytes)
        File offset, original bytes, new bytes.
    patched_sha256 : str
        SHA-256 of the patched file.
    """

    label: str
    edits: tuple[tuple[int, bytes, bytes], ...]
    patched_sha256: str


#: SHA-256 of an original wrapper binary -> its patch.
PATCHES: dict[str, WrapperPatch] = {
    "4be156a552c16f30eb4395805c59855d8d4086056d0f165442565f6c5fbac0c9": WrapperPatch(
        "pythonfmu 0.7.0 binaries/linux64/libpythonfmu-export.so",
        (
            (0x16F34, bytes.fromhex("e937dcffff"), bytes.fromhex("c390909090")),  # onLibraryUnload
            (0x2F7E4, bytes.fromhex("55"), bytes.fromhex("c3")),  # finalizePythonInterpreter
        ),
        "a28bb849e5abf35cc6fba3d4ceb9ec60d42507f8fe6dfc7896b0435972f8823e",
    ),
    "53fd71ba834c18dea2df15d7e67b3a42441e7a607757cb5ac825ff98b505b580": WrapperPatch(
        "pythonfmu3 0.3.4 binaries/x86_64-linux/libpythonfmu-export.so",
        (
            (0x16B80, bytes.fromhex("e9ebbfffff"), bytes.fromhex("c390909090")),  # onLibraryUnload
            (0x1B7C0, bytes.fromhex("53"), bytes.fromhex("c3")),  # finalizePythonInterpreter
        ),
        "538f15edf90e7db2891602da88b8789e3fc35e6fe2da420750000bca2726e3b0",
    ),
}


def patched_binary(data: bytes) -> bytes | None:
    """Return the patched wrapper binary; None if `data` is not a pinned original.

    Raises
    ------
    ValueError
        If the file has a pinned hash but a byte to replace differs (impossible unless
        the table is wrong): nothing is patched then.
    """
    patch = PATCHES.get(hashlib.sha256(data).hexdigest())
    if patch is None:
        return None
    out = bytearray(data)
    for offset, old, new in patch.edits:
        if out[offset : offset + len(old)] != old:
            raise ValueError(f"{patch.label}: unexpected bytes at {offset:#x}")
        out[offset : offset + len(new)] = new
    if hashlib.sha256(out).hexdigest() != patch.patched_sha256:
        raise ValueError(f"{patch.label}: the patched binary does not have the pinned hash")
    return bytes(out)


def patch_fmu(fmu: str | Path) -> list[str]:
    """Patch the Linux wrapper binaries inside `fmu` in place; return one note per binary.

    A binary patched already is kept; any other binary that is not one of the pinned
    originals (another pythonfmu version) is left unchanged with a
    :class:`WrapperPatchWarning`.
    """
    done = {p.patched_sha256 for p in PATCHES.values()}
    fmu, notes = Path(fmu), []
    with tempfile.TemporaryDirectory(prefix="hmcvt_patch_", dir=fmu.parent) as tmp:
        target = Path(tmp) / fmu.name
        with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(target, "w") as zout:
            for item in zin.infolist():
                data = zin.read(item)
                if item.filename.startswith(LINUX_BINARIES) and item.filename.endswith(".so"):
                    new = patched_binary(data)
                    if new is None and _sha(data) in done:
                        note = f"{fmu.name}: {item.filename} patched already"
                    elif new is None:
                        digest = hashlib.sha256(data).hexdigest()
                        note = (
                            f"{fmu.name}: {item.filename} (sha256 {digest}) is not a pinned "
                            "pythonfmu wrapper binary; left unpatched, so a host may abort at "
                            "exit (docs/fmus.md)"
                        )
                        warnings.warn(note, WrapperPatchWarning, stacklevel=2)
                    else:
                        data = new
                        note = f"{fmu.name}: {item.filename} patched (sha256 {_sha(new)})"
                    notes.append(note)
                zout.writestr(item, data)
        shutil.move(target, fmu)
    return notes


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()
