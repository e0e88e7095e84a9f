"""`python -m harness validate --fmu X.fmu --out DIR`: a vehicle FMU against the reference traces.

Runs the FMU on every stored case's inputs, computes the metrics of Tables D.1-D.8, sets them
beside the published Simulink-against-TruckSim values, writes DIR/report.md and report.html with
trace plots, and exits non-zero when a metric exceeds its limit, the FMU breaks the contract or
returns non-finite output.

Limit of a cell: max(published value, floor). The Fig. D.17 case (300 mm eccentric load) has
no published cell; it is reported against its floor for information and does not decide the
exit code. The published values are one model against
another on one road each; our pair of models differs in other details, so a floor stands under
every cell. Two sound models of one truck agree on the static loads and differ in how their
dynamic forces line up, so their disagreement is a fraction of the dynamic load:
- tyre forces and first-power aggregates: 10 % of the reference DLC (in %), at least 1 %. A
  model without the road's dynamics (constant static forces) errs by about 80 % of the DLC.
- fourth-power aggregates: four times that (a relative force error e is about 4e in the fourth
  power), at least 4 %.
- DLC: 8 %, the tolerance on DLC of the study's comparison (harness/study/against_published.py).

A vehicle with N axles (the N-axle convention, e.g. TractorSemitrailer) is validated against
traces of its own vehicle (reference_data/traces_semitrailer, multibody_articulated.py): every
wheel's force and DLC, A1 and A4 per side over all axles. No published cells exist for it, so
every limit is the floor. Without --traces, the folder is picked from the FMU: the truck's for
two axles, else the reference_data/traces_* folder whose vehicle has the FMU's axle stations
(its model name first). The FMU's parameter defaults must be the reference vehicle's.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..cli_common import (
    NATIVE_FMU,
    add_fmu_argument,
    add_vehicle_argument,
    existing_fmu,
    output_folder,
)
from ..runs.criteria import TYRES
from ..vehicles.contract import ContractError
from ..vehicles.fmu_runner import FmuRunError, FmuRunner
from .cases import RECORD_EVERY_S
from .metrics import metric_row, metrics, section_traces, side_wheels, tyre_dlc, wheel_stations
from .traces import ROOT, TRACES, TraceError, held_inputs, load_case, load_manifest

PUBLISHED = Path(__file__).resolve().parents[2] / "reference_data" / "appendix_d.csv"
FLOOR_MINIMUM = {"force": 1.0, "A1": 1.0, "A4": 4.0, "dlc": 8.0}
FLOOR_SHARE_OF_DLC = {"force": 0.10, "A1": 0.10, "A4": 0.40, "dlc": 0.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_fmu_argument(parser, "vehicle FMU to validate", NATIVE_FMU)
    add_vehicle_argument(parser)
    parser.add_argument("--out", type=Path, required=True, help="report folder")
    parser.add_argument(
        "--traces",
        type=Path,
        default=None,
        help="reference trace folder (default: reference_data/traces for a two-axle vehicle, else"
        " the reference_data/traces_* folder of the FMU's vehicle)",
    )
    parser.set_defaults(handler=run)


def floor(metric: str, reference_dlc: float) -> float:
    """The floor under a cell [%]: reference_dlc is that of the tyre, or the side's mean."""
    kind = metric.split("_")[0]
    return max(FLOOR_MINIMUM[kind], FLOOR_SHARE_OF_DLC[kind] * 100.0 * reference_dlc)


def limit(metric: str, published: float, reference_dlc: float) -> float:
    lowest = floor(metric, reference_dlc)
    return max(abs(published), lowest) if np.isfinite(published) else lowest


def _same_case(label: str) -> str:
    """Appendix D spells its columns inconsistently ('80 km/h', '80km/h', '80 kmh')."""
    return label.replace(" ", "").replace("kmh", "km/h").lower()


def reference_vehicle_of(manifest: dict) -> dict | None:
    """The manifest's vehicle built from parts ({"parameter_file", "structure"}), None for the
    two-axle truck."""
    return manifest["cases"][0].get("vehicle")


def _axle_stations(parameters: dict) -> list[float]:
    count = sum(1 for name in parameters if name.startswith("x_axle_"))
    return [float(parameters[f"x_axle_{i}"]) for i in range(1, count + 1)]


