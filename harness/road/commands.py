"""`python -m harness profile` and `python -m harness road-report`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..cli_common import UsageError, non_negative_int, output_file, output_folder
from .generator import RELATIONS, RoadProfile, RoadSpec, generate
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
    measured = _measured_iri(profile, spec)  # before anything is written: it may refuse
    path = write_profile(profile, args.out)
    if args.plot:
        try:
            plot_profile(profile, args.plot)
        except OSError as error:
            raise UsageError(f"cannot write plot {args.plot}: {error.strerror or error}") from error
    print(
        f"wrote {path}: {spec.length_m:g} m + {spec.lead_in_m:g} m lead-in, design IRI"
        f" {spec.iri:g} m/km ({spec.relation}), measured left/right "
        + "/".join(f"{m:.3f}" for m in measured)
        + " m/km"
    )
    return 0


def _measured_iri(profile: RoadProfile, spec: RoadSpec) -> list[float]:
    """The IRI [m/km] of the test section's left and right tracks; a section too short for the
    golden car's 11 m set-up is refused as the argument it is."""
    _, left, right = profile.test_section()
    try:
        return [iri(track, profile.spacing_m) for track in (left, right)]
    except ValueError as error:
        raise UsageError(
            f"--length {spec.length_m:g} m: a test section too short to measure its IRI ({error})"
        ) from None


def add_report_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--seed", type=non_negative_int, default=0, help="random seed, >= 0")
    parser.set_defaults(handler=run_report)


def run_report(args: argparse.Namespace) -> int:
    for path in write_road_report(output_folder(args.out), seed=args.seed):
        print(f"wrote {path}")
    return 0
