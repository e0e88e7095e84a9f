"""Command line: `python -m harness <command>`; every command documents itself with --help."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import demo

DEFAULT_FMU = Path(__file__).resolve().parent.parent / "build" / "Truck9DoF.fmu"


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit code 2."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m harness", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    demo.add_arguments(commands.add_parser("demo", help=demo.__doc__.splitlines()[0]))
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except (UsageError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
