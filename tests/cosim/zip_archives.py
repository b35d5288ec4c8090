"""A helper writing small zip archives for the archive and SSP tests."""

import stat
import zipfile
from pathlib import Path

__all__ = ["make_zip"]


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