def default_traces(fmu: Path, vehicle_file: Path | None = None) -> Path:
    """The reference trace folder of the FMU's vehicle (module doc)."""
    runner = FmuRunner(fmu, vehicle_file)
    if runner.layout.labels == TYRES:
        return TRACES
    stations = runner.layout.axle_positions(runner.defaults())
    matches = []
    for folder in sorted((ROOT / "reference_data").glob("traces_*")):
        try:
            manifest = load_manifest(folder)
        except TraceError:
            continue
        vehicle = reference_vehicle_of(manifest)
        if vehicle is None:
            continue
        theirs = _axle_stations(manifest["cases"][0]["parameters"])
        if len(theirs) == len(stations) and np.allclose(theirs, stations, rtol=0, atol=1e-9):
            named = vehicle["structure"]["name"] == runner.md.modelName
            matches.append((not named, folder))
    if not matches:
        raise TraceError(
            f"no reference traces in {ROOT / 'reference_data'} are of a vehicle with"
            f" {fmu.name}'s {len(stations)} axles at {', '.join(f'{x:g}' for x in stations)} m:"
            " give --traces, or make them with 'python -m harness make-reference --vehicle"
            " <parameter file>.toml'"
        )
    return min(matches)[1]


def _check_parts_vehicle(runner: FmuRunner, manifest: dict, traces: Path) -> list[str]:
    """The FMU must be the reference's vehicle: its axles at the same stations and its defaults
    the reference's parameters (those it has; speed, crossfall and case overrides aside).
    Returns the wheel labels."""
    first = manifest["cases"][0]
    stations = _axle_stations(first["parameters"])
    labels = [f"{i}{side}" for i in range(1, len(stations) + 1) for side in "lr"]
    name = runner.path.name
    if list(runner.layout.labels) != labels:
        raise ContractError(
            f"{name} has {len(runner.layout.axles)} axles: the reference traces in {traces} are"
            f" of a vehicle with {len(stations)}"
        )
    defaults = runner.defaults()
    ours = runner.layout.axle_positions(defaults)
    if not np.allclose(ours, stations, rtol=0, atol=1e-9):
        raise ContractError(
            f"{name} has its axles at {', '.join(f'{x:g}' for x in ours)} m, the reference"
            f" vehicle in {traces} at {', '.join(f'{x:g}' for x in stations)} m"
        )
    set_by_cases = {"speed", "crossfall"}
    for case in manifest["cases"]:
        set_by_cases.update(case.get("overrides", {}))
    different = [
        f"{k} = {defaults[k]:g} (reference {v:g})"
        for k, v in first["parameters"].items()
        if k in defaults
        and k not in set_by_cases
        and not math.isclose(defaults[k], v, rel_tol=1e-12)
    ]
    if different:
        raise ContractError(
            f"{name} is not the vehicle of the reference traces in {traces}: its defaults differ"
            f" in {len(different)} parameters: {'; '.join(different[:5])}"
        )
    return labels


