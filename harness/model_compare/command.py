"""`python -m harness compare --fmu A.fmu --fmu B.fmu ... --out DIR`: models on one grid.

Every FMU runs the same grid through the resumable sweep (one run store in DIR, keyed by each
FMU's sha256), the last --fmu being the baseline; then each is validated against the multibody
reference (stored as it finishes, `validation`), and DIR gets results.csv (every run, with a
`model` column), comparison.csv, report.md, report.html (recorded in compare.json, `folder`),
figures/ and validation/<model>/.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import pandas as pd

from ..cli_common import (
    BUILD,
    NATIVE_FMU,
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
from ..runs.sweep import ResultStore
from ..study.commands import GRID_OPTIONS, check_setups, run_specs
from ..vehicles.fmu_runner import FmuRunner
from .folder import check_folder, write_files
from .grid import compare_specs, default_grid
from .report import future_work_5, report_files
from .table import ONE_SEED, comparison_table
from .validation import validate_models

#: The models compared when no --fmu is given: the native builds (the fast ones), the 9-DoF
#: truck last, as the baseline.
DEFAULT_MODELS = (BUILD / "QuarterCarNative.fmu", BUILD / "PitchPlaneNative.fmu", NATIVE_FMU)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--fmu",
        type=Path,
        action=_FmuAction,
        dest="models",
        help="vehicle FMU, repeated for each model; the last one is the baseline (default: "
        + ", ".join(str(p) for p in DEFAULT_MODELS)
        + ", the native builds)",
    )
    parser.add_argument(
        "--vehicle",
        type=Path,
        action=_VehicleAction,
        dest="models",
        help="vehicle file of the --fmu just before it (default: <FMU name>.toml beside the FMU,"
        " if there is one)",
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    grid = default_grid()
    for option, values in grid.items():
        parser.add_argument(
            f"--{option}",
            help=f"comma separated (default {','.join(f'{v:g}' for v in values)}"
            + ("; with the speed slice 40-120 km/h at IRI 2" if option == "speeds" else "")
            + ")",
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


class _FmuAction(argparse.Action):
    """--fmu appends a model [FMU, no vehicle file yet]."""

    def __call__(self, parser, namespace, value, option_string=None):
        models = list(getattr(namespace, self.dest, None) or [])
        setattr(namespace, self.dest, [*models, [value, None]])


class _VehicleAction(argparse.Action):
    """--vehicle gives the vehicle file of the --fmu just before it."""

    def __call__(self, parser, namespace, value, option_string=None):
        models = getattr(namespace, self.dest, None) or []
        if not models or models[-1][1] is not None:
            parser.error(f"--vehicle {value}: give it right after the --fmu it maps")
        models[-1][1] = value


def model_labels(runners: list[FmuRunner]) -> list[str]:
    """File stems; where two FMUs share one, the sha256 tells them apart."""
    stems = [r.path.stem for r in runners]
    return [
        stem if stems.count(stem) == 1 else f"{stem} {r.sha256[:8]}"
        for stem, r in zip(stems, runners)
    ]


def _check_loadable_together(runners: list[FmuRunner]) -> None:
    """Refuse an FMU given twice, and two FMUs one process cannot hold side by side."""
    seen: dict[str, Path] = {}
    for runner in runners:
        if runner.sha256 in seen:
            raise UsageError(f"{runner.path} and {seen[runner.sha256]} are the same FMU")
        seen[runner.sha256] = runner.path
    by_identifier = defaultdict(list)
    for runner in runners:
        by_identifier[runner.md.coSimulation.modelIdentifier].append(runner)
    for identifier, group in by_identifier.items():
        plain = [r for r in group if _python_modules_share_names(r)]
        if len(group) > 1 and plain:
            raise UsageError(
                f"{', '.join(str(r.path) for r in group)} share the model identifier"
                f" {identifier}, and {plain[0].path} is a pythonfmu FMU whose Python module has"
                " that plain name: one process cannot load both. Rebuild it with build.py,"
                " which gives each build's modules names of their own"
            )


def _python_modules_share_names(runner: FmuRunner) -> bool:
    """A pythonfmu FMU not built by build.py: its modules are named as in its sources."""
    resources = Path(runner.unzip_dir) / "resources"
    return (resources / "slavemodule.txt").is_file() and not (
        resources / "slaveclass.txt"
    ).is_file()


def _grid(args) -> tuple[dict[str, list], bool]:
    """The grid of the options, and whether the default speed slice is added."""

    def parsed(name: str, text: str) -> list:
        if name == "speeds":
            return speed_list(text)
        return number_list(text, f"--{name}", integers=name == "seeds")

    grid = {
        name: parsed(name, getattr(args, name)) if getattr(args, name) is not None else list(values)
        for name, values in default_grid().items()
    }
    return grid, args.speeds is None


def run(args: argparse.Namespace) -> int:
    if not args.models:
        args.models = [(path, None) for path in DEFAULT_MODELS]
    if len(args.models) < 2:
        raise UsageError("compare needs two --fmu or more (the last one is the baseline)")
    # contract (or vehicle file beside the FMU) checked here
    runners = [FmuRunner(existing_fmu(path), vehicle) for path, vehicle in args.models]
    _check_loadable_together(runners)
    labels = model_labels(runners)
    overrides = parse_overrides(args.set, GRID_OPTIONS)
    grid, speed_slice = _grid(args)
    out = output_folder(args.out)
    check_folder(out)
    geometry = stored_geometry(args, out)
    try:
        specs = compare_specs(
            grid["speeds"],
            grid["iris"],
            grid["crossfalls"],
            grid["seeds"],
            overrides,
            args.relation,
            args.length,
            speed_slice,
            geometry,
        )
    except ValueError as error:
        raise UsageError(str(error)) from error
    for runner in runners:
        runner.check_parameters(overrides)
        check_setups(runner, specs)
    if len(grid["seeds"]) < 2:
        print(f"warning: {ONE_SEED}", file=sys.stderr)
    store = ResultStore(out)
    frames, failed = [], 0
    for label, runner in zip(labels, runners):
        print(f"{label}: {len(specs)} runs", file=sys.stderr, flush=True)
        keys, failures = run_specs(
            args, runner.path, specs, store, results_csv=False, vehicle_file=runner.vehicle_file
        )
        failed += len(failures)
        frames.append(store.load(keys).assign(model=label))
    if failed:
        print(
            f"{failed} runs failed: no comparison is written; rerun to retry them", file=sys.stderr
        )
        return 1
    results = pd.concat(frames, ignore_index=True)
    baseline = labels[-1]
    table = comparison_table(results, baseline)
    validations = {} if args.no_validation else validate_models(runners, labels, out)
    fmus = {
        label: {"path": str(r.path), "sha256": r.sha256, "vehicle": r.layout.describe()}
        for label, r in zip(labels, runners)
    }
    texts = {
        "results.csv": results.to_csv(index=False),
        "comparison.csv": table.to_csv(index=False),
        **report_files(table, baseline, fmus, validations, out, _geometry_note(args, geometry)),
    }
    write_files(out, texts)
    print(future_work_5(table, baseline))
    print(f"wrote {out / 'report.md'}, {out / 'report.html'} and {out / 'comparison.csv'}")
    return 0


def _geometry_note(args: argparse.Namespace, geometry: tuple[str, str]) -> str:
    """The report's sentence on the road geometry every run followed, or ""."""
    if not geometry[0]:
        return ""
    return (
        f"Every run follows the road geometry of {args.geometry} (kept as"
        f" {Path(geometry[0]).name}): its crossfall adds to each cell's, its curvature is the"
        " path's; a model without geometry inputs ignores it (the results' `ignored` column)."
    )
