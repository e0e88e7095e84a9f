"""`python -m harness make-reference`: regenerate the reference traces with the Exudyn model.

Each case is stored with its manifest entry as soon as it is done, so a killed run keeps what it
finished, and the same command resumes: a case whose entry (parameters, road, generator) is
unchanged and whose files match their checksums is skipped.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import as_completed
from pathlib import Path

import numpy as np

from .. import interrupts
from ..cli_common import UsageError, add_fmu_argument, existing_fmu, output_folder, positive_int
from ..fmu_runner import FmuRunner
from ..interrupts import BatchInterrupted
from ..road.generator import RoadSpec, generate
from ..worker_pool import worker_pool
from .cases import CASES, LEAD_IN_M, RECORD_EVERY_S, ROAD_SPACING_M, SECTION_M, Case
from .traces import (
    CASE_FILE_SUFFIXES,
    TRACES,
    case_files,
    file_problem,
    generator_record,
    recorded,
    store_case,
)

SOLVER = "TrapezoidalIndex2, 0.5 ms"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--out", type=Path, default=TRACES, help="trace folder (default: reference_data/traces)"
    )
    add_fmu_argument(parser, "FMU whose parameter defaults (Table C.1) describe the truck")
    parser.add_argument("--cases", help="comma-separated case names (default: all)")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
    )
    parser.add_argument(
        "--force", action="store_true", help="regenerate cases that are already up to date"
    )
    parser.set_defaults(handler=run)


def case_road(case: Case, wheelbase_m: float):
    run_out = math.ceil((wheelbase_m + 1.0) / ROAD_SPACING_M) * ROAD_SPACING_M
    return generate(
        RoadSpec(
            iri=case.iri,
            seed=case.seed,
            relation="source",
            length_m=SECTION_M,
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


def up_to_date(entry: dict, out: Path) -> bool:
    """The stored case has this entry and its files still match their checksums."""
    cases, hashes = recorded(out)
    name = entry["name"]
    return cases.get(name) == entry and not any(
        file_problem(out / f"{name}{suffix}", hashes) for suffix in CASE_FILE_SUFFIXES
    )


def _make(case: Case, entry: dict, out: Path) -> str:
    """Simulate one case with Exudyn and store it (files and manifest entry together)."""
    from .multibody import simulate

    parameters = entry["parameters"]
    road = case_road(case, parameters["a"] + parameters["b"])
    time = np.arange(road.x.size) * entry["input_step_s"]
    result = simulate(parameters, time, road.left, road.right, RECORD_EVERY_S)
    files = case_files(
        case.name, time, road.left, road.right, result.time_s, result.outputs, RECORD_EVERY_S
    )
    store_case(out, entry, files, [c.name for c in CASES])
    return case.name


def run(args: argparse.Namespace) -> int:
    try:
        with interrupts.loading():
            import exudyn
    except ImportError as error:
        raise UsageError("make-reference needs Exudyn: pip install '.[reference]'") from error
    names = [n.strip() for n in args.cases.split(",")] if args.cases else []
    unknown = [n for n in names if n not in {c.name for c in CASES}]
    if unknown:
        raise UsageError(
            f"--cases: no case named {', '.join(unknown)};"
            f" known: {', '.join(c.name for c in CASES)}"
        )
    chosen = [c for c in CASES if not names or c.name in names]
    defaults = FmuRunner(existing_fmu(args.fmu)).defaults()
    output_folder(args.out)
    generator = generator_record("exudyn", exudyn.__version__, SOLVER)
    entries = {c.name: planned_entry(c, defaults, generator) for c in chosen}
    todo = [c for c in chosen if args.force or not up_to_date(entries[c.name], args.out)]
    done = len(chosen) - len(todo)
    if done:
        print(
            f"{done} of {len(chosen)} cases up to date in {args.out} (--force regenerates them)",
            file=sys.stderr,
        )
    try:
        with worker_pool(args.workers) as pool:
            futures = [pool.submit(_make, c, entries[c.name], args.out) for c in todo]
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
