"""Helpers writing small zip archives and edited copies of FMUs for the archive tests."""

import fnmatch
import stat
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["edit_zip", "make_zip"]


def make_zip(path: Path, members: dict[str, bytes], symlink: str | None = None) -> Path:
    """Write ``members`` (name -> bytes) and optionally a symbolic link into ``path``."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, "/etc/passwd")
    return path


def edit_zip(
    src: Path,
    dest: Path,
    edits: Mapping[str, Callable[[bytes], bytes | None]] | None = None,
    add: Mapping[str, bytes] | None = None,
) -> Path:
    """Copy the archive ``src`` to ``dest`` with members changed.

    ``edits`` maps a glob pattern of member names to a function of the member's bytes that
    returns its new bytes (None drops it); ``add`` adds members.
    """
    with zipfile.ZipFile(src) as zf:
        members = {name: zf.read(name) for name in zf.namelist()}
    for pattern, edit in (edits or {}).items():
        matched = fnmatch.filter(members, pattern)
        assert matched, f"{src} has no member {pattern!r}"
        for name in matched:
            data = edit(members.pop(name))
            if data is not None:
                members[name] = data
    return make_zip(dest, {**members, **(add or {})})
