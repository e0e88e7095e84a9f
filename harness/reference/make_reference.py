"""`python -m harness make-reference`: regenerate the reference traces with the Exudyn model.

Each case is stored with its manifest entry as soon as it is done, so a killed run keeps what it
finished, and the same command resumes: a case whose entry (parameters, road, generator) is
unchanged and whose files match their checksums is skipped.

`--vehicle` picks the vehicle (vehicles.py): `truck` (default; multibody.py, the parameters the
FMU's defaults, reference_data/traces), `semitrailer` (multibody_articulated.py on
fmu_src/multiaxle_lib/vehicles/tractor_semitrailer.toml, reference_data/traces_semitrailer) or
any such parameter file.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from ..cli_common import UsageError, add_fmu_argument, existing_fmu, output_folder, positive_int
from ..road.generator import RoadSpec, generate
from ..runs import interrupts
from ..runs.interrupts import BatchInterrupted
from ..runs.worker_pool import worker_pool
from ..vehicles.fmu_runner import FmuRunner
from .cases import CASES, LEAD_IN_M, RECORD_EVERY_S, ROAD_SPACING_M, SECTION_M, Case
from .traces import (
    CASE_FILE_SUFFIXES,
    ROOT,
    case_files,
    file_problem,
    generator_record,
    recorded,
    store_case,
)
from .vehicles import REFERENCE_VEHICLES, TRUCK, ReferenceVehicle, reference_vehicle

SOLVER = "TrapezoidalIndex2, 0.5 ms"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--vehicle",
        default=TRUCK.name,
        help=f"reference vehicle: {', '.join(REFERENCE_VEHICLES)} or the parameter file (.toml)"
        " of a vehicle built from parts (default: truck)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="trace folder (default: the vehicle's, reference_data/traces for the truck,"
        " reference_data/traces_semitrailer for the semitrailer)",
    )
    add_fmu_argument(
        parser, "FMU whose parameter defaults (Table C.1) describe the truck (--vehicle truck)"
    )
    parser.add_argument("--cases", help="comma-separated case names (default: all)")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument(
        "--force", action="store_true", help="regenerate cases that are already up to date"
    )
    parser.set_defaults(handler=run)


def case_road(case: Case, wheelbase_m: float, section_m: float = SECTION_M):
    """The case's road; wheelbase_m: the last axle's station behind the first."""
    run_out = math.ceil((wheelbase_m + 1.0) / ROAD_SPACING_M) * ROAD_SPACING_M
    return generate(
        RoadSpec(
            iri=case.iri,
            seed=case.seed,
            relation="source",
            length_m=section_m,
            spacing_m=ROAD_SPACING_M,
            lead_in_m=LEAD_IN_M,
            run_out_m=round(run_out, 9),
        )
    )


def planned_entry(case: Case, defaults: dict, generator: dict) -> dict:
    """The manifest entry the case gets: everything its traces depend on."""
    parameters = {**defaults, **case.parameters()}
    road = case_road(case, parameters["a"] + parameters["b"])
    entry = {
        "name": case.name,
        "speed_kmh": case.speed_kmh,
        "iri": case.iri,
        "crossfall_pct": case.crossfall_pct,
        "overrides": case.overrides,
        "published": case.published,
        "tables": list(case.tables),
        "parameters": parameters,
        "road": dict(road.metadata),
        "input_step_s": ROAD_SPACING_M / parameters["speed"],
        "lead_in_m": LEAD_IN_M,
        "section_m": SECTION_M,
        "generator": generator,
    }
    return json.loads(json.dumps(entry))  # as the manifest will read back: lists, not tuples


def last_axle(parameters: dict) -> float:
    """Station of the last axle of a vehicle built from parts [m behind the first]."""
    count = sum(1 for name in parameters if name.startswith("x_axle_"))
    return parameters[f"x_axle_{count}"]


def planned_parts_entry(case: Case, vehicle: ReferenceVehicle, generator: dict) -> dict:
    """The manifest entry of a case of a vehicle built from parts: its parameters are the
    parameter file's (under the FMU's names), its structure is recorded beside them."""
    from .multibody_articulated import read_vehicle_file

    structure, defaults = read_vehicle_file(vehicle.parameter_file)
    parameters = {**defaults, **case.parameters()}
    road = case_road(case, last_axle(parameters), vehicle.section_m)
    try:
        source = vehicle.parameter_file.relative_to(ROOT).as_posix()
    except ValueError:
        source = vehicle.parameter_file.name
    entry = {
        "name": case.name,
        "speed_kmh": case.speed_kmh,
        "iri": case.iri,
        "crossfall_pct": case.crossfall_pct,
        "overrides": case.overrides,
        "published": case.published,
        "tables": list(case.tables),
        "parameters": parameters,
        "vehicle": {"parameter_file": source, "structure": structure.as_json()},
        "road": dict(road.metadata),
        "input_step_s": ROAD_SPACING_M / parameters["speed"],
        "lead_in_m": LEAD_IN_M,
        "section_m": vehicle.section_m,
        "generator": generator,
    }
    return json.loads(json.dumps(entry))


def up_to_date(entry: dict, out: Path) -> bool:
    """The stored case has this entry and its files still match their checksums."""
    cases, hashes = recorded(out)
    name = entry["name"]
    return cases.get(name) == entry and not any(
        file_problem(out / f"{name}{suffix}", hashes) for suffix in CASE_FILE_SUFFIXES
    )


def _make(case: Case, entry: dict, out: Path, order: tuple[str, ...] = ()) -> str:
    """Simulate one case with Exudyn and store it (files and manifest entry together)."""
    parameters = entry["parameters"]
    if "vehicle" in entry:  # a vehicle built from parts
        from .multibody_articulated import Structure
        from .multibody_articulated import simulate as simulate_parts

        structure = Structure.from_json(entry["vehicle"]["structure"])
        road = case_road(case, last_axle(parameters), entry["section_m"])
        time = np.arange(road.x.size) * entry["input_step_s"]
        result = simulate_parts(parameters, structure, time, road.left, road.right, RECORD_EVERY_S)
    else:
        from .multibody import simulate

        road = case_road(case, parameters["a"] + parameters["b"])
        time = np.arange(road.x.size) * entry["input_step_s"]
        result = simulate(parameters, time, road.left, road.right, RECORD_EVERY_S)
    files = case_files(
        case.name, time, road.left, road.right, result.time_s, result.outputs, RECORD_EVERY_S
    )
    store_case(out, entry, files, list(order) or [c.name for c in CASES])
    return case.name


def run(args: argparse.Namespace) -> int:
    try:
        with interrupts.loading():
            import exudyn
    except ImportError as error:
        raise UsageError("make-reference needs Exudyn: pip install '.[reference]'") from error
    try:
        vehicle = reference_vehicle(args.vehicle)
    except (ValueError, FileNotFoundError) as error:
        raise UsageError(f"--vehicle: {error}") from error
    cases = vehicle.cases
    names = [n.strip() for n in args.cases.split(",")] if args.cases else []
    unknown = [n for n in names if n not in {c.name for c in cases}]
    if unknown:
        raise UsageError(
            f"--cases: no case named {', '.join(unknown)};"
            f" known: {', '.join(c.name for c in cases)}"
        )
    chosen = [c for c in cases if not names or c.name in names]
    if args.out is None:
        args.out = vehicle.traces
    output_folder(args.out)
    generator = generator_record("exudyn", exudyn.__version__, SOLVER, vehicle.model_file)
    if vehicle.parameter_file is None:
        defaults = FmuRunner(existing_fmu(args.fmu)).defaults()
        entries = {c.name: planned_entry(c, defaults, generator) for c in chosen}
    else:
        entries = {c.name: _parts_entry(c, vehicle, generator) for c in chosen}
    order = tuple(c.name for c in cases)
    todo = [c for c in chosen if args.force or not up_to_date(entries[c.name], args.out)]
    done = len(chosen) - len(todo)
    if done:
        print(
            f"{done} of {len(chosen)} cases up to date in {args.out} (--force regenerates them)",
            file=sys.stderr,
        )
    try:
        with worker_pool(args.workers) as pool:
            futures = [pool.submit(_make, c, entries[c.name], args.out, order) for c in todo]
            for future in as_completed(futures):
                done += 1
                print(
                    f"reference case {future.result()} stored ({done} of {len(chosen)})",
                    file=sys.stderr,
                    flush=True,
                )
    except KeyboardInterrupt:
        raise BatchInterrupted(done, len(chosen), "cases") from None
    print(f"{len(chosen)} cases in {args.out / 'manifest.json'}")
    return 0


def _parts_entry(case: Case, vehicle: ReferenceVehicle, generator: dict) -> dict:
    """planned_parts_entry, with a file the model cannot build as bad input."""
    from .multibody_articulated import VehicleModelError

    try:
        return planned_parts_entry(case, vehicle, generator)
    except (VehicleModelError, KeyError, ValueError, OSError) as error:
        raise UsageError(f"--vehicle {vehicle.parameter_file}: {error}") from error
