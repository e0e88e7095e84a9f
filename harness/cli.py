"""Command line: `python -m harness <command>`; every command documents itself with --help."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import demo, drive, study_commands
from .reference import make_reference, validate
from .road import commands as road_commands

DEFAULT_FMU = Path(__file__).resolve().parent.parent / "build" / "Truck9DoF.fmu"


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit code 2."""


def add_override_argument(parser: argparse.ArgumentParser) -> None:
    """--set NAME=VALUE, repeatable; read back with parse_overrides."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="FMU parameter override in SI units (repeatable)",
    )


def parse_overrides(items: list[str]) -> dict[str, float]:
    """--set NAME=VALUE arguments -> {FMU parameter name: SI value}."""
    overrides = {}
    for item in items:
        name, _, value = item.partition("=")
        try:
            overrides[name.strip()] = float(value)
        except ValueError as error:
            raise UsageError(f"--set {item!r}: expected NAME=VALUE with a number") from error
    return overrides


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line on stderr and exit code 2 (no usage dump)."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m harness", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    demo.add_arguments(commands.add_parser("demo", help=demo.__doc__.splitlines()[0]))
    road_commands.add_profile_arguments(
        commands.add_parser("profile", help="generate a dual-track ISO 8608 road profile")
    )
    road_commands.add_report_arguments(
        commands.add_parser("road-report", help="Table 2.1 and the spectra of generated roads")
    )
    study_commands.add_reproduce_arguments(
        commands.add_parser(
            "reproduce", help="the dissertation's study: tables, figures, comparison"
        )
    )
    study_commands.add_sweep_arguments(
        commands.add_parser("sweep", help="any grid of speeds, IRIs, crossfalls, seeds, overrides")
    )
    drive.add_arguments(
        commands.add_parser("drive", help="a vehicle FMU over a measured profile (CSV or ERD)")
    )
    validate.add_arguments(
        commands.add_parser("validate", help="check a vehicle FMU against the reference traces")
    )
    make_reference.add_arguments(
        commands.add_parser("make-reference", help="regenerate the Exudyn reference traces")
    )
    study_commands.add_seed_spread_arguments(
        commands.add_parser(
            "seed-spread", help="measure the seed spread behind the IRI > 4 tolerances"
        )
    )
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except (UsageError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
