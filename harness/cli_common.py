"""Command-line pieces every subcommand shares: the default FMU, the one-line usage error, and
parsers for option values (number lists, --set overrides, output paths).

Every check here raises UsageError, which `cli.main` reports as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import io
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .vehicles.contract import speed_problem

if TYPE_CHECKING:
    from .road.geometry import RoadGeometry

BUILD = Path(__file__).resolve().parent.parent / "build"
DEFAULT_FMU = BUILD / "Truck9DoF.fmu"
NATIVE_FMU = BUILD / "Truck9DoFNative.fmu"


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit code 2."""


class OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line on stderr and exit code 2 (no usage dump)."""

    def error(self, message: str):
        self.exit(2, f"error: {self.prog}: {message}\n")


def positive_int(text: str) -> int:
    """argparse type: a whole number >= 1 (worker counts)."""
    return _whole_number(text, minimum=1)


def non_negative_int(text: str) -> int:
    """argparse type: a whole number >= 0 (random seeds)."""
    return _whole_number(text, minimum=0)


def _whole_number(text: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
    return value


def help_text(text: str) -> str:
    """A docstring line as argparse help: argparse %-formats help strings, so '%' is doubled."""
    return text.replace("%", "%%")


def add_fmu_argument(
    parser: argparse.ArgumentParser, what: str = "vehicle FMU", default: Path = DEFAULT_FMU
) -> None:
    parser.add_argument("--fmu", type=Path, default=default, help=f"{what} (default: %(default)s)")


def add_vehicle_argument(parser: argparse.ArgumentParser) -> None:
    """--vehicle FILE: the vehicle file that maps a foreign FMU onto the contract."""
    parser.add_argument(
        "--vehicle",
        type=Path,
        help="vehicle file (.toml) mapping an FMU with names of its own onto the contract"
        " (default: <FMU name>.toml beside the FMU, if there is one; docs/harness.md)",
    )


def add_override_argument(parser: argparse.ArgumentParser) -> None:
    """--set NAME=VALUE, repeatable; read back with parse_overrides."""
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="FMU parameter override, in the FMU's names and units (repeatable)",
    )


def parse_overrides(items: list[str], grid_options: dict[str, str]) -> dict[str, float]:
    """--set NAME=VALUE arguments -> {FMU parameter name: SI value}.

    grid_options maps the parameters that have an option of their own (speed, crossfall) to
    that option: setting them through --set would contradict it, so it is refused.
    """
    overrides: dict[str, float] = {}
    for item in items:
        name, equals, value = (part.strip() for part in item.partition("="))
        if not (name and equals and value):
            raise UsageError(f"--set {item!r}: expected NAME=VALUE")
        if name in grid_options:
            raise UsageError(
                f"--set {item!r}: '{name}' has its own option, use {grid_options[name]}"
            )
        if name in overrides:
            raise UsageError(f"--set {name} is given twice")
        overrides[name] = _finite_number(value, f"--set {item!r}")
    return overrides


def _finite_number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError as error:
        raise UsageError(f"{where}: {text!r} is not a number") from error
    if not math.isfinite(value):
        raise UsageError(f"{where}: {text!r} is not finite")
    return value


def number_list(text: str, option: str, integers: bool = False) -> list[float]:
    """'40, 60,80' -> [40.0, 60.0, 80.0]; refuses empty lists, non-numbers and, for integers,
    fractions and negatives."""
    parts = [part.strip() for part in text.split(",")]
    if not any(parts):
        raise UsageError(f"{option}: the list is empty")
    if not all(parts):
        raise UsageError(f"{option} {text!r}: an empty item between commas")
    values = []
    for part in parts:
        value = _finite_number(part, f"{option} {text!r}")
        if integers and (value != int(value) or value < 0):
            raise UsageError(f"{option} {text!r}: {part!r} is not a whole number >= 0")
        values.append(int(value) if integers else value)
    if len(set(values)) != len(values):
        raise UsageError(f"{option} {text!r}: a value is repeated")
    return values


def speed_list(text: str, option: str = "--speeds") -> list[float]:
    """number_list of speeds [km/h], each one the harness drives at (contract.speed_problem)."""
    values = number_list(text, option)
    for value in values:
        if problem := speed_problem(value):
            raise UsageError(f"{option} {text!r}: a speed {problem}")
    return values


def output_folder(path: Path, option: str = "--out") -> Path:
    """Say why path cannot be an output folder, or return it.

    Every command follows one rule: missing folders of an output are created, but only when
    the first file is written into them (write_atomically), so a command that refuses its
    input leaves nothing behind.
    """
    if path.exists() and not path.is_dir():
        raise UsageError(f"{option} {path}: exists and is not a folder")
    existing = next(p for p in (path, *path.parents) if p.exists() or p == p.parent)
    if not existing.is_dir():
        raise UsageError(f"{option} {path}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        what = "write into it" if existing == path else f"create it in {existing}"
        read_only = os.statvfs(existing).f_flag & os.ST_RDONLY
        why = "a read-only file system" if read_only else "permission denied"
        raise UsageError(f"{option} {path}: cannot {what} ({why})")
    return path


def output_file(path: Path, option: str = "--out") -> Path:
    """output_folder for the file's folder; refuse a folder in the file's place."""
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a folder, expected a file name")
    output_folder(path.parent, option)
    return path


def existing_fmu(path: Path) -> Path:
    if not path.is_file():
        hint = " (build it with 'python build.py')" if path.parent == BUILD else ""
        raise UsageError(f"no FMU at {path}{hint}")
    return path


#: A value list that starts with a negative number (--curvatures -0.002,0) is a value, not an
#: option: argparse takes only a single negative number for one unless told so.
NEGATIVE_LIST = re.compile(r"^-\d*\.?\d+([eE][-+]?\d+)?(,.*)?$")


def take_negative_lists(parser: argparse.ArgumentParser) -> None:
    """Let the parser's options take comma lists that start with a negative number. argparse
    has no public switch for it: this sets the pattern it uses to tell a negative number from
    an option (no option of ours looks like one)."""
    parser._negative_number_matcher = NEGATIVE_LIST


def add_geometry_arguments(parser: argparse.ArgumentParser) -> None:
    """--geometry and how to read a lane out of it (OpenCRG, OpenDRIVE)."""
    parser.add_argument(
        "--geometry",
        type=Path,
        help="road geometry along the road: a geometry CSV (x,crossfall,curvature), an OpenCRG"
        " .crg or an OpenDRIVE .xodr; its crossfall adds to the set-up's",
    )
    parser.add_argument(
        "--lane-offset",
        type=float,
        default=0.0,
        help="m, + = left: the vehicle's centre from a CRG file's reference line (default 0)",
    )
    parser.add_argument("--road-id", help="the OpenDRIVE road (default: the file's only road)")
    parser.add_argument(
        "--lane", type=int, default=-1, help="the OpenDRIVE lane id (default -1: first right lane)"
    )
    parser.add_argument(
        "--track",
        type=float,
        default=2.0,
        help="m, the wheel paths' spacing read from a CRG surface (default 2.0, the generator's)",
    )


def geometry_options(args: argparse.Namespace) -> dict:
    """The read_geometry keywords the geometry options give, checked."""
    if not (math.isfinite(args.lane_offset) and abs(args.lane_offset) <= 100.0):
        raise UsageError(
            f"--lane-offset must be a number of metres within +-100, got {args.lane_offset}"
        )
    if not (math.isfinite(args.track) and 0.5 <= args.track <= 4.0):
        raise UsageError(f"--track must be 0.5-4 m (a vehicle's track), got {args.track}")
    return {
        "track_m": args.track,
        "lane_offset_m": args.lane_offset,
        "road_id": args.road_id,
        "lane_id": args.lane,
    }


def geometry_from_args(args: argparse.Namespace):
    """The RoadGeometry of --geometry, or None."""
    if args.geometry is None:
        return None
    from .road.geometry_sources import read_geometry

    return read_geometry(args.geometry, **geometry_options(args))


@dataclass(frozen=True)
class GeometryCopy:
    """--geometry as every run (on any worker) reads it: geometry-<sha256>.csv in the output
    folder, named by its content so that sweeps of other geometries into one folder keep theirs.
    It is written (`write`) only once the set-up is accepted, so that a refused one leaves
    nothing behind; until then `geometry` (the copy's content, named after the user's file)
    stands in for it."""

    path: Path  # absolute: workers read it from anywhere
    sha256: str
    text: str
    geometry: RoadGeometry

    def write(self) -> None:
        from .atomic_file import write_atomically

        write_atomically(self.path, self.text)


def stored_geometry(args: argparse.Namespace, folder: Path) -> GeometryCopy | None:
    """The copy of --geometry the runs take (not yet written), or None without one."""
    geometry = geometry_from_args(args)
    if geometry is None:
        return None
    import hashlib

    import pandas as pd

    from .road.geometry import RoadGeometry, geometry_csv_text

    text = geometry_csv_text(geometry)
    table = pd.read_csv(io.StringIO(text))  # what the runs read back, to the last digit
    columns = (table[c].to_numpy(dtype=float) for c in ("x", "crossfall", "curvature"))
    sha256 = hashlib.sha256(text.encode()).hexdigest()
    path = (Path(folder) / f"geometry-{sha256[:12]}.csv").resolve()
    return GeometryCopy(path, sha256, text, RoadGeometry(*columns, source=str(args.geometry)))
