"""``hmcvt host-env``: the environment a C host of the FMUs needs."""

import argparse
import shlex

__all__ = ["add", "run"]


def add(subparsers: argparse._SubParsersAction) -> None:
    """Register ``hmcvt host-env``."""
    parser = subparsers.add_parser(
        "host-env",
        help="print the environment a C host (fmusim, a C program) needs for the FMUs",
        description=(
            "Print LD_PRELOAD (this Python's shared libpython, full path), PYTHONHOME and "
            "PYTHONPATH (the folder holding numpy) as NAME=VALUE lines, for a non-Python "
            "host of the FMUs, e.g. `env $(hmcvt host-env) fmusim ...` (docs/fmus.md)."
        ),
    )
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Print the host environment as shell-quoted ``NAME=VALUE`` lines."""
    from fmus.host_env import host_environment  # lazy: start-up time

    for name, value in host_environment().items():
        print(f"{name}={shlex.quote(value)}")
    return 0
