"""What several ``hmcvt`` commands share: the parser, common options, errors and statuses."""

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from cosim.errors import RunError

__all__ = [
    "BAD_INPUT",
    "DONE",
    "INTERRUPTED",
    "RUN_FAILED",
    "Parser",
    "UsageError",
    "add_cluster",
    "add_execution",
    "add_experiment",
    "add_fmi",
    "add_fmu_dir",
    "add_param",
    "add_set",
    "add_strategy",
    "add_until",
    "failure",
    "overrides",
    "progress",
    "progress_bar",
]

DONE, RUN_FAILED, BAD_INPUT, INTERRUPTED = 0, 1, 2, 130
"""The exit statuses of every command (the README's table)."""

_Options = Callable[[argparse.ArgumentParser], None]


class UsageError(Exception):
    """A bad command-line value; reported as one line and exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``hmcvt <cmd>: error: ...``, exit status 2.

    ``options`` adds the parser's arguments when it is first used (parsing, usage, help):
    a command's options, and what their help texts import, load only once it is chosen.
    """

    def __init__(self, *args: Any, options: _Options | None = None, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._options = options

    def _add_options(self) -> None:
        if self._options is not None:
            add, self._options = self._options, None
            add(self)

    def parse_known_args(
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        self._add_options()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._add_options()
        return super().format_usage()

    def format_help(self) -> str:
        self._add_options()
        return super().format_help()

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        """Parse; words no parser knows are an error of the command they follow."""
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            command = getattr(parsed, "command", None)
            prog = f"{self.prog} {command}" if command else self.prog
            message = f"unrecognized arguments: {' '.join(extras)}"
            self.exit(2, f"{prog}: error: {message} (see {prog} --help)\n")
        return parsed


def failure(command: str, err: Exception) -> int:
    """Report why a command failed; return its status (an unexpected error is re-raised)."""
    if isinstance(err, RunError):
        print(f"{command}: error: {err}", file=sys.stderr)
        return RUN_FAILED
    if isinstance(err, OSError):
        where = f"{err.filename}: " if err.filename else ""
        print(f"{command}: error: {where}{err.strerror or err}", file=sys.stderr)
        return BAD_INPUT
    if isinstance(err, UsageError | ValueError):
        print(f"{command}: error: {err}", file=sys.stderr)
        return BAD_INPUT
    raise err


def add_fmu_dir(parser: argparse.ArgumentParser) -> None:
    """Add ``--fmu-dir`` (simulate, export-ssp, identify, compare, sweep, sensitivity)."""
    parser.add_argument(
        "--fmu-dir",
        type=Path,
        default=None,
        help="the folder of `hmcvt build-fmus --out DIR`: the FMI 2.0 FMUs in it, FMI 3.0 in "
        "DIR/fmi3/ (default: fmus/ if it holds them, else built once into the user cache)",
    )


def add_fmi(parser: argparse.ArgumentParser) -> None:
    """Add ``--fmi`` (simulate, export-ssp)."""
    parser.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=None,
        help="FMI version of the FMUs (default: those in --fmu-dir, else 2)",
    )


def add_set(parser: argparse.ArgumentParser) -> None:
    """Add ``--set component.variable=value`` and ``--set-file FILE``."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="COMPONENT.VARIABLE=VALUE",
        help="set an FMU parameter, SI units (e.g. plant.vehicle_drawbar_force=29150); repeatable",
    )
    parser.add_argument(
        "--set-file",
        type=Path,
        default=None,
        metavar="FILE",
        help="read component.variable=value lines from FILE (e.g. the identified_model.txt of "
        "`hmcvt identify --out`); --set wins over it",
    )


def add_strategy(parser: argparse.ArgumentParser) -> None:
    """Add ``--strategy NAME`` (simulate, export-ssp, export-fmu): the registry's laws."""
    # lazy: start-up time (the registry loads numpy; options are added once a command is chosen)
    from cosim.study.strategies import STRATEGY_PARAMETER, default_strategy, strategies

    parser.add_argument(
        "--strategy",
        choices=strategies(),
        default=None,
        help=(
            f"the controller's law (sets {STRATEGY_PARAMETER}; default: the FMU's, "
            f"{default_strategy()})"
        ),
    )


def overrides(args: argparse.Namespace) -> dict[str, str | int]:
    """Return ``--set-file``'s, ``--strategy``'s and ``--set``'s items (later ones win).

    As ``{"component.variable": value}``.
    """
    from cosim.study.overrides import read_overrides  # lazy: start-up time

    found: dict[str, str | int] = {}
    if args.set_file is not None:
        found |= read_overrides(args.set_file)
    if getattr(args, "strategy", None) is not None:
        from cosim.study.strategies import strategy_override  # lazy: start-up time

        found |= strategy_override(args.strategy)
    for item in args.set:
        key, eq, value = item.partition("=")
        if not (eq and key.strip() and value.strip()):
            raise UsageError(f"--set takes COMPONENT.VARIABLE=VALUE, got {item!r}")
        found[key.strip()] = value.strip()
    return found


def add_experiment(parser: argparse.ArgumentParser, *, coupled: bool = False) -> None:
    """Add ``--stop-time`` and ``--step`` (``coupled``: the coupling step by default)."""
    from cosim.study.settings import COUPLING, StudySettings  # lazy: start-up time

    parser.add_argument(
        "--stop-time",
        type=float,
        default=None,
        help=f"run length [s] (default: {StudySettings.stop_time_s:g})",
    )
    default = COUPLING if coupled else f"{StudySettings.step_size_s:g}"
    parser.add_argument(
        "--step",
        type=_step,
        default=None,
        help="communication step of the plant and the pedal = the recording interval [s], "
        f"a divisor of the controller period, or {COUPLING!r}: the controller period itself "
        f"(the metrics do not depend on it; docs/cosim.md) (default: {default})",
    )


def add_until(parser: argparse.ArgumentParser, *, settled: bool = False) -> None:
    """Add ``--until`` (how each run ends; ``settled``: ``complete`` within 60 s by default)."""
    from cosim.study.settings import SETTLE_LIMIT_S, UNTIL  # lazy: start-up time

    default = f"complete, --stop-time {SETTLE_LIMIT_S:g}" if settled else "time"
    parser.add_argument(
        "--until",
        choices=UNTIL,
        default=None,
        help="end each run at the stop time (time) or as soon as its start completes "
        "(complete: the plant in HM1; --stop-time is then the limit); a stall ends every "
        f"run (default: {default})",
    )


def _step(text: str) -> float | str:
    from cosim.study.settings import COUPLING  # lazy: start-up time

    if text == COUPLING:
        return COUPLING
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"a step in seconds or {COUPLING!r}, got {text!r}"
        ) from None


