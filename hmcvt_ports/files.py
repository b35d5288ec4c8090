"""File helpers every layer shares: atomic writes (a new file appears whole or not at all)
and an advisory lock."""

import contextlib
import errno
import os
import secrets
from collections.abc import Callable, Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no advisory locks (held_lock then holds none)
    fcntl = None

__all__ = ["held_lock", "new_temporary", "replace_atomically"]


def new_temporary(folder: Path, prefix: str, suffix: str = "", *, directory: bool = False) -> Path:
    """Create an empty file (or folder) of a new unique name in ``folder``; return its path.

    Unlike ``tempfile.mkstemp`` / ``mkdtemp`` (mode 0600 / 0700 whatever the umask), it is
    created with mode 0666 / 0777 less the user's umask, as ``open`` and ``mkdir`` create
    files, so a file renamed into place from it has the mode the user expects (0644 / 0755
    under the usual umask 022).
    """
    for _ in range(100):
        path = folder / f"{prefix}{secrets.token_hex(6)}{suffix}"
        try:
            if directory:
                path.mkdir(0o777)
            else:
                os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return path
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(folder / prefix))


def replace_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` through ``write(temporary path)`` and rename it into place.

    The temporary file (:func:`new_temporary`: the umask's mode) is in the same folder (so
    the rename is atomic) and is removed if ``write`` fails; ``path`` is then untouched.
    """
    try:
        tmp = new_temporary(path.parent, f".{path.name}.", path.suffix)
    except OSError as err:  # name the file asked for, not the temporary one
        raise OSError(err.errno, err.strerror, str(path)) from err
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def held_lock(path: Path) -> Iterator[bool]:
    """Hold an exclusive advisory lock on `path` (created) while the block runs.

    Yields False, without waiting, when another process holds it. Where ``fcntl`` is
    missing (Windows) it yields True without locking.
    """
    if fcntl is None:
        yield True
        return
    with open(path, "a+b") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
