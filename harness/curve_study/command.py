"""`python -m harness curve-study`: Future Work 4, do centripetal forces in curves offset the
wheel-path load difference that road crossfall causes, or add to it?

Steady left curves of several radii and the straight road, each with the road tilted into the
curve (superelevation e > 0, crossfall +e) or away from it (adverse crossfall, e < 0, as on the
outside lane of a crowned road), over speed, roughness and road seeds, on every --fmu (the 4x2
truck and the tractor-semitrailer by default). Left curves only: a right curve is the mirror
image, with the left and right wheel paths swapped. Every set-up is first checked statically
by the FMU itself (`statics`): one it cannot stand (beyond rollover) is recorded, not driven.
The runs go through the resumable sweep (one run store in --out); the report (report.md,
report.html, figures/, tables/) answers Future Work 4 in its first paragraph.
"""

from __future__ import annotations

import argparse
import math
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
    speed_list,
    take_negative_lists,
)
from ..model_compare.folder import OwnedFolder
from ..model_compare.models import model_labels
from ..road.generator import iri_problem
from ..road.geometry import MAX_ABS_CURVATURE_1_M
from ..runs.run import RunFailure, RunSpec
from ..runs.sweep import ResultStore, Tally, combined
from ..study.commands import run_specs
from ..vehicles.contract import MAX_ABS_CROSSFALL, speed_problem
from ..vehicles.fmu_runner import FmuRunner
from .report import report_files
from .statics import (
    CurveSetup,
    balance_speed_kmh,
    curve_radius_m,
    gravity_m_s2,
    level_weight_n,
    rollover_threshold,
    static_row,
)

#: The native builds (fast); the pythonfmu builds (build/Truck9DoF.fmu, ...) give the same numbers.
DEFAULT_FMUS = (NATIVE_FMU, BUILD / "TractorSemitrailerNative.fmu")
STUDY = "curve"
STRAIGHT = "straight"
#: The default grid (the straight road is always run besides the radii: the reference).
DEFAULT_GRID = {
    "radii": (100.0, 200.0, 400.0, 1000.0),
    "superelevations": (-2.0, 0.0, 2.0, 4.0, 6.0, 8.0),
    "speeds": (40.0, 60.0, 80.0, 100.0, 120.0),
    "iris": (1.0, 2.0, 4.0),
    "seeds": (0, 1, 2),
}
#: --quick: a few minutes' worth less, for `make run`.
QUICK_GRID = {
    "radii": (250.0, 1000.0),
    "superelevations": (-2.0, 0.0, 4.0, 8.0),
    "speeds": (40.0, 80.0, 120.0),
    "iris": (2.0,),
    "seeds": (0,),
}
#: A 500 m test section: the default grid's 2 700 runs then take about 8 minutes on 2 cores
#: with the native FMUs; 1 000 m would double that for a seed spread smaller by sqrt(2).
DEFAULT_LENGTH_M = 500.0
OUTPUTS = ("results.csv", "report.md", "report.html")
#: Run failures that are the vehicle's physics, not an error, by a phrase of their message: the
#: FMU's step diverged (near the rollover threshold the inner wheels leave the rough road and
#: the roll runs away: the vehicle rolls over), or the criteria have no value. They go in the
#: tables; any other failure fails the command.
PHYSICAL_FAILURES = {
    "the step diverged": "rolled over (dynamic)",
    "rolled over on the road": "rolled over (dynamic)",
    "CriteriaError": "criteria failed",
}


def physical_status(message: str) -> str | None:
    """The table status of a run failure that is the vehicle's physics, or None."""
    return next((status for phrase, status in PHYSICAL_FAILURES.items() if phrase in message), None)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    take_negative_lists(parser)  # --superelevations -2,0,4
    parser.add_argument(
        "--fmu",
        type=Path,
        action="append",
        default=None,
        help="a vehicle FMU with the road_curvature input (repeatable; default: "
        + ", ".join(str(p) for p in DEFAULT_FMUS)
        + "); the first is the answer's",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="radii 250,1000, superelevations -2,0,4,8 %%, speeds 40,80,120, IRI 2, seed 0",
    )
    parser.add_argument(
        "--radii",
        default=None,
        help="left-curve radii [m] (>= 10), comma separated (default 100,200,400,1000); the"
        " straight road is always run as the reference",
    )
    parser.add_argument(
        "--superelevations",
        default=None,
        help="%%, + = tilted into the curve, - = adverse, within +-15 (default -2,0,2,4,6,8)",
    )
    parser.add_argument("--speeds", default=None, help="km/h (default 40,60,80,100,120)")
    parser.add_argument("--iris", default=None, help="m/km (default 1,2,4)")
    parser.add_argument("--seeds", default=None, help="road seeds (default 0,1,2)")
    parser.add_argument(
        "--length",
        type=float,
        default=DEFAULT_LENGTH_M,
        help="test section [m] (> 0; default %(default)g)",
    )
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(handler=run)


