"""`python -m harness compare [--fmu A.fmu [--with NAME=VALUE] ...] --out DIR`: models on one grid.

Every model runs the same grid through the resumable sweep (one run store in DIR, keyed by each
FMU's sha256 and the run's parameters), the last model being the baseline; then each is
validated against the multibody reference (stored as it finishes, `validation`), and DIR gets
results.csv (every run, with a `model` column), comparison.csv, report.md, report.html
(recorded in compare.json, `folder`), figures/ and validation/<model>/. A model is an FMU with
its vehicle file and settings of its own (models.py), so one FMU on two load sources is two.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path

from ..cli_common import (
    BUILD,
    NATIVE_FMU,
    GeometryCopy,
    UsageError,
    add_geometry_arguments,
    add_override_argument,
    existing_fmu,
    number_list,
    output_folder,
    parse_overrides,
    positive_int,
    speed_list,
    stored_geometry,
)
from ..runs.sweep import ResultStore, Tally, combined
from ..study.commands import GRID_OPTIONS, check_setups, run_specs
from ..vehicles.fmu_runner import FmuRunner, FmuSetupError, RunInputError
from .folder import check_folder, write_files
from .grid import (
    DEFAULT_SEEDS,
    PRODUCT_DEFAULTS,
    QUICK_SEEDS,
    VARIANTS,
    compare_specs,
    default_cells,
    describe_grid,
    product_cells,
)
from .models import (
    Model,
    ModelAction,
    ModelArguments,
    label_models,
    parse_settings,
    read_per_cell,
)
from .report import DEFAULT_TOLERANCE, future_work_5, report_files
from .table import ONE_SEED, comparison_table
from .validation import validate_models

QUARTER_CAR = BUILD / "QuarterCarNative.fmu"
PITCH_PLANE = BUILD / "PitchPlaneNative.fmu"
#: The models compared when no --fmu is given, on the native builds (the fast ones): the
#: quarter cars on each load source a study could have (docs/model.md, section 12), the
#: project's and the textbook half car on the truck's loads, and the 9-DoF truck last, as the
#: baseline.
DEFAULT_MODELS = (
    ModelArguments(QUARTER_CAR),
    ModelArguments(QUARTER_CAR, settings=["static_loads=quasi_static"]),
    ModelArguments(QUARTER_CAR, settings=["static_loads=rigid"]),
    ModelArguments(QUARTER_CAR, settings=["static_loads=level"]),
    ModelArguments(PITCH_PLANE),
    ModelArguments(PITCH_PLANE, settings=["half_car=textbook"]),
    ModelArguments(NATIVE_FMU),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fmu",
        type=Path,
        action=ModelAction,
        dest="models",
        metavar="FMU",
        help="vehicle FMU of a model, repeated for each model; the last one is the baseline"
        " (default: QuarterCarNative on the truck's, quasi_static, rigid and level loads,"
        " PitchPlaneNative as it is and with half_car=textbook, Truck9DoFNative; build/)",
    )
    parser.add_argument(
        "--vehicle",
        type=Path,
        action=ModelAction,
        dest="models",
        metavar="FILE",
        help="vehicle file of the --fmu just before it (default: <FMU name>.toml beside the FMU,"
        " if there is one)",
    )
    parser.add_argument(
        "--with",
        action=ModelAction,
        dest="models",
        metavar="NAME=VALUE",
        help="a parameter of the --fmu just before it, in every run of that model (repeatable;"
        " a code's name where the FMU names its codes: static_loads=rigid)",
    )
    parser.add_argument(
        "--per-cell",
        type=Path,
        action=ModelAction,
        dest="models",
        metavar="FILE",
        help="CSV of parameters of the --fmu just before it per grid cell: columns among"
        " variant, speed_kmh, iri, crossfall_pct pick the cell, the others are FMU parameters"
        " (e.g. weigh-in-motion loads Fz_given_fl..Fz_given_rr with --with static_loads=given)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument("--speeds", help="comma separated km/h (default: the design, grid.py)")
    parser.add_argument("--iris", help="comma separated m/km (default: the design, grid.py)")
    parser.add_argument("--crossfalls", help="comma separated %% (default: the design, grid.py)")
    parser.add_argument(
        "--variants",
        help="comma separated set-ups among " + ", ".join(repr(v) for v in VARIANTS) + " (default"
        " all in the design, 'base' with --speeds, --iris or --crossfalls; 'base' alone for FMUs"
        " without Table C.1's k_f, k_r, h_s)",
    )
    parser.add_argument(
        "--seeds",
        help=f"comma separated road seeds (default {len(DEFAULT_SEEDS)} seeds,"
        f" {DEFAULT_SEEDS[0]}-{DEFAULT_SEEDS[-1]}; --quick {len(QUICK_SEEDS)})",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a smaller design on fewer seeds (make run's): the answer's shape in minutes",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE,
        help="how close counts as an answer: a model answers in a cell where the 95 %% interval"
        " of its difference from the baseline stays within this many %% on A4_L_p95 and points"
        f" on pd_A4_p95 (default {DEFAULT_TOLERANCE:g})",
    )
    add_override_argument(parser)
    add_geometry_arguments(parser)
    parser.add_argument("--relation", choices=("source", "calibrated"), default="source")
    parser.add_argument("--length", type=float, default=1000.0, help="test section [m] (> 0)")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--no-validation", action="store_true", help="skip `harness validate` of each model"
    )
    parser.set_defaults(handler=run)


def _check_loadable_together(models: list[Model]) -> None:
    """Refuse a model given twice, and two FMUs one process cannot hold side by side."""
    seen: dict[str, Model] = {}
    for model in models:
        if model.identity in seen:
            raise UsageError(
                f"{model.runner.path} and {seen[model.identity].runner.path} are the same FMU"
                " with the same settings: give each model once"
            )
        seen[model.identity] = model
    by_identifier = defaultdict(dict)
    for model in models:
        runner = model.runner
        by_identifier[runner.md.coSimulation.modelIdentifier][runner.sha256] = runner
    for identifier, group in by_identifier.items():
        runners = list(group.values())
        plain = [r for r in runners if _python_modules_share_names(r)]
        if len(runners) > 1 and plain:
            raise UsageError(
                f"{', '.join(str(r.path) for r in runners)} share the model identifier"
                f" {identifier}, and {plain[0].path} is a pythonfmu FMU whose Python module has"
                " that plain name: one process cannot load both. Rebuild it with build.py,"
                " which gives each build's modules names of their own"
            )


def _check_no_variant_is_overridden(cells: list, overrides: dict, models: list[Model]) -> None:
    """Refuse --set, --with or --per-cell values of a parameter the grid's set-ups vary: the
    cells would carry a set-up's name but not its values."""
    given = [("--set", set(overrides))]
    given += [(f"{m.label}'s --with/--per-cell", m.parameter_names) for m in models]
    for variant in dict.fromkeys(cell.variant for cell in cells):
        for where, names in given:
            if clash := sorted(set(VARIANTS[variant]) & names):
                raise UsageError(
                    f"{where} sets {', '.join(clash)}, which the grid's set-up {variant!r} varies"
                    " (grid.VARIANTS); choose the set-ups with --variants (e.g. base)"
                )


