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
- DLC: 8 %, the tolerance on DLC of the study's comparison (harness/compare.py).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..cli_common import add_fmu_argument, add_vehicle_argument, existing_fmu, output_folder
from ..contract import ContractError
from ..criteria import TYRES
from ..fmu_runner import FmuRunError, FmuRunner
from .cases import RECORD_EVERY_S
from .metrics import ROWS, metrics, section_traces, tyre_dlc
from .traces import TRACES, held_inputs, load_case, load_manifest

PUBLISHED = Path(__file__).resolve().parents[2] / "reference_data" / "appendix_d.csv"
FLOOR_MINIMUM = {"force": 1.0, "A1": 1.0, "A4": 4.0, "dlc": 8.0}
FLOOR_SHARE_OF_DLC = {"force": 0.10, "A1": 0.10, "A4": 0.40, "dlc": 0.0}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_fmu_argument(parser, "vehicle FMU to validate")
    add_vehicle_argument(parser)
    parser.add_argument("--out", type=Path, required=True, help="report folder")
    parser.add_argument("--traces", type=Path, default=TRACES, help="reference trace folder")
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


def evaluate(
    fmu: Path, traces: Path = TRACES, vehicle_file: Path | None = None
) -> tuple[pd.DataFrame, dict]:
    """Metrics of every case: one row per (case, metric), and the traces for the plots."""
    manifest = load_manifest(traces)
    runner = FmuRunner(fmu, vehicle_file)
    if runner.layout.labels != TYRES:
        raise ContractError(
            f"{fmu.name} has {len(runner.layout.axles)} axles: the reference traces in {traces}"
            " are of the two-axle truck"
        )
    published = pd.read_csv(PUBLISHED)
    rows, plots = [], {}
    for meta in manifest["cases"]:
        case = load_case(meta["name"], traces, manifest)
        overrides = {k: case.parameters[k] for k in case.meta.get("overrides", {})}
        missing = [k for k in overrides if k not in runner.parameter_names]
        if missing:
            raise ContractError(
                f"{fmu.name} has no parameter {', '.join(missing)}, which case {case.name} needs"
            )
        left, right, step = held_inputs(case)
        extra = [n for n in case.reference.columns if n in runner.layout.diagnostics]
        result = runner.drive(
            left,
            right,
            step,
            case.parameters["speed"],
            case.parameters["crossfall"],
            overrides,
            extra,
        )
        traces = {f"Fz_{label}": force for label, force in result.forces.items()}
        traces.update({n: result.outputs[n] for n in extra})
        names = [n for n in case.reference.columns if n in traces]
        ref_time = case.reference.time.to_numpy()
        ours = {n: np.interp(ref_time, result.time_s, traces[n]) for n in names}
        reference = {n: case.reference[n].to_numpy() for n in names}
        speed = case.parameters["speed"]
        wheelbase = case.parameters["a"] + case.parameters["b"]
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
            flat_table, crossfall_table, row = ROWS[metric]
            table = ""
            if case.meta["tables"]:
                table = flat_table if case.meta["tables"][0] == "D.1" else crossfall_table
            match = published[
                (published.table == table)
                & (published.row == row)
                & (published.case.map(_same_case) == _same_case(case.meta["published"]))
            ]
            value_published = float(match.value.iloc[0]) if len(match) else np.nan
            key = metric.split("_")[1]
            cell_dlc = dlc[key] if len(key) == 2 else (dlc[f"f{key}"] + dlc[f"r{key}"]) / 2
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
    table = pd.DataFrame(rows)
    magnitude = table.ours.abs()
    table["within"] = np.isfinite(table.ours) & (magnitude <= table["limit"])
    # Fig. D.17 has no published cell to accept against: reported against its floor only.
    table["accepted"] = table.table != "Fig. D.17"
    return table, plots


def run(args: argparse.Namespace) -> int:
    from .report import write_report

    output_folder(args.out)
    load_manifest(args.traces)  # damaged reference data is bad input (exit 2), not a failure
    try:
        table, plots = evaluate(existing_fmu(args.fmu), args.traces, args.vehicle)
    except (ContractError, FmuRunError) as error:  # the FMU under test fails: exit 1
        print(f"validation failed: {' '.join(str(error).split())}", file=sys.stderr)
        return 1
    write_atomically(args.out / "metrics.csv", table.to_csv(index=False))
    report = write_report(table, plots, args.fmu, args.out)
    failed = table[~table.within & table.accepted]
    indicative = table[~table.within & ~table.accepted]
    print(
        f"wrote {report} and {report.with_suffix('.html')}: {int(table.accepted.sum())}"
        f" metrics with published cells, {len(failed)} over their limit; Fig. D.17 case"
        f" (indicative): {len(indicative)} over the floor"
    )
    for _, row in failed.head(10).iterrows():
        print(
            f"  {row.case} {row.metric}: {row.ours:.3g} % > limit {row['limit']:.3g} %",
            file=sys.stderr,
        )
    return 1 if len(failed) else 0
