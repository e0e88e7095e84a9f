"""`python -m harness real-road --out DIR`: a vehicle over a real road given as an OpenCRG file.

Options are checked, the FMU is set up and the road read before anything is written; the speed
is checked against the road's curves before the run (limits). --help says what is written.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import pandas as pd

from ..atomic_file import write_atomically
from ..cli_common import (
    NATIVE_FMU,
    UsageError,
    add_fmu_argument,
    existing_fmu,
    output_folder,
)
from ..runs import interrupts
from ..runs.criteria import axle_groups, group_criteria, static_aggregates
from ..runs.run import (
    axle_positions_of,
    drive_section,
    finite_criteria,
    static_wheel_loads,
    vehicle_columns,
)
from ..vehicles.contract import speed_problem
from ..vehicles.fmu_runner import FmuRunner
from .limits import check_speed, check_wheels_on_road, gravity
from .report import HEADLINE, figure_text, report_text
from .results import criteria_row, finite_or_blank, steady_pieces, traces
from .road import DEMO_FILE, RealRoad, read_road, read_summary, section_x, write_demo_road

#: The dissertation's speed, every other command's default, and about the design speed of the
#: demo road's curves (R 300 m with 6 % superelevation). The ASAM hand-made samples' curves
#: (radius 35-91 m) need 35-55 km/h or less: the command names the speed a road allows.
DEFAULT_SPEED_KMH = 80.0
DEFAULT_TRACK_M = 2.0
#: The wheel paths' spacing the command reads [m]: a vehicle's track, not a slip of the units.
TRACK_RANGE_M = (0.5, 4.0)
MAX_LANE_OFFSET_M = 100.0

EPILOG = """\
Without --road the project's demo road is written first as DIR/demo_road.crg
(harness.road.opencrg.generated_curved_road: ISO 8608 IRI 2, 1.5 km along a plan with
straights, a right-hand curve R 400 m and a left-hand curve R 300 m with clothoid
transitions, the crossfall turning from the normal 2 % to 6 % into each) and read back with
the same library a user's file goes through.

The vehicle drives the wheel paths at v = lane offset +- track/2 (+ = left of the CRG
reference line) with the road's crossfall (the file's banking, or the surface's cross slope)
and curvature as its road_crossfall and road_curvature inputs, one road sample per step: at
the file's cross sections, or every 0.05 m or finer where they are farther apart (linear
between them). A speed at which the truck cannot stand in a curve is refused with the speed
it can take; so is a run in which a wheel leaves the road.

Writes into DIR: criteria.csv (one row: provenance, what was read, criteria as 'harness
drive' computes them), traces.csv (per station: u, x, crossfall, curvature, the heights of
the two wheel paths, each tyre's force), figure.png, report.md. docs/real_road.md explains
them."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--road",
        type=Path,
        help="OpenCRG file (.crg, text or binary; default: the project's demo road, written"
        f" to DIR/{DEMO_FILE} first)",
    )
    add_fmu_argument(parser, default=NATIVE_FMU)
    parser.add_argument(
        "--speed",
        type=float,
        default=DEFAULT_SPEED_KMH,
        help=f"km/h (default {DEFAULT_SPEED_KMH:g}; a sharp curve needs less: the command names"
        " the speed the road allows)",
    )
    parser.add_argument(
        "--lane-offset",
        type=float,
        default=0.0,
        help="m, + = left: the vehicle's centre from the reference line (default 0)",
    )
    parser.add_argument(
        "--track",
        type=float,
        default=DEFAULT_TRACK_M,
        help=f"m, the wheel paths' spacing (default {DEFAULT_TRACK_M:g}, the truck's track)",
    )
    parser.set_defaults(handler=run)


def _checked_options(args: argparse.Namespace) -> tuple[float, float, float]:
    """(speed [km/h], track [m], lane offset [m]) or UsageError."""
    if problem := speed_problem(args.speed):
        raise UsageError(f"--speed {problem}")
    low, high = TRACK_RANGE_M
    if not (math.isfinite(args.track) and low <= args.track <= high):
        raise UsageError(
            f"--track must be {low:g}-{high:g} m (a vehicle's track), got {args.track:g}"
        )
    if not (math.isfinite(args.lane_offset) and abs(args.lane_offset) <= MAX_LANE_OFFSET_M):
        raise UsageError(
            f"--lane-offset must be a number of metres within +-{MAX_LANE_OFFSET_M:g},"
            f" got {args.lane_offset:g}"
        )
    return float(args.speed), float(args.track), float(args.lane_offset)


def _command_line(args: argparse.Namespace) -> str:
    road = f" --road {args.road}" if args.road is not None else ""
    return (
        f"python -m harness real-road --out {args.out}{road} --fmu {args.fmu}"
        f" --speed {args.speed:g} --lane-offset {args.lane_offset:g} --track {args.track:g}"
    )


def _track_note(runner: FmuRunner, track_m: float) -> str | None:
    """Wheel paths read at another spacing than the vehicle's own track: allowed, but said."""
    defaults = runner.defaults()
    tracks = [defaults[n] for n in ("track_f", "track_r") if n in defaults]
    if tracks and any(abs(t - track_m) > 1e-3 for t in tracks):
        shown = "/".join(dict.fromkeys(f"{t:g}" for t in tracks))  # front/rear if they differ
        return f"the wheel paths are {track_m:g} m apart, the vehicle's track is {shown} m"
    return None


