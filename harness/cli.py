"""Command line: `python -m harness <command>`; every command documents itself with --help.

Errors are one line on stderr, never a traceback: bad input (options, files, a set-up the FMU
refuses) exits 2, a run or validation that fails exits 1, Ctrl-C exits 130 (SIGTERM 143) after
saying how many runs are stored. HARNESS_TRACEBACK=1 shows the traceback of an internal error.
"""

from __future__ import annotations

import errno
import os
import sys

from .cli_common import OneLineParser, UsageError, help_text
from .curve_study import command as curve_command
from .model_compare import command as compare_command
from .real_road import command as real_road_command
from .reference import make_reference, validate
from .reference.traces import TraceError
from .road import commands as road_commands
from .road.generator import RoadSpecError
from .road.geometry import GeometryError
from .road.profile_io import ProfileFileError
from .runs import drive, interrupts
from .runs.run import CriteriaError, RolledOverError
from .runs.sweep import SchedulerUnreachableError
from .study import commands as study_commands
from .toolchain import road_fmu, ssp, ssp_check
from .trailer_study import command as trailer_command
from .vehicles import demo
from .vehicles.archive import ArchiveError
from .vehicles.contract import ContractError
from .vehicles.fmu_runner import FmuRunError, FmuSetupError, RunInputError
from .vehicles.layout import VehicleFileError

#: Exceptions that mean "the input is wrong": exit code 2.
BAD_INPUT = (
    UsageError,
    ArchiveError,
    FileNotFoundError,
    ProfileFileError,
    RoadSpecError,
    GeometryError,
    ContractError,
    VehicleFileError,
    TraceError,
    FmuSetupError,
    RunInputError,
    SchedulerUnreachableError,
    RolledOverError,  # a speed the road's curves do not allow
)


def build_parser() -> OneLineParser:
    parser = OneLineParser(prog="python -m harness", description=help_text(__doc__))
    commands = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)

    def command(name: str, summary: str, add_arguments) -> None:
        add_arguments(
            commands.add_parser(name, help=help_text(summary), description=help_text(summary))
        )

    command("demo", demo.__doc__.splitlines()[0], demo.add_arguments)
    command(
        "profile",
        "generate a dual-track ISO 8608 road profile",
        road_commands.add_profile_arguments,
    )
    command(
        "road-report",
        "Table 2.1 and the spectra of generated roads",
        road_commands.add_report_arguments,
    )
    command(
        "reproduce",
        "the dissertation's study: tables, figures, comparison",
        study_commands.add_reproduce_arguments,
    )
    command(
        "sweep",
        "any grid of speeds, IRIs, crossfalls, seeds, overrides",
        study_commands.add_sweep_arguments,
    )
    command("drive", "a vehicle FMU over a measured profile (CSV or ERD)", drive.add_arguments)
    command(
        "road-fmu", "a road profile as an FMU without Python (RoadProfile)", road_fmu.add_arguments
    )
    command("ssp", "a road and a vehicle FMU as an SSP system for any SSP host", ssp.add_arguments)
    command(
        "ssp-check",
        "an .ssp of 'ssp' run in fmpy, libcosim and ecos, beside 'drive' on its road",
        ssp_check.add_arguments,
    )
    command(
        "compare",
        "vehicle FMUs on one grid against the last one; answers Future Work 5",
        compare_command.add_arguments,
    )
    command(
        "trailer-study",
        "Future Work 3: an N-axle vehicle beside the 4x2 truck, per axle group",
        trailer_command.add_arguments,
    )
    command(
        "curve-study",
        "Future Work 4: curves and superelevation against crossfall, the balance speed",
        curve_command.add_arguments,
    )
    command(
        "real-road",
        "a vehicle FMU over a real road from an OpenCRG file (heights, crossfall, curvature)",
        real_road_command.add_arguments,
    )
    command("validate", "check a vehicle FMU against the reference traces", validate.add_arguments)
    command(
        "make-reference", "regenerate the Exudyn reference traces", make_reference.add_arguments
    )
    command(
        "seed-spread",
        "measure the seed spread behind the IRI > 4 tolerances",
        study_commands.add_seed_spread_arguments,
    )
    return parser


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    interrupts.install()
    try:
        return args.handler(args)
    except interrupts.BatchInterrupted as stop:
        print(f"interrupted; {stop}, resume with the same command", file=sys.stderr)
        return interrupts.exit_code()
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return interrupts.exit_code()
    except BAD_INPUT as error:
        print(f"error: {_one_line(error)}", file=sys.stderr)
        return 2
    except (FmuRunError, CriteriaError) as error:
        print(f"run failed: {_one_line(error)}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # e.g. piped into `head`
        sys.stderr.close()
        return 1
    except Exception as error:
        if os.environ.get("HARNESS_TRACEBACK"):
            raise
        if isinstance(error, OSError) and error.errno in (errno.ENOSPC, errno.EDQUOT):
            print(_disk_full(error), file=sys.stderr)
            return 1
        print(
            f"internal error: {type(error).__name__}: {_one_line(error)}"
            " (HARNESS_TRACEBACK=1 shows where; please report it)",
            file=sys.stderr,
        )
        return 1


def _disk_full(error: OSError) -> str:
    """Not the input's fault, and nothing is lost (every result is written atomically)."""
    where = getattr(error, "output_path", None)
    return (
        f"error: no space left on the disk{f' of {where.parent}' if where else ''}:"
        f" {_one_line(error)}; every file written before it, stored runs among them, is intact"
        " and none is half-written (free some space and rerun the same command)"
    )
