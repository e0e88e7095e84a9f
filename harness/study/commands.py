"""`python -m harness reproduce`, `sweep` and `seed-spread`: the study from the command line."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..atomic_file import write_atomically
from ..cli_common import (
    DEFAULT_FMU,
    NATIVE_FMU,
    GeometryCopy,
    UsageError,
    add_fmu_argument,
    add_geometry_arguments,
    add_override_argument,
    add_vehicle_argument,
    existing_fmu,
    non_negative_int,
    number_list,
    output_folder,
    parse_overrides,
    positive_int,
    speed_list,
    stored_geometry,
    take_negative_lists,
)
from ..markdown import markdown_table
from ..road.generator import LEAD_IN_M
from ..runs.run import RunSpec, axle_positions_of, total_crossfall_problem
from ..runs.sweep import ResultStore, Tally, execute
from ..vehicles.fmu_runner import FmuRunner
from .against_published import SEED_SPREAD, compare, seed_spread, spread_specs
from .design import full_study
from .figures import write_figures
from .tables import long_form, write_base_tables, write_study_tables

#: The sweep's grid variables: FMU parameters that have an option of their own.
GRID_OPTIONS = {"speed": "--speeds", "crossfall": "--crossfalls"}


def _common(
    parser: argparse.ArgumentParser, out_required: bool = True, fmu: Path = DEFAULT_FMU
) -> None:
    add_fmu_argument(parser, default=fmu)
    add_vehicle_argument(parser)
    parser.add_argument("--out", type=Path, required=out_required, help="output folder")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    _common(parser, fmu=NATIVE_FMU)  # the fast build; Truck9DoF.fmu gives the same to 1e-11
    parser.add_argument(
        "--quick",
        action="store_true",
        help="80 km/h, IRI 0.5-4, all crossfalls, all parameter studies",
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, help="road seed (one road per IRI)"
    )
    parser.set_defaults(handler=run_reproduce)


def check_setups(
    runner: FmuRunner, specs: list[RunSpec], geometry: GeometryCopy | None = None
) -> None:
    """Instantiate every distinct set-up once: a refused one is one line, exit 2, up front; so
    is a road geometry that does not cover a run's road or passes 15 % with its crossfall.

    geometry: the copy of --geometry the specs name, not yet written (its content stands in for
    it, named after the user's file)."""
    for setup in {spec.setup() for spec in specs}:
        runner.check_setup(setup[0], setup[1], dict(setup[2]))
        axle_positions_of(runner, *setup)
    for spec in {s for s in specs if s.geometry_file or s.curvature_1_m}:
        setup = spec.setup()
        last_axle = float(axle_positions_of(runner, *setup)[-1])
        road = np.array([-LEAD_IN_M, spec.length_m + last_axle + 1.0])
        stored = None
        if spec.geometry_file:
            stored = geometry.geometry if geometry else spec.geometry_file_content()
            if problem := total_crossfall_problem(stored, road, setup[1]):  # or not covering
                raise UsageError(problem)
        along = spec.geometry(road, stored)
        start = (float(along.crossfall[0]), float(along.curvature_1_m[0]))
        runner.check_setup(setup[0], setup[1], dict(setup[2]), start)  # e.g. rolls over


def run_specs(
    args,
    fmu: Path,
    specs: list[RunSpec],
    store: ResultStore,
    results_csv: bool = True,
    vehicle_file: Path | None = None,
    tally: Tally | None = None,
):
    """execute() with the command's pool options; failed runs reported on stderr. tally: the
    count of a command of several sweeps (execute)."""
    keys, failures = execute(
        fmu,
        specs,
        store,
        workers=args.workers,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        results_csv=results_csv,
        vehicle_file=vehicle_file,
        tally=tally,
    )
    for failure in failures[:10]:
        print(f"run failed: {failure.spec.describe()}: {failure.message}", file=sys.stderr)
    if failures:
        print(f"{len(failures)} of {len(specs)} runs failed; rerun to retry them", file=sys.stderr)
    return keys, failures


def _run(
    args, specs: list[RunSpec], out: Path, geometry: GeometryCopy | None = None
) -> tuple[ResultStore, list[str], list]:
    """Check the output folder, the FMU and every distinct set-up up front (a refusal leaves
    nothing on disk), then write the geometry's copy and execute into the store in out."""
    output_folder(out)
    check_setups(FmuRunner(existing_fmu(args.fmu), args.vehicle), specs, geometry)
    if geometry is not None:
        geometry.write()
    store = ResultStore(out)
    return store, *run_specs(args, args.fmu, specs, store, vehicle_file=args.vehicle)


def run_reproduce(args: argparse.Namespace) -> int:
    out = args.out
    specs = full_study(seed=args.seed, quick=args.quick)
    store, keys, failures = _run(args, specs, out)
    results = store.load(keys)
    tables = write_base_tables(results, out / "tables") + write_study_tables(
        results, out / "tables"
    )
    comparison = compare(long_form(results))
    write_atomically(out / "comparison.csv", comparison.to_csv(index=False))
    figures = write_figures(results, comparison, out / "figures")
    misses = comparison[~comparison.within]
    summary = _summary(args, results, comparison, misses, len(tables) // 2, figures)
    write_atomically(out / "README.md", summary)
    print(summary)
    if failures:
        return 1
    return 1 if len(misses) else 0


def _summary(args, results, comparison, misses, n_tables, figures) -> str:
    by_table = comparison.groupby("table", sort=False).agg(
        compared=("within", "size"),
        within=("within", "sum"),
        worst=("difference", lambda d: d.abs().max()),
    )
    by_table = by_table.reset_index()
    sha = results.fmu_sha256.iloc[0][:16] if len(results) else "-"
    lines = [
        f"# Reproduction of the dissertation's study{' (quick)' if args.quick else ''}",
        "",
        f"- {len(results)} runs, FMU sha256 {sha},"
        f" road seed {args.seed}, IRI relation 'source' (Eq. 7, as the dissertation)",
        f"- {n_tables} tables in `tables/` (E.1-E.19 base model, E.20-E.49 parameter studies),"
        f" {len(figures)} figures in `figures/`",
        f"- `comparison.csv`: {len(comparison)} published values compared,"
        f" {int(comparison.within.sum())} within tolerance, {len(misses)} outside",
        "",
        markdown_table(by_table, "{:.4g}"),
    ]
    if len(misses):
        lines += ["Outside tolerance (first 20):", "", markdown_table(misses.head(20), "{:.4g}")]
    return "\n".join(lines) + "\n"


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    take_negative_lists(parser)  # --curvatures -0.002,0.002 (a right and a left curve)
    _common(parser)
    parser.add_argument("--speeds", default="80", help="km/h, comma separated")
    parser.add_argument("--iris", default="2", help="m/km, comma separated")
    parser.add_argument("--crossfalls", default="0", help="%%, comma separated")
    parser.add_argument("--seeds", default="0", help="road seeds, comma separated")
    parser.add_argument(
        "--curvatures",
        default="0",
        help="steady path curvatures [1/m, + = curving left], comma separated (0: straight);"
        " each adds to a --geometry's curvature",
    )
    add_override_argument(parser)
    add_geometry_arguments(parser)
    parser.add_argument("--relation", choices=("source", "calibrated"), default="calibrated")
    parser.add_argument("--length", type=float, default=1000.0, help="test section [m] (> 0)")
    parser.set_defaults(handler=run_sweep)


def run_sweep(args: argparse.Namespace) -> int:
    overrides = parse_overrides(args.set, GRID_OPTIONS)
    grid = {
        "speeds": speed_list(args.speeds),
        "iris": number_list(args.iris, "--iris"),
        "crossfalls": number_list(args.crossfalls, "--crossfalls"),
        "seeds": number_list(args.seeds, "--seeds", integers=True),
        "curvatures": number_list(args.curvatures, "--curvatures"),
    }
    geometry = stored_geometry(args, output_folder(args.out))
    geometry_file, geometry_sha256 = (str(geometry.path), geometry.sha256) if geometry else ("", "")
    try:
        specs = [
            RunSpec(
                speed_kmh=v,
                iri=i,
                crossfall_pct=c,
                seed=s,
                study="sweep",
                variant=json.dumps(overrides, sort_keys=True) if overrides else "base",
                overrides=tuple(sorted(overrides.items())),
                relation=args.relation,
                length_m=args.length,
                curvature_1_m=k,
                geometry_file=geometry_file,
                geometry_sha256=geometry_sha256,
            )
            for v in grid["speeds"]
            for i in grid["iris"]
            for c in grid["crossfalls"]
            for k in grid["curvatures"]
            for s in grid["seeds"]
        ]
    except ValueError as error:
        raise UsageError(str(error)) from error
    store, keys, failures = _run(args, specs, args.out, geometry)
    print(f"{len(keys) - len(failures)} runs in {store.directory / 'results.csv'}")
    return 1 if failures else 0


def add_seed_spread_arguments(parser: argparse.ArgumentParser) -> None:
    _common(parser, out_required=False)
    parser.set_defaults(handler=run_seed_spread)


def run_seed_spread(args: argparse.Namespace) -> int:
    """Measure the seed-to-seed spread that sets the tolerances above IRI 4."""
    store, keys, failures = _run(args, spread_specs(), args.out or Path("out") / "seed_spread")
    if failures:
        return 1
    spread = seed_spread(store.load(keys))
    write_atomically(SEED_SPREAD, spread.to_csv(index=False))
    print(markdown_table(spread, "{:.4g}"))
    print(f"wrote {SEED_SPREAD}")
    return 0