def _read(args: argparse.Namespace, scratch: Path, out: Path, track_m: float, offset_m: float):
    """The road: the user's file, or the demo road written into scratch (moved into the output
    folder only once the run has succeeded, so that refused input leaves nothing behind)."""
    with interrupts.loading():  # the OpenCRG library: a C extension, and a C read
        if args.road is None:
            path = write_demo_road(scratch)
            return read_road(path, track_m, offset_m, shown_as=out / DEMO_FILE), path
        if args.road.is_dir():
            raise UsageError(f"--road {args.road}: is a folder, expected an OpenCRG .crg file")
        return read_road(args.road, track_m, offset_m), None


def run(args: argparse.Namespace) -> int:
    """Check everything that can be checked before the 10-20 s run (options, FMU, road, the
    speed against the curves), drive, refuse a run with a wheel off the road, write."""
    started = time.perf_counter()
    speed_kmh, track_m, offset_m = _checked_options(args)
    out = output_folder(args.out)
    runner = FmuRunner(existing_fmu(args.fmu))
    if runner.layout.geometry_inputs is None:  # it would drive every curve as a straight road
        raise UsageError(
            f"{args.fmu} has no road_crossfall/road_curvature inputs ({runner.layout.source}):"
            " real-road drives a road's curves and crossfall; give a vehicle FMU that takes them"
        )
    setup = (speed_kmh / 3.6, 0.0, ())
    runner.check_parameters(runner.layout.fmu_parameters(*setup[:2], {}))
    static = static_aggregates(static_wheel_loads(runner, setup[0]))  # refuses first
    positions = axle_positions_of(runner, *setup)
    with tempfile.TemporaryDirectory(prefix="real_road_") as scratch:
        road, demo_path = _read(args, Path(scratch), out, track_m, offset_m)
        demo_bytes = demo_path.read_bytes() if demo_path is not None else None
    section_m = section_x(road, float(positions[-1]))
    check_speed(runner, road, speed_kmh)
    profile = road.crg.profile
    liftoff = runner.layout.liftoff
    section, result = drive_section(
        runner,
        profile.x,
        profile.left,
        profile.right,
        road.spacing_m,
        setup,
        section_m,
        (liftoff,) if liftoff else (),
        road.crg.geometry,
    )
    check_wheels_on_road(runner, road, result, speed_kmh, positions)
    groups = axle_groups(positions)
    criteria = {**finite_criteria(section, static), **group_criteria(section, groups)}
    notes = [note for note in (_track_note(runner, track_m),) if note]
    read = read_summary(road)
    provenance = {
        **{k: finite_or_blank(v) for k, v in read.items()},
        "speed_kmh": speed_kmh,
        "lane_offset_m": offset_m,
        "track_m": track_m,
        "section_start_u_m": section_m[0] + road.u_start_m,
        "section_end_u_m": section_m[1] + road.u_start_m,
        "fmu": str(args.fmu),
        "fmu_sha256": runner.sha256,
        **vehicle_columns(runner, groups),
        "normalisation": "vehicle",
        "notes": "; ".join(notes),
    }
    row = criteria_row(provenance, criteria, result.notes)
    g_m_s2 = gravity(runner)
    table = traces(road, section, setup[0], g_m_s2)
    pieces = steady_pieces(table, runner.layout.labels, float(positions[-1]))
    written = _write(out, road, demo_bytes, row, table, pieces, args, read, g_m_s2, runner)
    for key in (*(f"dlc_{t}" for t in runner.layout.labels), *HEADLINE):
        print(f"{key:10s} {row[key]:.6g}")
    for note in (*result.notes, *notes):
        print(f"note: {note}")
    for path in written:
        print(f"wrote {path}")
    print(f"done in {time.perf_counter() - started:.1f} s")
    return 0


def _write(
    out: Path,
    road: RealRoad,
    demo_bytes: bytes | None,
    row: dict,
    table: pd.DataFrame,
    pieces: pd.DataFrame,
    args: argparse.Namespace,
    read: dict,
    g_m_s2: float,
    runner: FmuRunner,
) -> list[Path]:
    """Every output, each written atomically; the demo road first, as the others name it."""
    written = []
    if demo_bytes is not None:
        written.append(write_atomically(road.file, demo_bytes))
    labels = runner.layout.labels
    written.append(
        write_atomically(out / "traces.csv", table.to_csv(index=False, float_format="%.9g"))
    )
    written.append(write_atomically(out / "criteria.csv", pd.DataFrame([row]).to_csv(index=False)))
    with interrupts.loading():  # matplotlib's C extensions
        from .figure import save_figure
    title = (
        f"{runner.path.name} on {road.file.name} at {row['speed_kmh']:g} km/h"
        f" (lane offset {row['lane_offset_m']:g} m)"
    )
    text = figure_text(read, row, labels, pieces)
    written.append(save_figure(out / "figure.png", table, labels, road.spacing_m, title, text))
    files = [p.name for p in written] + ["report.md"]
    report = report_text(_command_line(args), read, row, labels, pieces, g_m_s2, files)
    written.append(write_atomically(out / "report.md", report))
    return written
