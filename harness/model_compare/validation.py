"""Each model's `harness validate` inside compare, stored as it finishes, so that a rerun after
Ctrl-C reuses the finished ones instead of starting over.

A validation follows from the model (its FMU's sha256, vehicle file and settings: a model's
--with settings are set in every case; its --per-cell values, which belong to grid cells, are
not), the reference traces (their manifest, which
holds every trace file's sha256), the published Table D values and the harness's code (all of
it: a change anywhere costs a few seconds per model, a stale verdict would cost more); the
model's label names its report folder. A stored validation is keyed by the sha256 of all of
these and kept in DIR/validation/runs/<key>.json by the run store's own machinery
(sweep.ResultStore): written atomically with the sha256 of its content; a damaged file is named
in a warning, moved to validation/runs/damaged/ and the validation computed again. It is reused
only while the report it wrote (validation/<label>/report.html) is still the one it wrote.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict, fields
from functools import lru_cache
from pathlib import Path

from ..cli_common import output_folder
from ..reference.report import write_report as write_validation_report
from ..reference.traces import TRACES, TraceError
from ..reference.validate import PUBLISHED, evaluate
from ..runs.code_version import PACKAGE
from ..runs.interrupts import BatchInterrupted
from ..runs.sweep import ResultStore
from ..vehicles.contract import ContractError
from ..vehicles.fmu_runner import FmuRunError, file_sha256
from .models import Model, slug
from .report import ModelValidation

#: Marks a stored validation: {"format", "key", "row", "sha256" of the row}, as a run file.
VALIDATION_FORMAT = "road-damage compare validation 1"
FIELDS = tuple(f.name for f in fields(ModelValidation))
ROW_FIELDS = {"key", "report_sha256", *FIELDS}


@lru_cache(maxsize=1)
def _inputs_digest() -> str:
    """sha256 of the reference data and the harness code a validation's verdict rests on."""
    digest = hashlib.sha256()
    manifests = sorted(TRACES.parent.glob("traces*/manifest.json"))
    for path in [*manifests, PUBLISHED, *sorted(PACKAGE.rglob("*.py"))]:
        digest.update(str(path.relative_to(PACKAGE.parent)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def validation_key(model: Model) -> str:
    """The key of a model's stored validation: it changes with anything its verdict rests on."""
    text = json.dumps([VALIDATION_FORMAT, model.identity, model.label, _inputs_digest()])
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class ValidationStore(ResultStore):
    """Finished validations of one compare folder, checked like its run files."""

    FORMAT = VALIDATION_FORMAT
    FIELDS = tuple(sorted(ROW_FIELDS))
    ITEM = "validation"

    def __init__(self, out: Path) -> None:
        super().__init__(out / "validation")


def _report_sha256(out: Path, report: str) -> str:
    """sha256 of the report a validation wrote ('' when it wrote none: it could not run)."""
    path = out / report
    return file_sha256(path) if path.is_file() else ""


def _validate(model: Model, out: Path) -> ModelValidation:
    runner = model.runner
    folder = output_folder(out / "validation" / slug(model.label))
    try:
        table, plots = evaluate(
            runner.path, vehicle_file=runner.vehicle_file, overrides=model.settings or None
        )
    except (ContractError, FmuRunError, TraceError) as error:  # no reference for it, or it fails
        message = " ".join(str(error).split())
        return ModelValidation(False, 0, 0, f"could not run: {message}", "-")
    write_validation_report(table, plots, runner.path, folder)
    accepted = table[table.accepted].copy()
    accepted["ratio"] = accepted.ours.abs() / accepted["limit"]
    worst = accepted.loc[accepted.ratio.idxmax()]
    return ModelValidation(
        passed=bool(accepted.within.all()),
        metrics=len(accepted),
        over=int((~accepted.within).sum()),
        worst=f"{worst.case} {worst.metric}: {worst.ours:.3g} % (limit {worst['limit']:.3g} %)",
        report=str((folder / "report.html").relative_to(out)),
    )


def _stored_or_new(store: ValidationStore, model: Model, out: Path) -> ModelValidation:
    label = model.label
    key = validation_key(model)
    row = store.get(key)
    if row is not None and _report_sha256(out, row["report"]) == row["report_sha256"]:
        print(f"{label}: validation stored earlier, reused", file=sys.stderr)
        return ModelValidation(**{name: row[name] for name in FIELDS})
    print(f"{label}: validation against the multibody reference", file=sys.stderr)
    validation = _validate(model, out)
    report_sha256 = _report_sha256(out, validation.report)
    store.add({"key": key, "report_sha256": report_sha256, **asdict(validation)})
    return validation


def validate_models(models: list[Model], out: Path) -> dict[str, ModelValidation]:
    """Each model's validation, stored or computed; on Ctrl-C the finished ones stay stored."""
    store = ValidationStore(out)
    done: dict[str, ModelValidation] = {}
    for model in models:
        try:
            done[model.label] = _stored_or_new(store, model, out)
        except KeyboardInterrupt:
            raise BatchInterrupted(len(done), len(models), "validations") from None
    return done
