"""`python -m harness trailer-study`: Future Work 3, a tractor-semitrailer beside the 4x2 truck.

The dissertation's base grid (80 km/h, IRI 0.5-4 m/km, crossfall 0-5 %) over three road seeds
for the N-axle vehicle and the 4x2 truck on the same roads, and for the vehicle alone the
payload's CoG height 1.5-3 m at IRI 2. The runs go through the resumable sweep (one run store
in --out); the report (report.md, report.html, figures/, tables/) says per axle group how far
the damage is split between the wheel paths, how that compares with the 4x2 truck, and which
group carries what the crossfall adds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from ..cli_common import (
    BUILD,
    NATIVE_FMU,
    UsageError,
    existing_fmu,
    number_list,
    output_folder,
    positive_int,
)
from ..model_compare.folder import OwnedFolder
from ..model_compare.models import model_labels
from ..runs.run import RunSpec
from ..runs.sweep import ResultStore, Tally, combined
from ..study.commands import check_setups, run_specs
from ..study.design import CROSSFALLS_PCT, STUDY_IRIS, STUDY_SPEED_KMH
from ..vehicles.fmu_runner import FmuRunner
from .analysis import FLAT
from .report import report_files

#: The native builds: equal to the pythonfmu ones within 1e-13, and seven times faster.
DEFAULT_VEHICLE = BUILD / "TractorSemitrailerNative.fmu"
DEFAULT_SEEDS = (0, 1, 2)
PAYLOAD_PARAMETER = "trailer_payload_h"
PAYLOAD_HEIGHTS_M = (1.5, 2.0, 2.5, 3.0)
PAYLOAD_IRI = 2.0
OUTPUTS = ("results.csv", "report.md", "report.html")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fmu",
        type=Path,
        default=DEFAULT_VEHICLE,
        help="the N-axle vehicle (default: %(default)s)",
    )
    parser.add_argument(
        "--baseline", type=Path, default=NATIVE_FMU, help="the 4x2 truck (default: %(default)s)"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--iris", default=None, help="m/km, comma separated (default 0.5-4)")
    parser.add_argument("--crossfalls", default=None, help="%%, comma separated (default 0-5)")
    parser.add_argument("--seeds", default=None, help="road seeds (default 0,1,2)")
    parser.add_argument(
        "--payload-heights",
        default=None,
        help="payload CoG heights [m] at IRI 2 (default 1.5,2,2.5,3; 'none' skips them)",
    )
    parser.add_argument(
        "--payload-parameter",
        default=PAYLOAD_PARAMETER,
        help="the vehicle's parameter for the payload CoG height (default %(default)s)",
    )
    parser.add_argument("--length", type=float, default=1000.0, help="test section [m] (> 0)")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def _grid(args) -> dict[str, list]:
    def option(name: str, default, integers: bool = False) -> list:
        text = getattr(args, name)
        return list(default) if text is None else number_list(text, f"--{name}", integers)

    heights = args.payload_heights
    return {
        "iris": option("iris", STUDY_IRIS),
        "crossfalls": option("crossfalls", CROSSFALLS_PCT),
        "seeds": option("seeds", DEFAULT_SEEDS, integers=True),
        "heights": [] if heights == "none" else option("payload_heights", PAYLOAD_HEIGHTS_M),
    }


def base_specs(grid: dict[str, list], length_m: float) -> list[RunSpec]:
    """The base grid, for both vehicles."""
    return [
        RunSpec(
            speed_kmh=STUDY_SPEED_KMH,
            iri=i,
            crossfall_pct=c,
            seed=s,
            study="trailer",
            length_m=length_m,
        )
        for i in grid["iris"]
        for c in grid["crossfalls"]
        for s in grid["seeds"]
    ]


def payload_specs(grid: dict[str, list], parameter: str, length_m: float) -> list[RunSpec]:
    """The payload CoG heights at IRI 2, for the N-axle vehicle."""
    return [
        RunSpec(
            speed_kmh=STUDY_SPEED_KMH,
            iri=PAYLOAD_IRI,
            crossfall_pct=c,
            seed=s,
            study="trailer_payload",
            variant=f"{h:g} m",
            overrides=((parameter, float(h)),),
            length_m=length_m,
        )
        for h in grid["heights"]
        for c in grid["crossfalls"]
        for s in grid["seeds"]
    ]


def run(args: argparse.Namespace) -> int:
    vehicle = FmuRunner(existing_fmu(args.fmu))
    baseline = FmuRunner(existing_fmu(args.baseline))
    if vehicle.sha256 == baseline.sha256:
        raise UsageError(f"--fmu {args.fmu} and --baseline {args.baseline} are the same FMU")
    names = dict(zip(("vehicle", "baseline"), model_labels([vehicle, baseline])))
    grid = _grid(args)
    if FLAT not in grid["crossfalls"] or len(grid["crossfalls"]) < 2:
        raise UsageError(
            "--crossfalls must include 0 and another crossfall: the crossfall's effect is taken"
            " from the difference"
        )
    if grid["heights"] and args.payload_parameter not in vehicle.parameter_names:
        raise UsageError(
            f"{args.fmu.name} has no parameter {args.payload_parameter!r} for the payload CoG"
            " height; name it with --payload-parameter, or give --payload-heights none"
        )
    try:
        base = base_specs(grid, args.length)
        payload = payload_specs(grid, args.payload_parameter, args.length)
    except ValueError as error:
        raise UsageError(str(error)) from error
    out = output_folder(args.out)
    folder = OwnedFolder(out, OUTPUTS, "trailer-study.json", "trailer-study")
    folder.check()
    check_setups(vehicle, base + payload)
    check_setups(baseline, base)
    if len(grid["seeds"]) < 2:
        print("warning: with one road seed the seed spread is unknown", file=sys.stderr)
    store = ResultStore(out)
    frames, failed = [], 0
    tally = Tally(len(base + payload) + len(base))
    for runner, label, specs in (
        (vehicle, names["vehicle"], base + payload),
        (baseline, names["baseline"], base),
    ):
        print(f"{label}: {len(specs)} runs", file=sys.stderr, flush=True)
        keys, failures = run_specs(args, runner.path, specs, store, False, tally=tally)
        failed += len(failures)
        frames.append(store.load(keys).assign(model=label))
    if failed:
        print(f"{failed} runs failed: no report is written; rerun to retry them", file=sys.stderr)
        return 1
    results = combined(frames)
    results["payload_h_m"] = _payload_heights(results, args.payload_parameter, vehicle, names)
    texts, answer = report_files(results, names["vehicle"], names["baseline"], out)
    folder.write({"results.csv": results.to_csv(index=False), **texts})
    print(answer)
    print(f"wrote {out / 'report.md'} and {out / 'report.html'}")
    return 0


def _payload_heights(
    results: pd.DataFrame, parameter: str, vehicle: FmuRunner, names: dict[str, str]
) -> pd.Series:
    """The payload CoG height of the vehicle's rows [m]: its override, else its default."""
    default = vehicle.defaults().get(parameter, float("nan"))
    heights = results.overrides.map(lambda text: json.loads(text).get(parameter, default))
    return heights.where(results.model == names["vehicle"])
