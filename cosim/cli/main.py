"""The ``hmcvt`` command line: a thin layer over the documented Python API."""

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from cosim.errors import RunError, SweepInterrupted

__all__ = ["BAD_INPUT", "DONE", "INTERRUPTED", "RUN_FAILED", "main"]

Handler = Callable[[argparse.Namespace], int]


class UsageError(Exception):
    """A bad command-line value; reported as one line and exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors: ``hmcvt <cmd>: error: ...``, exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import PackageNotFoundError, version

    parser = _Parser(prog="hmcvt", description="HMCVT start-up co-simulation toolkit.")
    try:
        release = version("hmcvt-cosim")
    except PackageNotFoundError:  # run from a source tree that is not installed
        release = "unknown (not installed)"
    parser.add_argument("--version", action="version", version=f"hmcvt {release}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in _SUBCOMMANDS:
        add(sub)
    return parser


# Each entry adds one subparser and sets ``handler`` on it; handlers import lazily.
_SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = []


def _add_build_fmus(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt build-fmus [--fmi {2,3} ...] [--out DIR] [--update-reference]``."""
    parser = sub.add_parser(
        "build-fmus",
        help="build HmcvtPlant, FuzzyStartController and PedalSource FMUs",
        description=(
            "Build the three co-simulation FMUs: FMI 2.0 with pythonfmu (default) into "
            "--out, FMI 3.0 with pythonfmu3 into --out/fmi3/, from the same declarations "
            "(docs/fmus.md)."
        ),
    )
    parser.add_argument(
        "--fmi",
        type=int,
        nargs="+",
        choices=(2, 3),
        default=[2],
        help="FMI versions, e.g. --fmi 2 3 for both (default: 2)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("fmus"),
        help="output folder: FMI 2.0 FMUs in it, FMI 3.0 in its fmi3/ (default: fmus/)",
    )
    parser.add_argument(
        "--update-reference",
        action="store_true",
        help="regenerate fmus/reference/<Model>/ from a fresh build (review the diff)",
    )
    parser.set_defaults(handler=_build_fmus)


def _build_fmus(args: argparse.Namespace) -> int:
    from cosim.study.reference import write_closed_loop_reference
    from fmus.build import build_all
    from fmus.models import version_folder

    for k, fmi in enumerate(sorted(set(args.fmi))):
        folder = version_folder(args.out, fmi)
        update = args.update_reference and k == 0
        built = build_all(folder, update_reference=update, fmi=fmi)
        if update:  # the FMUs' own references first (build_all), then the closed loop's
            write_closed_loop_reference(built)
        for name, path in built.items():
            print(f"{name} (FMI {fmi}.0): {path}")
    return 0


_SUBCOMMANDS.append(_add_build_fmus)


