"""Safe extraction of untrusted zip archives (.ssp, .fmu): the project's one policy."""

from __future__ import annotations

import os
import stat
import zipfile
from pathlib import Path, PurePosixPath

from cosim.errors import ArchiveError, UnsafeArchiveError

__all__ = ["MAX_MEMBERS", "MAX_UNPACKED_BYTES", "safe_extract"]

MAX_UNPACKED_BYTES = 1 << 30
"""Default limit on the unpacked size of an untrusted archive [bytes] (1 GiB)."""
MAX_MEMBERS = 10_000
"""Default limit on the number of members of an untrusted archive."""


def safe_extract(
    archive: str | os.PathLike,
    dest: str | os.PathLike,
    *,
    max_bytes: int = MAX_UNPACKED_BYTES,
    max_members: int = MAX_MEMBERS,
) -> Path:
    """Extract an untrusted zip archive (an .ssp or .fmu) into ``dest``.

    Refused, before anything is written: absolute member paths, drive letters,
    ``..`` components, symbolic links, more than ``max_members`` members, or a
    declared unpacked size above ``max_bytes``. While extracting, the bytes actually
    written are counted too, so a member that lies about its size is stopped.

    Parameters
    ----------
    archive : str or path-like
    dest : str or path-like
        Extraction folder (created if needed).
    max_bytes : int, > 0
        Limit on the unpacked size [bytes].
    max_members : int, > 0
        Limit on the number of members.

    Returns
    -------
    Path
        ``dest``, resolved.

    Raises
    ------
    UnsafeArchiveError
        For any of the reasons above; ArchiveError if the file is not a readable zip archive.
    """
    dest = Path(dest).resolve()
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as err:
        raise ArchiveError(f"{archive} is not a readable zip archive: {err}") from err
    with zf:
        members = zf.infolist()
        if len(members) > max_members:
            raise UnsafeArchiveError(
                f"{archive}: {len(members)} members, at most {max_members} allowed"
            )
        declared = sum(m.file_size for m in members)
        if declared > max_bytes:
            raise UnsafeArchiveError(
                f"{archive} would unpack to {declared} bytes, at most {max_bytes} allowed"
            )
        targets = []
        for m in members:
            targets.append((m, _safe_target(archive, dest, m)))
        dest.mkdir(parents=True, exist_ok=True)
        written = 0
        for m, target in targets:
            if m.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(m) as src, open(target, "wb") as out:
                while chunk := src.read(1 << 20):
                    written += len(chunk)
                    if written > max_bytes:
                        raise UnsafeArchiveError(
                            f"{archive} unpacks to more than {max_bytes} bytes; refused"
                        )
                    out.write(chunk)
    return dest


def _safe_target(archive: object, dest: Path, member: zipfile.ZipInfo) -> Path:
    name = member.filename.replace("\\", "/")
    pure = PurePosixPath(name)
    mode = member.external_attr >> 16
    if stat.S_ISLNK(mode):
        raise UnsafeArchiveError(f"{archive}: member {name!r} is a symbolic link; refused")
    if pure.is_absolute() or (len(name) > 1 and name[1] == ":"):
        raise UnsafeArchiveError(f"{archive}: member {name!r} has an absolute path; refused")
    if ".." in pure.parts:
        raise UnsafeArchiveError(
            f"{archive}: member {name!r} would land outside the extraction folder; refused"
        )
    target = (dest / pure).resolve()
    if not target.is_relative_to(dest):
        raise UnsafeArchiveError(
            f"{archive}: member {name!r} would land outside the extraction folder; refused"
        )
    return target