def progress(line: str) -> None:
    """Print one progress line to stderr (simulate, compare)."""
    print(line, file=sys.stderr, flush=True)


def add_cluster(parser: argparse.ArgumentParser) -> None:
    """Add ``--workers`` or ``--scheduler``: where batch work runs (sweep, sensitivity, tune)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of a local Dask cluster (default: one per CPU)",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 (docs/sweep.md)",
    )


def add_execution(parser: argparse.ArgumentParser) -> None:
    """Add the cluster and output options of ``sweep`` and ``sensitivity``."""
    add_cluster(parser)
    parser.add_argument("--resume", action="store_true", help="skip the scenarios already in --out")
    parser.add_argument("--overwrite", action="store_true", help="start --out again if it exists")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: on a terminal)"
    )
    add_fmu_dir(parser)
    add_experiment(parser, coupled=True)
    add_until(parser)


def add_param(parser: argparse.ArgumentParser, help_text: str) -> None:
    """Add ``--param NAME=SPEC`` (sweep, sensitivity)."""
    parser.add_argument("--param", action="append", default=[], metavar="NAME=SPEC", help=help_text)


def progress_bar(args: argparse.Namespace) -> bool:
    """Whether ``sweep`` / ``sensitivity`` show a progress bar (a terminal, not --no-progress)."""
    return not args.no_progress and sys.stderr.isatty()