def _add_table(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt table [--csv] [--format F] [--centroid C] [--out FILE]``."""
    parser = sub.add_parser(
        "table",
        help="print the fuzzy query table or write the controller as .fis / FCL",
        description=(
            "Query table of the displacement-ratio-rate controller (rows I = 0..8, "
            "columns E = -5..5, output-universe units 0..10), or its MATLAB .fis / "
            "IEC 61131-7 FCL definition."
        ),
    )
    parser.add_argument("--csv", action="store_true", help="CSV instead of an aligned table")
    parser.add_argument(
        "--format",
        choices=("text", "csv", "fis", "fcl"),
        default=None,
        help="output format (default: text, or csv with --csv)",
    )
    parser.add_argument(
        "--centroid",
        choices=("exact", "discrete"),
        default="exact",
        help="exact centroid or MATLAB's 101-point discrete centroid (default: exact)",
    )
    parser.add_argument("--out", default=None, help="write to FILE instead of stdout")
    parser.set_defaults(handler=_table)


def _table(args: argparse.Namespace) -> int:
    from fuzzy_ctrl import table_text

    if args.csv and args.format not in (None, "csv"):
        raise UsageError(f"--csv conflicts with --format {args.format}")
    text = table_text(args.format or ("csv" if args.csv else "text"), centroid=args.centroid)
    if args.out is None:
        sys.stdout.write(text)
    else:
        from hmcvt_ports.files import replace_atomically

        replace_atomically(Path(args.out), lambda path: path.write_text(text, encoding="utf-8"))
    return 0


_SUBCOMMANDS.append(_add_table)


def _add_fmu_dir(parser: argparse.ArgumentParser) -> None:
    """Add ``--fmu-dir`` (simulate, export-ssp, compare)."""
    parser.add_argument(
        "--fmu-dir",
        type=Path,
        default=None,
        help="the folder of `hmcvt build-fmus --out DIR`: the FMI 2.0 FMUs in it, FMI 3.0 in "
        "DIR/fmi3/ (default: fmus/ if it holds them, else built once into the user cache)",
    )


def _add_fmi(parser: argparse.ArgumentParser) -> None:
    """Add ``--fmi`` (simulate, export-ssp)."""
    parser.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=None,
        help="FMI version of the FMUs (default: those in --fmu-dir, else 2)",
    )


def _add_set(parser: argparse.ArgumentParser) -> None:
    """Add ``--set component.variable=value`` (simulate, export-ssp)."""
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


def _add_strategy(parser: argparse.ArgumentParser) -> None:
    """Add ``--strategy NAME`` (simulate, export-ssp): the controller's law (the registry's)."""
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


def _overrides(args: argparse.Namespace) -> dict[str, str | int]:
    """Return ``--set-file``'s, ``--strategy``'s and ``--set``'s items (later ones win).

    As ``{"component.variable": value}``.
    """
    from cosim.study.overrides import read_overrides
    from cosim.study.strategies import strategy_override

    found: dict[str, str | int] = {}
    if args.set_file is not None:
        found |= read_overrides(args.set_file)
    if getattr(args, "strategy", None) is not None:
        found |= strategy_override(args.strategy)
    for item in args.set:
        key, eq, value = item.partition("=")
        if not (eq and key.strip() and value.strip()):
            raise UsageError(f"--set takes COMPONENT.VARIABLE=VALUE, got {item!r}")
        found[key.strip()] = value.strip()
    return found


def _add_experiment(parser: argparse.ArgumentParser) -> None:
    """Add ``--stop-time`` and ``--step`` (simulate, export-ssp); defaults: StudySettings."""
    from cosim.study.settings import StudySettings

    parser.add_argument(
        "--stop-time",
        type=float,
        default=None,
        help=f"run length [s] (default: {StudySettings.stop_time_s:g})",
    )
    parser.add_argument(
        "--step",
        type=float,
        default=None,
        help="macro step = plant step [s]; must divide the controller period "
        f"(default: {StudySettings.step_size_s:g})",
    )


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt simulate [--pedal P ...] [--out DIR] [--json] ...``."""
    from cosim.engine.master import ALGORITHMS
    from cosim.study.settings import PAPER_PEDALS, StudySettings

    parser = sub.add_parser(
        "simulate",
        help="run the paper's start-up study (pedal 25/50/75 %%) and compare with the paper",
        description=(
            "Co-simulate the start at each pedal opening (PedalSource -> "
            "FuzzyStartController -> HmcvtPlant), write CSV time series and figures "
            "into --out and print start time, engine speed drop and start-quality "
            "metrics next to the paper's values. Definitions: docs/cosim.md."
        ),
    )
    parser.add_argument(
        "--pedal",
        type=float,
        nargs="+",
        default=None,
        metavar="P",
        help="pedal openings within [0, 1] (default: the paper's "
        f"{' '.join(f'{p:g}' for p in PAPER_PEDALS)})",
    )
    parser.add_argument(
        "--ssp",
        type=Path,
        default=None,
        help="run this .ssp archive (or .ssd) with our master instead of the study",
    )
    parser.add_argument(
        "--out", type=Path, default=Path("results"), help="results folder (default: results/)"
    )
    _add_fmu_dir(parser)
    _add_fmi(parser)
    parser.add_argument("--json", action="store_true", help="print a JSON list instead")
    _add_experiment(parser)
    _add_set(parser)
    _add_strategy(parser)
    parser.add_argument(
        "--algorithm",
        choices=ALGORITHMS,
        default=None,
        help=f"master algorithm (default: {StudySettings.algorithm})",
    )
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.set_defaults(handler=_simulate)


