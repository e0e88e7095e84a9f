"""`python -m harness drive --road FILE`: a vehicle FMU over a measured (or saved) profile.

The profile (CSV x,left,right or ERD) is fed at its own spacing. The test section runs from
x = 0 (or the first station, if the file has no lead-in) to one wheelbase before the end, so
that the rear axle crosses all of it. Prints the criteria and writes them as one CSV row.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pandas as pd

from .atomic_file import write_atomically
from .cli_common import (
    UsageError,
    add_fmu_argument,
    add_override_argument,
    existing_fmu,
    output_file,
    parse_overrides,
)
from .contract import speed_problem
from .fmu_runner import FmuRunner
from .road.generator import RoadProfile
from .road.profile_io import read_profile
from .runs import drive_section, finite_criteria, wheelbase_of

#: Parameters with an option of their own here; --set must not contradict them.
GRID_OPTIONS = {"speed": "--speed", "crossfall": "--crossfall"}
PRINTED = ("mean_fl", "mean_fr", "mean_rl", "mean_rr", "dlc_fl", "dlc_rl")
PRINTED += ("A4_L_p95", "A4_R_p95", "pd_A4_p95")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--road", type=Path, required=True, help="profile file (.csv or .erd)")
    add_fmu_argument(parser)
    parser.add_argument("--speed", type=float, default=80.0, help="km/h (0-250, default 80)")
    parser.add_argument("--crossfall", type=float, default=0.0, help="%%, + = left side lower")
    add_override_argument(parser)
    parser.add_argument("--out", type=Path, help="CSV file for the criteria row")
    parser.set_defaults(handler=run)


def test_section(profile: RoadProfile, wheelbase_m: float, name: str) -> tuple[float, float]:
    """From x = 0 (or the first station) to where the rear axle still has road [m]."""
    start = 0.0 if profile.x[0] < 0 <= profile.x[-1] else float(profile.x[0])
    end = float(profile.x[-1]) - wheelbase_m - profile.spacing_m
    if end <= start:
        raise UsageError(f"{name}: the profile is shorter than the wheelbase")
    return start, end


def run(args: argparse.Namespace) -> int:
    if problem := speed_problem(args.speed):
        raise UsageError(f"--speed {problem}")
    if not math.isfinite(args.crossfall):
        raise UsageError(f"--crossfall must be a finite number, got {args.crossfall}")
    overrides = parse_overrides(args.set, GRID_OPTIONS)
    out = output_file(args.out) if args.out else None
    profile = read_profile(args.road)
    runner = FmuRunner(existing_fmu(args.fmu))
    parameters = {"speed": args.speed / 3.6, "crossfall": args.crossfall / 100.0, **overrides}
    runner.check_parameters(parameters)
    wheelbase = wheelbase_of(runner, parameters)
    start, end = test_section(profile, wheelbase, str(args.road))
    section, _ = drive_section(
        runner,
        profile.x,
        profile.left,
        profile.right,
        profile.spacing_m,
        parameters,
        wheelbase,
        (start, end),
    )
    row = {
        "road": str(args.road),
        "speed_kmh": args.speed,
        "crossfall_pct": args.crossfall,
        "overrides": json.dumps(overrides, sort_keys=True),
        "section_start_m": start,
        "section_end_m": end,
        **finite_criteria(section),
        "fmu_sha256": runner.sha256,
    }
    for key in PRINTED:
        print(f"{key:10s} {row[key]:.6g}")
    if out:
        write_atomically(out, pd.DataFrame([row]).to_csv(index=False))
        print(f"wrote {out}")
    return 0
