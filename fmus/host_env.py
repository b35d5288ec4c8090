"""The environment a C host (fmusim, a plain C program) needs to run our FMUs."""

import sys
import sysconfig
from importlib.util import find_spec
from pathlib import Path

from fmus.errors import HostEnvironmentError

__all__ = ["HOST_VARIABLES", "host_environment"]

#: The variables :func:`host_environment` sets, in the order it prints them.
HOST_VARIABLES = ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")


def host_environment() -> dict[str, str]:
    """Return the environment variables a C host needs, from the running interpreter.

    The FMUs' wrappers embed CPython without linking it (docs/fmus.md): the host preloads
    this interpreter's shared libpython by its full path (a bare ``libpython3.11.so`` may
    load another installation's), finds its standard library through ``PYTHONHOME`` and
    numpy through ``PYTHONPATH`` (the folder that holds numpy).

    Returns
    -------
    dict of str to str
        ``LD_PRELOAD``, ``PYTHONHOME`` and ``PYTHONPATH``, in that order.

    Raises
    ------
    HostEnvironmentError
        Not on Linux, a Python built without ``--enable-shared``, or no numpy.
    """
    if not sys.platform.startswith("linux"):
        raise HostEnvironmentError(
            f"the host environment is for Linux, this is {sys.platform}: on Windows put the "
            "folder of python311.dll on PATH and numpy on PYTHONPATH (docs/fmus.md)"
        )
    libdir, soname = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    libpython = Path(libdir or "") / (soname or "")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libpython.is_file():
        raise HostEnvironmentError(
            f"{sys.executable} has no shared libpython (built without --enable-shared): "
            "run this command with a Python 3.11 that has one, e.g. the project's .venv"
        )
    numpy = find_spec("numpy")
    if numpy is None or not numpy.submodule_search_locations:
        raise HostEnvironmentError(f"numpy is not installed for {sys.executable}")
    home = sys.base_prefix
    if sys.base_exec_prefix != sys.base_prefix:
        home = f"{sys.base_prefix}:{sys.base_exec_prefix}"
    return {
        "LD_PRELOAD": str(libpython),
        "PYTHONHOME": home,
        "PYTHONPATH": str(Path(next(iter(numpy.submodule_search_locations))).parent),
    }