def grid_of(args: argparse.Namespace) -> dict[str, list]:
    """The grid the options ask for (--quick's defaults, each option overriding), checked."""
    defaults = QUICK_GRID if args.quick else DEFAULT_GRID

    def option(name: str, integers: bool = False) -> list:
        text = getattr(args, name)
        if text is None:
            return list(defaults[name])
        return number_list(text, f"--{name}", integers)

    grid = {
        "radii": option("radii"),
        "superelevations": option("superelevations"),
        "speeds": speed_list(args.speeds) if args.speeds else list(defaults["speeds"]),
        "iris": option("iris"),
        "seeds": option("seeds", integers=True),
    }
    smallest = 1.0 / MAX_ABS_CURVATURE_1_M
    for radius in grid["radii"]:
        if radius <= 0:
            raise UsageError(
                f"--radii: {radius:g} is not a radius > 0 m (left curves only: a right curve is"
                " the mirror image; the straight road is always run)"
            )
        if radius < smallest:
            raise UsageError(f"--radii: {radius:g} m is tighter than the {smallest:g} m allowed")
    limit = 100.0 * MAX_ABS_CROSSFALL
    for e in grid["superelevations"]:
        if abs(e) > limit:
            raise UsageError(
                f"--superelevations: {e:g} % is beyond the +-{limit:g} % a vehicle FMU takes"
            )
    for iri in grid["iris"]:
        if problem := iri_problem(iri):
            raise UsageError(f"--iris: an IRI {problem}")
    if not (math.isfinite(args.length) and args.length > 0):
        raise UsageError(f"--length must be > 0 m, got {args.length}")
    return grid


def setups_of(grid: dict[str, list]) -> list[CurveSetup]:
    """Every (radius, superelevation, speed) of the grid, the straight road first."""
    radii = [math.inf, *(curve_radius_m(1.0 / r) for r in sorted(grid["radii"], reverse=True))]
    return [
        CurveSetup(r, e, v) for r in radii for e in grid["superelevations"] for v in grid["speeds"]
    ]


def radius_label(radius_m: float) -> str:
    return STRAIGHT if math.isinf(radius_m) else f"R {radius_m:g} m"


def specs_of(setups: list[CurveSetup], grid: dict[str, list], length_m: float) -> list[RunSpec]:
    """The runs of the set-ups, ordered so that consecutive runs share a road (the workers'
    road cache)."""
    return [
        RunSpec(
            speed_kmh=s.speed_kmh,
            iri=i,
            crossfall_pct=s.superelevation_pct,
            seed=seed,
            study=STUDY,
            variant=radius_label(s.radius_m),
            length_m=length_m,
            curvature_1_m=s.curvature_1_m,
        )
        for i in grid["iris"]
        for seed in grid["seeds"]
        for s in setups
    ]


def _runners(paths: list[Path]) -> list[FmuRunner]:
    """The FMUs, each refused unless it takes the road's curvature: without the input it would
    drive every curve as the straight road, and the study would answer nothing."""
    runners = []
    for path in paths:
        runner = FmuRunner(existing_fmu(path))
        if runner.layout.geometry_inputs is None:
            raise UsageError(
                f"{path} has no road_curvature/road_crossfall inputs: it would drive every curve"
                " as a straight road (rebuild it with build.py, or give another --fmu)"
            )
        for other in runners:
            if other.sha256 == runner.sha256:
                raise UsageError(f"--fmu {other.path} and --fmu {path} are the same FMU")
        runners.append(runner)
    return runners


