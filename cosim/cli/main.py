"""The ``hmcvt`` command line: the parser, the ordered commands, the run of one of them."""

import argparse
import sys
from collections.abc import Sequence

from cosim.cli import (
    build_fmus,
    compare,
    export_fmu,
    export_pedal_fmu,
    export_ssp,
    host_env,
    identify,
    sensitivity,
    simulate,
    sweep,
    table,
    tune,
)
from cosim.cli.common import INTERRUPTED, Parser, failure
from cosim.errors import SweepInterrupted
from cosim.interrupt import watching

__all__ = ["COMMANDS", "main"]

COMMANDS = (
    build_fmus,
    table,
    simulate,
    export_ssp,
    identify,
    export_fmu,
    export_pedal_fmu,
    host_env,
    compare,
    sweep,
    sensitivity,
    tune,
)
"""The commands in ``hmcvt --help``'s order; each module has ``add(subparsers)`` and ``run``."""


class _Version(argparse.Action):
    """``--version``: the installed release, looked up only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str) -> None:
        super().__init__(
            option_strings,
            dest,
            nargs=0,
            default=argparse.SUPPRESS,
            help="show program's version number and exit",
        )

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: object,
        option_string: str | None = None,
    ) -> None:
        from importlib.metadata import PackageNotFoundError, version  # lazy: start-up time

        try:
            release = version("hmcvt-cosim")
        except PackageNotFoundError:  # run from a source tree that is not installed
            release = "unknown (not installed)"
        print(f"hmcvt {release}")
        parser.exit()


def _build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hmcvt", description="HMCVT start-up co-simulation toolkit.")
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hmcvt`` command line; return the exit status.

    0 done; 1 a run failed (an FMU error, a failed sweep scenario); 2 bad input or usage,
    one line; 130 interrupted (Ctrl-C at any moment, one line).
    """
    words = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith("-")]
    command = " ".join(["hmcvt", *words[:1]])  # for a Ctrl-C while the parser is built
    with watching() as ctrl_c:
        try:
            args = _build_parser().parse_args(argv)
            command = f"hmcvt {args.command}"
            status = args.handler(args)
        except SweepInterrupted as stop:
            print(f"{command}: {stop}", file=sys.stderr)
            return INTERRUPTED
        except (KeyboardInterrupt, Exception) as err:
            if not (ctrl_c.pressed or isinstance(err, KeyboardInterrupt)):
                return failure(command, err)
            print(f"{command}: interrupted", file=sys.stderr)
            return INTERRUPTED
    if ctrl_c.pressed:  # the KeyboardInterrupt was lost in a callback from C
        print(f"{command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    return status