def evaluate(
    fmu: Path,
    traces: Path | None = None,
    vehicle_file: Path | None = None,
    overrides: dict[str, float] | None = None,
) -> tuple[pd.DataFrame, dict]:
    """Metrics of every case: one row per (case, metric), and the traces for the plots.

    traces: None picks the folder of the FMU's vehicle (default_traces). overrides: FMU
    parameters set in every case on top of the case's own (a deliberately changed FMU)."""
    if traces is None:
        traces = default_traces(fmu, vehicle_file)
    manifest = load_manifest(traces)
    runner = FmuRunner(fmu, vehicle_file)
    parts_vehicle = reference_vehicle_of(manifest)
    if parts_vehicle is None and runner.layout.labels != TYRES:
        raise ContractError(
            f"{fmu.name} has {len(runner.layout.axles)} axles: the reference traces in {traces}"
            " are of the two-axle truck"
        )
    labels = list(TYRES)
    if parts_vehicle is not None:
        labels = _check_parts_vehicle(runner, manifest, traces)
    published = pd.read_csv(PUBLISHED)
    rows, plots = [], {}
    skipped: list[str] = []
    for meta in manifest["cases"]:
        case = load_case(meta["name"], traces, manifest)
        overrides_of_case = {k: case.parameters[k] for k in case.meta.get("overrides", {})}
        overrides_of_case.update(overrides or {})
        missing = [k for k in overrides_of_case if k not in runner.parameter_names]
        if missing:  # a case the FMU cannot be set up for: said, not run
            skipped.append(f"{case.name}: {fmu.name} has no parameter {', '.join(missing)}")
            continue
        left, right, step = held_inputs(case)
        diagnostics = set(runner.layout.diagnostics)
        if parts_vehicle is not None:  # the model's own diagnostics (roll_tractor, Fy_3, ...)
            diagnostics |= set(runner.output_names) - set(runner.layout.force_outputs)
        extra = [n for n in case.reference.columns if n in diagnostics]
        result = runner.drive(
            left,
            right,
            step,
            case.parameters["speed"],
            case.parameters["crossfall"],
            overrides_of_case,
            extra,
        )
        series = {f"Fz_{label}": force for label, force in result.forces.items()}
        series.update({n: result.outputs[n] for n in extra})
        names = [n for n in case.reference.columns if n in series]
        ref_time = case.reference.time.to_numpy()
        ours = {n: np.interp(ref_time, result.time_s, series[n]) for n in names}
        reference = {n: case.reference[n].to_numpy() for n in names}
        speed = case.parameters["speed"]
        if parts_vehicle is None:
            wheelbase = case.parameters["a"] + case.parameters["b"]
        else:
            wheelbase = wheel_stations(labels, _axle_stations(case.parameters))
        geometry = (
            speed,
            wheelbase,
            case.meta["lead_in_m"],
            case.meta["section_m"],
            RECORD_EVERY_S,
        )
        section_ours = section_traces(ref_time, ours, *geometry)
        section_reference = section_traces(ref_time, reference, *geometry)
        values = metrics(section_ours, section_reference)
        dlc = tyre_dlc(section_reference)
        for metric, value in values.items():
            flat_table, crossfall_table, row = metric_row(metric)
            table = ""
            if case.meta["tables"]:
                table = flat_table if case.meta["tables"][0] == "D.1" else crossfall_table
            value_published = np.nan  # the published cells are of the two-axle truck
            if parts_vehicle is None:
                match = published[
                    (published.table == table)
                    & (published.row == row)
                    & (published.case.map(_same_case) == _same_case(case.meta["published"]))
                ]
                value_published = float(match.value.iloc[0]) if len(match) else np.nan
            key = metric.split("_", 1)[1]
            if len(key) > 1:  # a wheel
                cell_dlc = dlc[key]
            else:  # a side: the mean of its wheels
                wheels = side_wheels(dlc, key)
                cell_dlc = sum(dlc[w] for w in wheels) / len(wheels)
            rows.append(
                {
                    "case": case.name,
                    "table": table or "Fig. D.17",
                    "metric": metric,
                    "ours": value,
                    "published": value_published,
                    "limit": limit(metric, value_published, cell_dlc),
                }
            )
        plots[case.name] = (ref_time, ours, reference, case)
    if not rows:
        raise ContractError(f"no reference case can be run: {'; '.join(skipped)}")
    table = pd.DataFrame(rows)
    magnitude = table.ours.abs()
    table["within"] = np.isfinite(table.ours) & (magnitude <= table["limit"])
    # Fig. D.17 has no published cell to accept against: reported against its floor only.
    table["accepted"] = table.table != "Fig. D.17"
    table.attrs["vehicle"] = None if parts_vehicle is None else parts_vehicle["structure"]["name"]
    table.attrs["traces"] = str(traces)
    table.attrs["skipped"] = skipped
    table.attrs["layout"] = runner.layout.describe()
    return table, plots


def run(args: argparse.Namespace) -> int:
    from .report import write_report

    output_folder(args.out)
    if args.traces is not None:
        load_manifest(args.traces)  # damaged reference data is bad input (exit 2), not a failure
    fmu = existing_fmu(args.fmu)
    traces = args.traces
    try:
        if traces is None:  # the FMU's vehicle's; none of it is bad input (TraceError, exit 2)
            traces = default_traces(fmu, args.vehicle)
            load_manifest(traces)
        table, plots = evaluate(fmu, traces, args.vehicle)
    except (ContractError, FmuRunError) as error:  # the FMU under test fails: exit 1
        print(f"validation failed: {' '.join(str(error).split())}", file=sys.stderr)
        return 1
    write_atomically(args.out / "metrics.csv", table.to_csv(index=False))
    report = write_report(table, plots, args.fmu, args.out)
    failed = table[~table.within & table.accepted]
    indicative = table[~table.within & ~table.accepted]
    if table.attrs.get("vehicle"):
        print(
            f"wrote {report} and {report.with_suffix('.html')}: {int(table.accepted.sum())}"
            f" metrics of {table.attrs['vehicle']} against {traces} (no published cells: each"
            f" against its floor), {len(failed)} over their limit"
        )
    else:
        print(
            f"wrote {report} and {report.with_suffix('.html')}: {int(table.accepted.sum())}"
            f" metrics with published cells, {len(failed)} over their limit; Fig. D.17 case"
            f" (indicative): {len(indicative)} over the floor"
        )
    print(f"vehicle: {table.attrs['layout']}")
    for note in table.attrs["skipped"]:
        print(f"not run: case {note}", file=sys.stderr)
    for _, row in failed.head(10).iterrows():
        print(
            f"  {row.case} {row.metric}: {row.ours:.3g} % > limit {row['limit']:.3g} %",
            file=sys.stderr,
        )
    return 1 if len(failed) else 0
