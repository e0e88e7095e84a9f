"""The models a comparison puts side by side: an FMU with its vehicle file and settings of its own.

One FMU can be several models: QuarterCarNative on the 9-DoF truck's static loads and on
rigid-body loads are two (`--fmu Q.fmu --with static_loads=rigid`). A model's settings are FMU
parameters set in every run of that model on top of the grid's; `--per-cell FILE` sets
parameters per grid cell (weigh-in-motion loads per crossfall, say). A parameter whose FMU
description names its codes ("codes: 0 truck, 1 quasi_static, ...", the project's FMUs do)
takes a code's name.
"""

from __future__ import annotations

import argparse
import json
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

from ..cli_common import UsageError
from ..runs.run import RunSpec
from ..vehicles.fmu_runner import FmuRunner, RunInputError

#: How the project's FMUs name the codes of a parameter that picks a variant
#: (vehicle_fmi.parameters.codes_text).
CODES = re.compile(r"codes: (\d+ \w+(?:, \d+ \w+)*)")
#: The cell columns a --per-cell table may key its rows by (the comparison's CELL).
CELL_KEYS = ("variant", "speed_kmh", "iri", "crossfall_pct")


@dataclass
class ModelArguments:
    """What the command line says of one model, in order: --fmu, then its --vehicle, --with,
    --per-cell."""

    fmu: Path
    vehicle: Path | None = None
    settings: list[str] = field(default_factory=list)
    per_cell: Path | None = None


class ModelAction(argparse.Action):
    """--fmu starts a model; --vehicle, --with and --per-cell add to the one just before."""

    def __call__(self, parser, namespace, value, option_string=None):
        models = list(getattr(namespace, self.dest, None) or [])
        if option_string == "--fmu":
            setattr(namespace, self.dest, [*models, ModelArguments(value)])
            return
        if not models:
            parser.error(f"{option_string} {value}: give it after the --fmu it belongs to")
        model = models[-1]
        if option_string == "--with":
            model.settings.append(value)
        elif getattr(model, _FIELD[option_string]) is not None:
            parser.error(f"{option_string} given twice for --fmu {model.fmu}")
        else:
            setattr(model, _FIELD[option_string], value)


_FIELD = {"--vehicle": "vehicle", "--per-cell": "per_cell"}


@dataclass
class Model:
    """One model of the comparison: its runner, its settings (FMU parameter -> SI value or
    code), the words they were given in (for the label), its per-cell table and its label."""

    runner: FmuRunner
    settings: dict[str, float]
    setting_words: dict[str, str]
    per_cell: pd.DataFrame | None = None
    per_cell_file: Path | None = None
    label: str = ""

    @property
    def identity(self) -> str:
        """What tells two models apart: the FMU (and vehicle file), the settings, the table."""
        table = None if self.per_cell is None else self.per_cell.to_json(orient="records")
        return json.dumps([self.runner.identity, sorted(self.settings.items()), table])

    def specs(self, grid_specs: list[RunSpec]) -> list[RunSpec]:
        """The grid's runs with this model's settings (and per-cell values) on top."""
        return [
            replace(
                spec,
                overrides=tuple(sorted({**dict(spec.overrides), **self.values_at(spec)}.items())),
            )
            for spec in grid_specs
        ]

    @property
    def parameter_names(self) -> set[str]:
        """The FMU parameters the model sets itself: its settings and its table's columns."""
        table = set() if self.per_cell is None else set(parameter_columns(self.per_cell))
        return set(self.settings) | table

    def values_at(self, spec: RunSpec) -> dict[str, float]:
        """The model's parameter values in the cell of spec: settings, then the table's row."""
        values = dict(self.settings)
        if self.per_cell is not None:
            values.update(_row_of(self.per_cell, spec, self.per_cell_file))
        return values


def choice_codes(runner: FmuRunner, name: str) -> dict[str, int]:
    """The named codes of the FMU's parameter `name` (from its description), or {}."""
    variable = runner.variables.get(name)
    found = CODES.search(getattr(variable, "description", None) or "")
    if not found:
        return {}
    pairs = (item.split(" ") for item in found.group(1).split(", "))
    return {word: int(code) for code, word in pairs}


def parse_settings(runner: FmuRunner, items: list[str], grid_options: dict[str, str]) -> tuple:
    """--with NAME=VALUE of one model -> ({name: value}, {name: the words given})."""
    values, words = {}, {}
    for item in items:
        name, equals, text = (part.strip() for part in item.partition("="))
        if not (name and equals and text):
            raise UsageError(f"--with {item!r}: expected NAME=VALUE")
        if name in grid_options:
            raise UsageError(f"--with {item!r}: '{name}' has its own option, {grid_options[name]}")
        if name in values:
            raise UsageError(f"--with {name} is given twice for {runner.path.name}")
        runner.check_parameters({name: 0.0})  # the name first: then what its value may be
        codes = choice_codes(runner, name)
        if text in codes:
            values[name] = float(codes[text])
        else:
            try:
                values[name] = float(text)
            except ValueError:
                named = f" (or one of its codes' names: {', '.join(codes)})" if codes else ""
                raise UsageError(f"--with {item!r}: {text!r} is not a number{named}") from None
            if not math.isfinite(values[name]):
                raise UsageError(f"--with {item!r}: {text!r} is not finite")
        words[name] = text
    runner.check_parameters(values)
    return values, words


