"""`python -m harness profile` and `python -m harness road-report`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..cli_common import UsageError, non_negative_int, output_file, output_folder
from .generator import RELATIONS, RoadSpec, generate
from .iri import iri
from .plots import plot_profile
from .profile_io import write_profile
from .report import write_road_report


def add_profile_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--iri", type=float, required=True, help="design IRI [m/km]")
    parser.add_argument("--length", type=float, default=1000.0, help="test section [m]")
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="random seed, >= 0 (numpy Generator)"
    )
    parser.add_argument("--spacing", type=float, default=0.01, help="sample spacing [m]")
    parser.add_argument(
        "--track-spacing", type=float, default=2.0, help="distance between the wheel paths [m]"
    )
    parser.add_argument(
        "--relation",
        choices=RELATIONS,
        default="calibrated",
        help="IRI -> G(n0): 'calibrated' (measures the design IRI) or 'source'"
        " (Eq. 7, as the dissertation; measures ~1.7 %% low)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output .csv or .erd")
    parser.add_argument("--plot", type=Path, help="optional PNG of the profile")
    parser.set_defaults(handler=run_profile)


def run_profile(args: argparse.Namespace) -> int:
    output_file(args.out)
    if args.plot:
        output_file(args.plot, "--plot")
    spec = RoadSpec(
        iri=args.iri,
        seed=args.seed,
        length_m=args.length,
        spacing_m=args.spacing,
        track_spacing_m=args.track_spacing,
        relation=args.relation,
    )
    profile = generate(spec)
    path = write_profile(profile, args.out)
    if args.plot:
        try:
            plot_profile(profile, args.plot)
        except OSError as error:
            raise UsageError(f"cannot write plot {args.plot}: {error.strerror or error}") from error
    _, left, right = profile.test_section()
    measured = [iri(t, profile.spacing_m) for t in (left, right)] if spec.spacing_m <= 0.25 else []
    print(
        f"wrote {path}: {spec.length_m:g} m + {spec.lead_in_m:g} m lead-in, design IRI"
        f" {spec.iri:g} m/km ({spec.relation}), measured left/right "
        + "/".join(f"{m:.3f}" for m in measured)
        + " m/km"
    )
    return 0


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="random seed, >= 0")
    parser.set_defaults(handler=run_report)


def run_report(args: argparse.Namespace) -> int:
    for path in write_road_report(output_folder(args.out), seed=args.seed):
        print(f"wrote {path}")
    return 0