def _simulate(args: argparse.Namespace) -> int:
    if args.ssp is not None:
        return _simulate_ssp(args)
    from cosim.study.report import study_report
    from cosim.study.settings import StudySettings

    settings = StudySettings.from_options(
        stop_time_s=args.stop_time,
        step_size_s=args.step,
        algorithm=args.algorithm,
        fmi_version=args.fmi,
    )
    print(
        study_report(
            args.pedal,
            out_dir=args.out,
            fmu_dir=args.fmu_dir,
            settings=settings,
            plots=not args.no_plots,
            as_json=args.json,
            overrides=_overrides(args),
            progress=_progress if args.pedal is None or len(args.pedal) > 1 else None,
        )
    )
    return 0


def _progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _simulate_ssp(args: argparse.Namespace) -> int:
    """``hmcvt simulate --ssp FILE``: an archive with our master (``report_archive``)."""
    from cosim.study.report import report_archive

    refused = {"--pedal": args.pedal is not None, "--set": bool(args.set)}
    refused["--set-file"] = args.set_file is not None
    refused["--strategy"] = args.strategy is not None
    refused["--fmu-dir"] = args.fmu_dir is not None
    refused["--fmi"] = args.fmi is not None
    for option, given in refused.items():
        if given:
            raise UsageError(f"{option} and --ssp exclude each other (the archive fixes it)")
    print(
        report_archive(
            args.ssp,
            args.out,
            stop_time_s=args.stop_time,
            step_size_s=args.step,
            algorithm=args.algorithm,
            plots=not args.no_plots,
            as_json=args.json,
        )
    )
    return 0


_SUBCOMMANDS.append(_add_simulate)


