"""`python -m harness make-reference`: regenerate the reference traces with the Exudyn model."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ..cli_common import UsageError, add_fmu_argument, existing_fmu, output_folder, positive_int
from ..fmu_runner import FmuRunner
from ..road.generator import RoadSpec, generate
from ..worker_pool import worker_pool
from .cases import CASES, LEAD_IN_M, RECORD_EVERY_S, ROAD_SPACING_M, SECTION_M, Case
from .traces import TRACES, write_case, write_manifest


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=TRACES, help="trace folder")
    add_fmu_argument(parser, "FMU whose parameter defaults (Table C.1) describe the truck")
    parser.add_argument("--cases", help="comma-separated case names (default: all)")
    parser.add_argument(
        "--workers", type=positive_int, default=None, help="processes (default: all cores)"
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


def _make(case: Case, defaults: dict, out: Path) -> dict:
    from .multibody import simulate

    parameters = {**defaults, **case.parameters()}
    road = case_road(case, parameters["a"] + parameters["b"])
    step = ROAD_SPACING_M / parameters["speed"]
    time = np.arange(road.x.size) * step
    result = simulate(parameters, time, road.left, road.right, RECORD_EVERY_S)
    write_case(
        out, case.name, time, road.left, road.right, result.time_s, result.outputs, RECORD_EVERY_S
    )
    return {
        "name": case.name,
        "speed_kmh": case.speed_kmh,
        "iri": case.iri,
        "crossfall_pct": case.crossfall_pct,
        "overrides": case.overrides,
        "published": case.published,
        "tables": list(case.tables),
        "parameters": parameters,
        "road": dict(road.metadata),
        "input_step_s": step,
        "lead_in_m": LEAD_IN_M,
        "section_m": SECTION_M,
    }


def run(args: argparse.Namespace) -> int:
    try:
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
    with worker_pool(args.workers) as pool:
        futures = [pool.submit(_make, case, defaults, args.out) for case in chosen]
        metas = []
        for case, future in zip(chosen, futures):
            metas.append(future.result())
            print(f"reference case {case.name} done", file=sys.stderr, flush=True)
    previous = {}
    manifest_path = args.out / "manifest.json"
    if manifest_path.is_file() and args.cases:
        import json

        previous = {c["name"]: c for c in json.loads(manifest_path.read_text())["cases"]}
    merged = {**previous, **{m["name"]: m for m in metas}}
    ordered = [merged[c.name] for c in CASES if c.name in merged]
    path = write_manifest(
        args.out,
        ordered,
        {"tool": "exudyn", "version": exudyn.__version__, "solver": "TrapezoidalIndex2, 0.5 ms"},
    )
    print(f"wrote {len(metas)} cases and {path}")
    return 0
