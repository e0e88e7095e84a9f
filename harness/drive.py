"""`python -m harness drive --road FILE`: a vehicle FMU over a measured (or saved) profile.

The profile (CSV x,left,right or ERD) is fed at its own spacing. The test section runs from
x = 0 (or the first station, if the file has no lead-in) to one wheelbase before the end, so
that the rear axle crosses all of it. Prints the criteria and writes them as one CSV row.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from .criteria import criteria
from .fmu_runner import FmuRunner
from .road.profile_io import ProfileFileError, read_profile
from .runs import drive_section, wheelbase_of


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .cli import DEFAULT_FMU, add_override_argument

    parser.add_argument("--road", type=Path, required=True, help="profile file (.csv or .erd)")
    parser.add_argument("--fmu", type=Path, default=DEFAULT_FMU, help="vehicle FMU")
    parser.add_argument("--speed", type=float, default=80.0, help="km/h")
    parser.add_argument("--crossfall", type=float, default=0.0, help="%%, + = left side lower")
    add_override_argument(parser)
    parser.add_argument("--out", type=Path, help="CSV file for the criteria row")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from .cli import UsageError, parse_overrides

    if not args.speed > 0:
        raise UsageError(f"--speed must be > 0 km/h, got {args.speed}")
    try:
        profile = read_profile(args.road)
    except ProfileFileError as error:
        raise UsageError(str(error)) from error
    overrides = parse_overrides(args.set)
    runner = FmuRunner(args.fmu)
    parameters = {"speed": args.speed / 3.6, "crossfall": args.crossfall / 100.0, **overrides}
    wheelbase = wheelbase_of(runner, parameters)
    start = 0.0 if profile.x[0] < 0 <= profile.x[-1] else float(profile.x[0])
    end = float(profile.x[-1]) - wheelbase - profile.spacing_m
    if end <= start:
        raise UsageError(f"{args.road}: the profile is shorter than the wheelbase")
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
        **criteria(section),
        "fmu_sha256": runner.sha256,
    }
    for key in (
        "mean_fl",
        "mean_fr",
        "mean_rl",
        "mean_rr",
        "dlc_fl",
        "dlc_rl",
        "A4_L_p95",
        "A4_R_p95",
        "pd_A4_p95",
    ):
        print(f"{key:10s} {row[key]:.6g}")
    if args.out:
        pd.DataFrame([row]).to_csv(args.out, index=False)
        print(f"wrote {args.out}")
    return 0