def _add_export_ssp(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt export-ssp --out FILE.ssp [--pedal P] ...``."""
    from cosim.study.settings import EXPORT_PEDAL

    parser = sub.add_parser(
        "export-ssp",
        help="write the study's system as an SSP 1.0 archive (.ssd + FMUs)",
        description=(
            "Write SystemStructure.ssd and the three FMUs (under resources/) as one .ssp "
            "archive that libcosim, FMPy and other SSP tools open."
        ),
    )
    parser.add_argument("--out", type=Path, required=True, help="the .ssp file to write")
    parser.add_argument(
        "--pedal",
        type=float,
        default=EXPORT_PEDAL,
        help=f"pedal opening within [0, 1] (default: {EXPORT_PEDAL:g})",
    )
    _add_fmu_dir(parser)
    _add_fmi(parser)
    _add_experiment(parser)
    _add_set(parser)
    _add_strategy(parser)
    parser.set_defaults(handler=_export_ssp)


def _export_ssp(args: argparse.Namespace) -> int:
    from cosim.study.export import export_study_ssp
    from cosim.study.settings import StudySettings

    settings = StudySettings.from_options(
        stop_time_s=args.stop_time, step_size_s=args.step, fmi_version=args.fmi
    )
    path = export_study_ssp(
        args.out,
        pedal=args.pedal,
        fmu_dir=args.fmu_dir,
        settings=settings,
        overrides=_overrides(args),
    )
    print(path)
    return 0


_SUBCOMMANDS.append(_add_export_ssp)


def _add_identify(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt identify [--bench held|free] ... | --data FILE ...``."""
    from cosim.identify import BenchConditions

    parser = sub.add_parser(
        "identify",
        help="identify the model sigma_cmd -> speed ratio from step tests (paper section 3.2)",
        description=(
            "The paper's five identification steps: step tests of the plant FMU on a "
            "simulated bench (two estimation steps, one held-out validation step), or a "
            "user's CSV files with --data; pre-treatment, structure selection, estimation, "
            "checking. Prints the paper structure K / (a3 s^3 + a2 s^2 + a1 s + 1) next to "
            "eq. 9; --out writes the data, the model, a parameter file for "
            "`hmcvt simulate --set-file` and the figure. Procedure: docs/identify.md."
        ),
    )
    defaults = BenchConditions()
    parser.add_argument(
        "--bench",
        choices=("held", "free"),
        default=None,
        help=f"engine held at its governed speed by the bench, or free on its governor "
        f"(default: {defaults.engine})",
    )
    parser.add_argument(
        "--pedal",
        type=float,
        default=None,
        help=f"constant pedal opening on the bench, within [0, 1] (default: {defaults.pedal:g})",
    )
    _add_fmu_dir(parser)
    _add_set(parser)
    parser.add_argument(
        "--data",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a step test as CSV with a header line (repeatable); the last one is held out "
        "for validation unless --validation is given",
    )
    parser.add_argument(
        "--validation",
        action="append",
        default=[],
        type=Path,
        metavar="FILE",
        help="a held-out validation CSV file (repeatable; then every --data file estimates)",
    )
    parser.add_argument("--time", default=None, metavar="COL", help="time column [s] of --data")
    parser.add_argument("--input", default=None, metavar="COL", help="input column of --data")
    parser.add_argument("--output", default=None, metavar="COL", help="output column of --data")
    parser.add_argument(
        "--resample",
        type=float,
        default=None,
        metavar="S",
        help="resample --data to this interval [s] (default: only if the files are not on "
        "one uniform grid, then to the largest mean interval)",
    )
    parser.add_argument(
        "--lowpass",
        type=float,
        default=None,
        metavar="HZ",
        help="zero-phase low-pass of --data input and output [Hz] (default: none)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="write data, model, parameter file, figure here"
    )
    parser.add_argument("--json", action="store_true", help="print a JSON object instead")
    parser.set_defaults(handler=_identify)


def _identify(args: argparse.Namespace) -> int:
    from cosim.identify import BenchConditions, identify_report

    columns = {"--time": args.time, "--input": args.input, "--output": args.output}
    bench = {
        "--bench": args.bench,
        "--pedal": args.pedal,
        "--fmu-dir": args.fmu_dir,
        "--set": args.set or None,
        "--set-file": args.set_file,
    }
    data = {"--validation": args.validation or None, "--resample": args.resample}
    data |= {"--lowpass": args.lowpass, **columns}
    clash = [option for option, v in (bench if args.data else data).items() if v is not None]
    if clash:
        what = "is a bench option, not one of --data" if args.data else "needs --data FILE"
        raise UsageError(f"{clash[0]} {what}")
    missing = [option for option, v in columns.items() if v is None]
    if args.data and missing:
        raise UsageError(f"--data needs the column names {', '.join(missing)}")
    print(
        identify_report(
            conditions=BenchConditions.from_options(engine=args.bench, pedal=args.pedal),
            fmu_dir=args.fmu_dir,
            overrides=_overrides(args),
            data=args.data,
            validation=args.validation,
            columns=(args.time, args.input, args.output),
            resample_s=args.resample,
            lowpass_hz=args.lowpass,
            out_dir=args.out,
            as_json=args.json,
        )
    )
    return 0


_SUBCOMMANDS.append(_add_identify)


def _add_export_fmu(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt export-fmu --out FILE.fmu [--pedal P] ...``."""
    from cosim.study.settings import EXPORT_PEDAL

    parser = sub.add_parser(
        "export-fmu",
        help="write the study's closed loop as one FMI 2.0 FMU (FMU Container)",
        description=(
            "Write PedalSource -> FuzzyStartController -> HmcvtPlant as one FMI 2.0 "
            "co-simulation FMU (fmu-manipulation-toolbox's FMU Container, sequential at the "
            "macro step) for third-party simulators; needs hmcvt-cosim[export] "
            "(docs/fmus.md)."
        ),
    )
    parser.add_argument("--out", type=Path, required=True, help="the .fmu file to write")
    parser.add_argument(
        "--pedal",
        type=float,
        default=None,
        help=f"start value of pedal_opening within [0, 1] (default: {EXPORT_PEDAL:g})",
    )
    parser.add_argument(
        "--fmu-dir",
        type=Path,
        default=None,
        help="folder with the three FMI 2.0 FMUs (default: fmus/ if it holds them, else built "
        "once into the user cache)",
    )
    _add_experiment(parser)
    _add_set(parser)
    _add_strategy(parser)
    parser.set_defaults(handler=_export_fmu)


def _export_fmu(args: argparse.Namespace) -> int:
    from cosim.study.export import export_study_fmu
    from cosim.study.settings import StudySettings

    settings = StudySettings.from_options(stop_time_s=args.stop_time, step_size_s=args.step)
    path = export_study_fmu(
        args.out,
        pedal=args.pedal,
        fmu_dir=args.fmu_dir,
        settings=settings,
        overrides=_overrides(args),
    )
    print(path)
    return 0


_SUBCOMMANDS.append(_add_export_fmu)


def _add_host_env(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt host-env``."""
    parser = sub.add_parser(
        "host-env",
        help="print the environment a C host (fmusim, a C program) needs for the FMUs",
        description=(
            "Print LD_PRELOAD (this Python's shared libpython, full path), PYTHONHOME and "
            "PYTHONPATH (the folder holding numpy) as NAME=VALUE lines, for a non-Python "
            "host of the FMUs, e.g. `env $(hmcvt host-env) fmusim ...` (docs/fmus.md)."
        ),
    )
    parser.set_defaults(handler=_host_env)


def _host_env(args: argparse.Namespace) -> int:
    import shlex

    from fmus.host_env import host_environment

    for name, value in host_environment().items():
        print(f"{name}={shlex.quote(value)}")
    return 0


_SUBCOMMANDS.append(_add_host_env)


def _add_compare(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt compare``: fuzzy vs ramp vs PI over drawbar pull, mass and pedal."""
    from cosim.study.compare import DRAWBAR_FACTORS, MASS_FACTORS
    from cosim.study.settings import PAPER_PEDALS
    from cosim.study.strategies import strategies

    parser = sub.add_parser(
        "compare",
        help=(
            f"compare the strategies ({', '.join(strategies())}) over drawbar pull, vehicle "
            "mass, pedal"
        ),
        description=(
            "Run every strategy on every case (drawbar pull and vehicle mass relative to the "
            "defaults, pedal opening) through the FMUs; write compare.json and compare.png "
            "into --out and print the summary (docs/controller.md)."
        ),
    )
    parser.add_argument("--out", type=Path, default=Path("results/compare"))
    _add_fmu_dir(parser)
    parser.add_argument("--strategy", nargs="+", choices=strategies(), default=None)
    parser.add_argument(
        "--drawbar",
        type=float,
        nargs="+",
        default=list(DRAWBAR_FACTORS),
        help="drawbar pull factors [1] (default: %(default)s)",
    )
    parser.add_argument(
        "--mass",
        type=float,
        nargs="+",
        default=list(MASS_FACTORS),
        help="vehicle mass factors [1] (default: %(default)s)",
    )
    parser.add_argument(
        "--pedal",
        type=float,
        nargs="+",
        default=list(PAPER_PEDALS),
        help="pedal openings (default: %(default)s)",
    )
    _add_experiment(parser)
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--no-plots", action="store_true", help="skip compare.png")
    parser.set_defaults(handler=_compare)


def _compare(args: argparse.Namespace) -> int:
    from cosim.study.compare import comparison_report
    from cosim.study.settings import StudySettings

    for name, values in (("--drawbar", args.drawbar), ("--mass", args.mass)):
        bad = [v for v in values if not (v > 0 and v < 100)]
        if bad:
            raise UsageError(f"{name} factors must be within (0, 100), got {bad}")
    settings = StudySettings.from_options(stop_time_s=args.stop_time, step_size_s=args.step)
    print(
        comparison_report(
            out_dir=args.out,
            fmu_dir=args.fmu_dir,
            strategy_names=args.strategy,
            drawbar_factors=args.drawbar,
            mass_factors=args.mass,
            pedals=args.pedal,
            settings=settings,
            plots=not args.no_plots,
            as_json=args.json,
            progress=_progress,
        )
    )
    return 0


_SUBCOMMANDS.append(_add_compare)


def _add_execution(parser: argparse.ArgumentParser) -> None:
    """Add the cluster and output options of ``sweep`` and ``sensitivity``."""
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
    parser.add_argument("--resume", action="store_true", help="skip the scenarios already in --out")
    parser.add_argument("--overwrite", action="store_true", help="start --out again if it exists")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: on a terminal)"
    )
    _add_fmu_dir(parser)
    _add_experiment(parser)


def _add_param(parser: argparse.ArgumentParser, help_text: str) -> None:
    """Add ``--param NAME=SPEC`` (sweep, sensitivity)."""
    parser.add_argument("--param", action="append", default=[], metavar="NAME=SPEC", help=help_text)


def _progress_bar(args: argparse.Namespace) -> bool:
    """Whether ``sweep`` / ``sensitivity`` show a progress bar (a terminal, not --no-progress)."""
    return not args.no_progress and sys.stderr.isatty()


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt sweep [STUDY] [--pedal P ...] [--strategy S ...] [--param ...] ...``."""
    from cosim.batch.sweep import METHODS
    from cosim.study.strategies import STRATEGY_PARAMETER, strategies

    parser = sub.add_parser(
        "sweep",
        help="run a batch study (grid or Monte Carlo) of starts on a Dask cluster",
        description=(
            "Co-simulate one start per scenario (every combination of the listed values, "
            "each with --samples draws of the ranges) on dask.distributed and write one "
            "row per scenario (parameters, the metrics of `hmcvt simulate --json`, wall "
            "time, error) to --out as it finishes. docs/sweep.md."
        ),
    )
    parser.add_argument(
        "study", nargs="?", type=Path, default=None, help="TOML study file (options win)"
    )
    parser.add_argument(
        "--pedal", type=float, nargs="+", default=None, metavar="P", help="pedal openings"
    )
    parser.add_argument(
        "--strategy",
        nargs="+",
        choices=strategies(),
        default=None,
        help=f"controller strategies to compare (the dimension {STRATEGY_PARAMETER})",
    )
    _add_param(
        parser,
        "vary an FMU parameter (SI units) or the pedal: NAME=LO:HI:N grid, NAME=A,B,.. "
        "values, NAME=LO:HI range to sample, NAME=V fixed; repeatable",
    )
    parser.add_argument(
        "--samples", type=int, default=None, metavar="N", help="Monte Carlo draws of the ranges"
    )
    parser.add_argument(
        "--method",
        choices=METHODS,
        default=None,
        help="draws: independent (random) or a Latin hypercube (lhs, the default)",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the draws (default 0)")
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("results/sweep.csv"),
        help="result file, .csv or .parquet (default: results/sweep.csv)",
    )
    parser.add_argument(
        "--allow-failures",
        action="store_true",
        help="exit with status 0 even if scenarios failed (their rows hold the error)",
    )
    _add_execution(parser)
    parser.set_defaults(handler=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    from cosim.batch.sweep import SweepSpec, sweep_report

    spec = SweepSpec.from_options(
        args.study,
        pedals=args.pedal,
        strategies=args.strategy,
        params=args.param,
        samples=args.samples,
        method=args.method,
        seed=args.seed,
        stop_time_s=args.stop_time,
        step_size_s=args.step,
    )
    summary, failures = sweep_report(
        spec,
        out=args.out,
        fmu_dir=args.fmu_dir,
        resume=args.resume,
        overwrite=args.overwrite,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=_progress_bar(args),
    )
    for line in failures:
        print(f"hmcvt sweep: {line}", file=sys.stderr)
    print(summary)
    return RUN_FAILED if failures and not args.allow_failures else DONE


_SUBCOMMANDS.append(_add_sweep)


def _add_sensitivity(sub: argparse._SubParsersAction) -> None:
    """Register ``hmcvt sensitivity --param NAME=LO:HI ... --samples N [--method M] ...``."""
    from cosim.batch.sensitivity import SENSITIVITY_METHODS

    parser = sub.add_parser(
        "sensitivity",
        help="global sensitivity (Sobol, Morris) of start time, engine speed drop, peak jerk",
        description=(
            "Draw runs over the parameter ranges with SALib, co-simulate them on a Dask "
            "cluster as `hmcvt sweep` does, and print the Sobol first- and total-order "
            "indices (or Morris mu* and sigma) of the start time, the engine speed drop "
            "and the peak jerk. docs/sweep.md."
        ),
    )
    _add_param(
        parser,
        "a parameter to analyse (SI units) or the pedal: NAME=LO:HI uniform, NAME=A,B,.. "
        "a uniform choice, NAME=V fixed; repeatable",
    )
    parser.add_argument(
        "--pedal", type=float, default=None, metavar="P", help="fixed pedal opening (default 0.5)"
    )
    parser.add_argument(
        "--samples",
        type=int,
        required=True,
        metavar="N",
        help="sobol: base samples N, a power of 2 (N (D + 2) runs); morris: trajectories "
        "(N (D + 1) runs)",
    )
    parser.add_argument(
        "--method", choices=SENSITIVITY_METHODS, default="sobol", help="default: sobol"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the draws (default 0)")
    parser.add_argument("--json", action="store_true", help="print the indices as JSON")
    parser.add_argument("--plot", type=Path, default=None, help="write the bar chart (PNG)")
    parser.add_argument(
        "--out", type=Path, default=None, help="keep the runs' table (.csv or .parquet)"
    )
    _add_execution(parser)
    parser.set_defaults(handler=_sensitivity)


def _sensitivity(args: argparse.Namespace) -> int:
    from cosim.batch.scenarios import PEDAL
    from cosim.batch.sensitivity import sensitivity_report
    from cosim.batch.sweep import Dimension, parse_param
    from cosim.study.settings import StudySettings

    dimensions = [parse_param(item) for item in args.param]
    if args.pedal is not None:
        if any(d.name == PEDAL for d in dimensions):
            raise UsageError("give the pedal once: --pedal or --param pedal=...")
        dimensions.insert(0, Dimension(PEDAL, (args.pedal,)))
    text, notes = sensitivity_report(
        dimensions,
        as_json=args.json,
        plot=args.plot,
        samples=args.samples,
        method=args.method,
        seed=args.seed,
        settings=StudySettings.from_options(stop_time_s=args.stop_time, step_size_s=args.step),
        fmu_dir=args.fmu_dir,
        out=args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=_progress_bar(args),
    )
    print(text)
    for note in notes:
        print(f"hmcvt sensitivity: {note}", file=sys.stderr)
    return RUN_FAILED if notes else DONE


_SUBCOMMANDS.append(_add_sensitivity)


DONE, RUN_FAILED, BAD_INPUT, INTERRUPTED = 0, 1, 2, 130
"""The exit statuses of every command (the README's table)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hmcvt`` command line; return the exit status.

    0 done; 1 a run failed (an FMU error, a failed sweep scenario); 2 bad input or usage,
    one line; 130 interrupted (Ctrl-C at any moment, one line).
    """
    from cosim.interrupt import watching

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
                return _failure(command, err)
            print(f"{command}: interrupted", file=sys.stderr)
            return INTERRUPTED
    if ctrl_c.pressed:  # the KeyboardInterrupt was lost in a callback from C
        print(f"{command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    return status


def _failure(command: str, err: Exception) -> int:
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