def parameter_columns(table: pd.DataFrame) -> list[str]:
    """The columns of a --per-cell table that are FMU parameters (not the cell's keys)."""
    return [c for c in table.columns if c not in CELL_KEYS]


def read_per_cell(path: Path, runner: FmuRunner, grid_options: dict[str, str]) -> pd.DataFrame:
    """A --per-cell table: key columns among CELL_KEYS (none: one row for every cell), the
    others FMU parameters (numbers, or a code's name where the FMU names its codes)."""
    where = f"--per-cell {path}"
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as error:
        raise UsageError(f"{where}: not a readable CSV ({error})") from None
    keys = [c for c in table.columns if c in CELL_KEYS]
    parameters = parameter_columns(table)
    if table.empty or not parameters:
        raise UsageError(
            f"{where}: needs rows, and columns of FMU parameters beside the cell's"
            f" ({', '.join(CELL_KEYS)})"
        )
    if clash := [c for c in parameters if c in grid_options]:
        raise UsageError(
            f"{where}: column {clash[0]!r} is set by the grid ({grid_options[clash[0]]});"
            f" key the rows by {', '.join(CELL_KEYS)} instead"
        )
    try:
        runner.check_parameters({name: 0.0 for name in parameters})
    except RunInputError as error:
        raise UsageError(f"{where}: {error}") from None
    for name in parameters:  # a code's name -> its code
        codes = choice_codes(runner, name)
        table[name] = table[name].map(lambda v, codes=codes: codes.get(str(v).strip(), v))
    numbers = table[[c for c in table.columns if c != "variant"]].apply(
        pd.to_numeric, errors="coerce"
    )
    bad = numbers.isna() | ~numbers.apply(lambda c: c.map(math.isfinite))
    if bad.any().any():
        row, column = next((r, c) for c in bad.columns for r in bad.index if bad.at[r, c])
        raise UsageError(f"{where}: row {row + 2}, column {column}: not a finite number")
    if table.duplicated(subset=keys).any() if keys else len(table) > 1:
        raise UsageError(
            f"{where}: two rows for one cell ({', '.join(keys)})"
            if keys
            else f"{where}: without cell columns ({', '.join(CELL_KEYS)}) it holds one row,"
            " for every cell"
        )
    table[numbers.columns] = numbers
    return table


def _row_of(table: pd.DataFrame, spec: RunSpec, path: Path | None) -> dict[str, float]:
    keys = [c for c in table.columns if c in CELL_KEYS]
    cell = {"variant": spec.variant, "speed_kmh": spec.speed_kmh, "iri": spec.iri}
    cell["crossfall_pct"] = spec.crossfall_pct
    match = pd.Series(True, index=table.index)
    for key in keys:
        column = table[key]
        match &= column == cell[key] if key == "variant" else (column - cell[key]).abs() < 1e-9
    if match.sum() != 1:
        where = ", ".join(
            f"{k} {cell[k]:g}" if k != "variant" else f"variant {cell[k]}" for k in keys
        )
        raise UsageError(f"--per-cell {path}: no row for the cell {where}")
    row = table[match].iloc[0]
    return {c: float(row[c]) for c in parameter_columns(table)}


def model_labels(runners: list[FmuRunner]) -> list[str]:
    """File stems; where two FMUs share one, the sha256 tells them apart."""
    return _told_apart([r.path.stem for r in runners], runners)


def label_models(models: list[Model]) -> None:
    """File stems with the settings as given; where two share a label, the sha256 tells."""
    labels = []
    for model in models:
        words = [f"{k}={v}" for k, v in model.setting_words.items()]
        if model.per_cell_file is not None:
            words.append(f"per cell: {model.per_cell_file.name}")
        stem = model.runner.path.stem
        labels.append(f"{stem} ({', '.join(words)})" if words else stem)
    for model, label in zip(models, _told_apart(labels, [m.runner for m in models])):
        model.label = label


def _told_apart(labels: list[str], runners: list[FmuRunner]) -> list[str]:
    """Each label, with its FMU's sha256 (8 digits) where another label is the same."""
    return [
        label if labels.count(label) == 1 else f"{label} {runner.sha256[:8]}"
        for label, runner in zip(labels, runners)
    ]


def slug(label: str) -> str:
    """A folder name for a label: its letters, digits, dots and dashes, the rest _."""
    return re.sub(r"[^A-Za-z0-9.\-]+", "_", label).strip("_")