def _python_modules_share_names(runner: FmuRunner) -> bool:
    """A pythonfmu FMU not built by build.py: its modules are named as in its sources."""
    resources = Path(runner.unzip_dir) / "resources"
    return (resources / "slavemodule.txt").is_file() and not (
        resources / "slaveclass.txt"
    ).is_file()


def _models(arguments: list[ModelArguments]) -> list[Model]:
    models = []
    for given in arguments:
        runner = FmuRunner(existing_fmu(given.fmu), given.vehicle)
        try:
            settings, words = parse_settings(runner, given.settings, GRID_OPTIONS)
        except RunInputError as error:
            raise UsageError(f"--with for {given.fmu}: {error}") from None
        table = (
            None if given.per_cell is None else read_per_cell(given.per_cell, runner, GRID_OPTIONS)
        )
        models.append(Model(runner, settings, words, table, given.per_cell))
    label_models(models)
    return models


def _cells(args) -> list:
    """The grid's cells: the default design, or the product of the options given."""
    product = any(getattr(args, name) is not None for name in PRODUCT_DEFAULTS)
    variants = ["base"] if product else list(VARIANTS)
    if args.variants is not None:
        variants = [v.strip() for v in args.variants.split(",")]
        unknown = [v for v in variants if v not in VARIANTS]
        if unknown or not variants:
            raise UsageError(
                f"--variants {args.variants!r}: no set-up {', '.join(map(repr, unknown))}; they"
                f" are {', '.join(map(repr, VARIANTS))}"
            )
    if not product:
        return default_cells(variants, quick=args.quick)
    levels = {
        name: (
            (speed_list if name == "speeds" else number_list)(getattr(args, name), f"--{name}")
            if getattr(args, name) is not None
            else list(PRODUCT_DEFAULTS[name])
        )
        for name in PRODUCT_DEFAULTS
    }
    return product_cells(variants, levels["speeds"], levels["iris"], levels["crossfalls"])