def statics_of(
    runner: FmuRunner, model: str, setups: list[CurveSetup], superelevations: list[float]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The static table (every set-up of the grid, and each curve at its balance speed
    sqrt(g R e), flagged at_balance) and the rollover threshold per superelevation, from the
    FMU's own static equilibrium."""
    weight = level_weight_n(runner)
    rows = [{**static_row(runner, model, s, weight), "at_balance": False} for s in setups]
    g = gravity_m_s2(runner)
    pairs = sorted({(s.radius_m, s.superelevation_pct) for s in setups if s.superelevation_pct > 0})
    for radius, e in pairs:
        speed = balance_speed_kmh(radius, e, g)
        if math.isnan(speed) or speed_problem(speed):
            continue
        setup = CurveSetup(radius, e, speed)
        rows.append({**static_row(runner, model, setup, weight), "at_balance": True})
    thresholds = [rollover_threshold(runner, model, e) for e in superelevations]
    return pd.DataFrame(rows), pd.DataFrame(thresholds)


def _standing(statics: pd.DataFrame, specs: list[RunSpec]) -> list[RunSpec]:
    """The specs whose set-up the vehicle stands (the others are beyond rollover)."""
    grid = statics[~statics.at_balance]
    refused = {
        (r.radius_m, r.superelevation_pct, r.speed_kmh)
        for r in grid.itertuples()
        if r.status != "stands"
    }
    return [s for s in specs if _setup_key(s) not in refused]


def _setup_key(spec: RunSpec) -> tuple[float, float, float]:
    return curve_radius_m(spec.curvature_1_m), spec.crossfall_pct, spec.speed_kmh


def failure_rows(model: str, failures: list[RunFailure]) -> list[dict]:
    """Runs that rolled over on the road or whose criteria have no value: kept for the tables,
    with their status and message."""
    return [
        {
            "model": model,
            "radius_m": _setup_key(f.spec)[0],
            "superelevation_pct": f.spec.crossfall_pct,
            "speed_kmh": f.spec.speed_kmh,
            "iri": f.spec.iri,
            "seed": f.spec.seed,
            "status": physical_status(f.message),
            "message": f.message,
        }
        for f in failures
    ]


def run(args: argparse.Namespace) -> int:
    grid = grid_of(args)
    runners = _runners(list(args.fmu or DEFAULT_FMUS))
    names = model_labels(runners)
    setups = setups_of(grid)
    try:
        specs = specs_of(setups, grid, args.length)
    except ValueError as error:
        raise UsageError(str(error)) from error
    out = output_folder(args.out)
    folder = OwnedFolder(out, OUTPUTS, "curve-study.json", "curve-study")
    folder.check()
    statics, thresholds, todo = [], [], []
    for runner, name in zip(runners, names):  # every refusal before any run
        table, limits = statics_of(runner, name, setups, grid["superelevations"])
        statics.append(table)
        thresholds.append(limits)
        todo.append(_standing(table, specs))
    if len(grid["seeds"]) < 2:
        print("warning: with one road seed the seed spread is unknown", file=sys.stderr)
    store = ResultStore(out)
    frames, failed, other = [], [], []
    tally = Tally(sum(len(standing) for standing in todo))
    for runner, name, standing in zip(runners, names, todo):
        print(
            f"{name}: {len(standing)} runs ({len(specs) - len(standing)} beyond rollover, not"
            " driven)",
            file=sys.stderr,
            flush=True,
        )
        keys, failures = run_specs(
            args, runner.path, standing, store, results_csv=False, tally=tally
        )
        physical = [f for f in failures if physical_status(f.message)]
        if physical:
            print(
                f"{len(physical)} of them rolled over on the road or have no criteria: the"
                " vehicle's physics, reported in the tables (not an error)",
                file=sys.stderr,
            )
        failed += failure_rows(name, physical)
        other += [f for f in failures if f not in physical]
        frames.append(store.load(keys).assign(model=name))
    if other:
        print(
            f"{len(other)} runs failed: no report is written; rerun to retry them",
            file=sys.stderr,
        )
        return 1
    results = combined(frames)
    texts, answer = report_files(
        results,
        pd.concat(statics, ignore_index=True),
        pd.concat(thresholds, ignore_index=True),
        pd.DataFrame(failed),
        {"names": names, "runners": runners, "grid": grid, "length_m": args.length},
        out,
    )
    folder.write({"results.csv": results.to_csv(index=False), **texts})
    print(answer)
    print(f"wrote {out / 'report.md'} and {out / 'report.html'}")
    return 0
