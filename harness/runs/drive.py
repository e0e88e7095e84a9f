"""`python -m harness drive --road FILE`: a vehicle FMU over a measured (or saved) profile.

The profile (CSV x,left,right, ERD, or an OpenCRG surface, which brings its geometry) is fed at
its own spacing; --geometry adds crossfall and curvature along the road (geometry CSV, CRG or
OpenDRIVE) and replaces a CRG road's own. The test section runs from
x = 0 (or the first station, if the file has no lead-in) to the vehicle's length (first to
last axle) before the end, so that the last axle crosses all of it. Prints the criteria and
writes them as one CSV row; the aggregates are normalised by the vehicle's own static ones.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from ..atomic_file import write_atomically
from ..cli_common import (
    UsageError,
    add_fmu_argument,
    add_geometry_arguments,
    add_override_argument,
    add_vehicle_argument,
    existing_fmu,
    geometry_from_args,
    geometry_options,
    output_file,
    parse_overrides,
)
from ..road.generator import RoadProfile
from ..road.geometry_sources import read_road
from ..vehicles.contract import crossfall_problem, speed_problem
from ..vehicles.fmu_runner import FmuRunner
from .criteria import axle_groups, group_criteria, static_aggregates
from .run import (
    axle_positions_of,
    drive_section,
    finite_criteria,
    static_wheel_loads,
    total_crossfall_problem,
    vehicle_columns,
)

#: Parameters with an option of their own here; --set must not contradict them.
GRID_OPTIONS = {"speed": "--speed", "crossfall": "--crossfall"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--road", type=Path, required=True, help="profile file (.csv, .erd, or OpenCRG .crg)"
    )
    add_fmu_argument(parser)
    add_vehicle_argument(parser)
    parser.add_argument("--speed", type=float, default=80.0, help="km/h (0-250, default 80)")
    parser.add_argument("--crossfall", type=float, default=0.0, help="%%, + = left side lower")
    add_override_argument(parser)
    add_geometry_arguments(parser)
    parser.add_argument("--out", type=Path, help="CSV file for the criteria row")
    parser.set_defaults(handler=run)


def test_section(profile: RoadProfile, last_axle_m: float, name: str) -> tuple[float, float]:
    """From x = 0 (or the first station) to where the last axle still has road [m]."""
    start = 0.0 if profile.x[0] < 0 <= profile.x[-1] else float(profile.x[0])
    end = float(profile.x[-1]) - last_axle_m - profile.spacing_m
    if end <= start:
        raise UsageError(f"{name}: the profile is shorter than the vehicle (first to last axle)")
    return start, end


def run(args: argparse.Namespace) -> int:
    if problem := speed_problem(args.speed):
        raise UsageError(f"--speed {problem}")
    if problem := crossfall_problem(args.crossfall / 100.0):
        raise UsageError(f"--crossfall {problem}")
    overrides = parse_overrides(args.set, GRID_OPTIONS)
    out = output_file(args.out) if args.out else None
    options = geometry_options(args)
    profile, geometry = read_road(args.road, options["track_m"], options["lane_offset_m"])
    if args.geometry is not None:
        if geometry is not None:
            print(f"note: the geometry of {args.geometry} replaces the one of {args.road}")
        geometry = geometry_from_args(args)
    # a geometry that does not cover the road, or tilts it too far with --crossfall, first
    if geometry is not None and (
        problem := total_crossfall_problem(geometry, profile.x, args.crossfall / 100.0)
    ):
        raise UsageError(problem)
    runner = FmuRunner(existing_fmu(args.fmu), args.vehicle)
    setup = (args.speed / 3.6, args.crossfall / 100.0, tuple(sorted(overrides.items())))
    runner.check_parameters(runner.layout.fmu_parameters(*setup[:2], overrides))
    start, end = test_section(profile, float(axle_positions_of(runner, *setup)[-1]), str(args.road))
    loads = static_wheel_loads(runner, setup[0], overrides)  # refuses first
    static = static_aggregates(loads)
    section, result = drive_section(
        runner,
        profile.x,
        profile.left,
        profile.right,
        profile.spacing_m,
        setup,
        (start, end),
        geometry=geometry,
    )
    groups = axle_groups(axle_positions_of(runner, *setup))
    row = {
        "road": str(args.road),
        "speed_kmh": args.speed,
        "crossfall_pct": args.crossfall,
        "overrides": json.dumps(overrides, sort_keys=True),
        "section_start_m": start,
        "section_end_m": end,
        "geometry": "" if geometry is None else geometry.source,
        **finite_criteria(section, static, loads),
        **group_criteria(section, groups),
        "normalisation": "vehicle",
        "fmu_sha256": runner.sha256,
        **vehicle_columns(runner, groups),
    }
    labels = runner.layout.labels
    printed = [f"mean_{t}" for t in labels] + [f"dlc_{t}" for t in labels[::2]]
    for key in (*printed, "A4_L_p95", "A4_R_p95", "pd_A4_p95"):
        print(f"{key:10s} {row[key]:.6g}")
    if not runner.layout.gravity_tilt:
        print(f"note: {runner.layout.describe()}")
    for note in result.notes:
        print(f"note: {note}")
    if out:
        write_atomically(out, pd.DataFrame([row]).to_csv(index=False))
        print(f"wrote {out}")
    return 0