def run(args: argparse.Namespace) -> int:
    arguments = args.models or list(DEFAULT_MODELS)
    if len(arguments) < 2:
        raise UsageError("compare needs two models or more (the last --fmu is the baseline)")
    if not (math.isfinite(args.tolerance) and args.tolerance > 0):
        raise UsageError(f"--tolerance {args.tolerance:g}: must be a number > 0 (% and points)")
    models = _models(arguments)  # contract (or vehicle file beside the FMU) checked here
    _check_loadable_together(models)
    overrides = parse_overrides(args.set, GRID_OPTIONS)
    cells = _cells(args)
    seeds = number_list(args.seeds, "--seeds", integers=True) if args.seeds else None
    seeds = seeds or list(QUICK_SEEDS if args.quick else DEFAULT_SEEDS)
    out = output_folder(args.out)
    check_folder(out)
    geometry = stored_geometry(args, out)  # written once every model accepts its set-ups
    named = (str(geometry.path), geometry.sha256) if geometry else ("", "")
    try:
        grid_specs = compare_specs(cells, seeds, overrides, args.relation, args.length, named)
    except ValueError as error:
        raise UsageError(str(error)) from error
    _check_no_variant_is_overridden(cells, overrides, models)
    runs = {}
    varied = {name for cell in cells for name in VARIANTS[cell.variant]}
    for model in models:
        specs = model.specs(grid_specs)
        try:
            model.runner.check_parameters({k: v for spec in specs for k, v in spec.overrides})
            check_setups(model.runner, specs, geometry)
        except (RunInputError, FmuSetupError) as error:
            about_variants = any(f"named {name}" in str(error) for name in varied)
            hint = " (--variants base runs Table C.1's set-up only)" if about_variants else ""
            raise UsageError(f"{model.label}: {error}{hint}") from None
        runs[model.label] = specs
    if geometry is not None:
        geometry.write()
    if len(seeds) < 2:
        print(f"warning: {ONE_SEED}", file=sys.stderr)
    store = ResultStore(out)
    frames, failed = [], 0
    tally = Tally(sum(len(specs) for specs in runs.values()))
    for model in models:
        specs = runs[model.label]
        print(f"{model.label}: {len(specs)} runs", file=sys.stderr, flush=True)
        keys, failures = run_specs(
            args,
            model.runner.path,
            specs,
            store,
            results_csv=False,
            vehicle_file=model.runner.vehicle_file,
            tally=tally,
        )
        failed += len(failures)
        frames.append(store.load(keys).assign(model=model.label))
    if failed:
        print(
            f"{failed} runs failed: no comparison is written; rerun to retry them", file=sys.stderr
        )
        return 1
    results = combined(frames)
    baseline = models[-1].label
    table = comparison_table(results, baseline)
    validations = {} if args.no_validation else validate_models(models, out)
    fmus = {
        m.label: {
            "path": str(m.runner.path),
            "sha256": m.runner.sha256,
            "vehicle": m.runner.layout.describe(),
            "settings": ", ".join(f"{k}={v}" for k, v in m.setting_words.items()) or "-",
        }
        for m in models
    }
    grid_text = describe_grid(cells, seeds)
    texts = {
        "results.csv": results.to_csv(index=False),
        "comparison.csv": table.to_csv(index=False),
        **report_files(
            table, baseline, fmus, validations, out, _geometry_note(args, geometry), grid_text,
            args.tolerance,
        ),
    }  # fmt: skip
    write_files(out, texts)
    print(future_work_5(table, baseline, validations, grid_text, args.tolerance))
    print(f"wrote {out / 'report.md'}, {out / 'report.html'} and {out / 'comparison.csv'}")
    return 0


def _geometry_note(args: argparse.Namespace, geometry: GeometryCopy | None) -> str:
    """The report's sentence on the road geometry every run followed, or ""."""
    if geometry is None:
        return ""
    return (
        f"Every run follows the road geometry of {args.geometry} (kept as"
        f" {geometry.path.name}): its crossfall adds to each cell's, its curvature is the"
        " path's; a model without geometry inputs ignores it (the results' `ignored` column)."
    )
