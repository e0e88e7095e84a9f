"""The reference case each FMU of build.py ships as documentation/<Name>_ref.csv, as
Reference-FMUs do: a short standard run any host can repeat, so that a host (or another build
machine) can be checked against the FMU's own numbers.

The case, for a vehicle (an FMU with the input `road_left`):

- 3 s from t = 0 in communication steps of 10 ms (10 000 000 ns: exact in hosts that count
  whole nanoseconds), 300 steps;
- parameter `crossfall` = 0.02, every other parameter at its default;
- input `road_left` = 0 m up to t = 0.5 s and 0.01 m from there on: set to 0.01 at the
  communication point t = 0.5 s (step 50), so the step from 0.5 s to 0.51 s is the first to see
  it; every other input (`road_right`, the geometry inputs) 0;
- every output, at t = 0 (after initialisation) and after each step: 301 rows.

For RoadProfile (no inputs): its outputs over the same 3 s at its defaults (the shipped road
at its default speed).

The CSV's header is `"time","<output>",...` with the outputs in modelDescription.xml order; the
numbers are written with repr (shortest round trip), so reading them back gives the doubles
fmpy returned. The time column is the communication point k * 10 ms, written as the double
nearest to it: hosts compute their times each their own way (fmpy k * 0.01, libcosim in
nanoseconds, ecos adds up its step), so rows are matched by their index.

The reference is what fmpy gives with this build: a regression and cross-host reference, not a
check of the physics.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

STEP_NS = 10_000_000
STEP_S = STEP_NS / 1e9
STEPS = 300
STOP_TIME_S = STEPS * STEP_NS / 1e9
CROSSFALL = 0.02
#: The input that steps, at which communication point, to what height [m].
STEP_INPUT = "road_left"
STEP_AT = 50
STEP_TIME_S = STEP_AT * STEP_NS / 1e9
STEP_HEIGHT_M = 0.01
FOLDER = "documentation"


def entry(name: str) -> str:
    """The archive entry of the reference result of FMU `name`."""
    return f"{FOLDER}/{name}_ref.csv"


def times() -> np.ndarray:
    """The communication points k * 10 ms, k = 0 ... 300 [s]."""
    return np.array([k * STEP_NS / 1e9 for k in range(STEPS + 1)])


@dataclass(frozen=True)
class Case:
    """The reference case as it applies to one FMU."""

    start_values: dict[str, float]
    inputs: tuple[str, ...]  # every Real input, 0 unless it is STEP_INPUT
    outputs: tuple[str, ...]

    @property
    def steps_input(self) -> bool:
        return STEP_INPUT in self.inputs

    def input_values(self, k: int) -> dict[str, float]:
        """The inputs a host sets at communication point k, before the step from it."""
        return {
            name: STEP_HEIGHT_M if name == STEP_INPUT and k >= STEP_AT else 0.0
            for name in self.inputs
        }

    def input_signals(self) -> np.ndarray | None:
        """The inputs as fmpy's simulate_fmu takes them: one row per communication point (its
        interpolation then returns each value exactly) and the step as two rows at 0.5 s."""
        if not self.inputs:
            return None
        rows = []
        for k in range(STEPS + 1):
            t = k * STEP_S  # the very doubles fmpy steps from: start_time + k * output_interval
            if k == STEP_AT:
                rows.append((t, *self.input_values(k - 1).values()))
            rows.append((t, *self.input_values(k).values()))
        return np.array(rows, dtype=[("time", float)] + [(n, float) for n in self.inputs])


def case_of(model_description) -> Case:
    """The case for an FMU (its fmpy ModelDescription); ValueError for one it does not fit
    (inputs without `road_left`, e.g. an FMU with names of its own)."""
    variables = model_description.modelVariables
    inputs = tuple(v.name for v in variables if v.causality == "input")
    outputs = tuple(v.name for v in variables if v.causality == "output")
    if not inputs:  # the road: its defaults
        return Case({}, (), outputs)
    parameters = {v.name for v in variables if v.causality == "parameter"}
    if STEP_INPUT not in inputs or "crossfall" not in parameters:
        raise ValueError(
            f"{model_description.modelName} has no input {STEP_INPUT!r} and parameter"
            " 'crossfall': the reference case does not fit it"
        )
    if any(v.type not in ("Real", "Float64") for v in variables if v.causality == "input"):
        raise ValueError(f"{model_description.modelName} has inputs that are not real numbers")
    return Case({"crossfall": CROSSFALL}, inputs, outputs)


@dataclass(frozen=True)
class Result:
    """A run of the case: one row per communication point, one column per output."""

    outputs: tuple[str, ...]
    time_s: np.ndarray
    values: np.ndarray  # (rows, outputs)

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.outputs.index(name)]


def simulate(fmu: Path, case: Case | None = None) -> Result:
    """The case (the FMU's own, case_of, unless given) in fmpy: 10 ms steps, and
    output_interval 10 ms so that fmpy steps at 10 ms (without it, it takes the
    DefaultExperiment's step)."""
    from fmpy import read_model_description, simulate_fmu

    case = case or case_of(read_model_description(str(fmu), validate=False))
    result = simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=STOP_TIME_S,
        step_size=STEP_S,
        output_interval=STEP_S,
        start_values=case.start_values,
        input=case.input_signals(),
        output=list(case.outputs),
    )
    if result.size != STEPS + 1:
        raise RuntimeError(f"fmpy returned {result.size} rows, not {STEPS + 1}")
    values = np.column_stack([result[name] for name in case.outputs]).astype(float)
    return Result(case.outputs, np.asarray(result["time"], dtype=float), values)


def to_csv(result: Result) -> bytes:
    """The CSV of a result: quoted names, repr numbers, the time column k * 10 ms."""
    lines = [",".join(f'"{name}"' for name in ("time", *result.outputs))]
    for t, row in zip(times(), result.values):
        lines.append(",".join(repr(float(x)) for x in (t, *row)))
    return ("\n".join(lines) + "\n").encode()


def reference_csv(fmu: Path) -> bytes:
    """The reference result of an FMU, computed in fmpy."""
    return to_csv(simulate(fmu))


def read_csv(data: bytes) -> Result:
    """A reference result back from its CSV."""
    rows = list(csv.reader(io.StringIO(data.decode())))
    header, body = rows[0], np.array([[float(x) for x in row] for row in rows[1:]])
    if header[0] != "time":
        raise ValueError(f"a reference result starts with a time column, not {header[0]!r}")
    return Result(tuple(header[1:]), body[:, 0], body[:, 1:])


def differences(reference: Result, values: np.ndarray, first_row: int = 0) -> dict[str, float]:
    """The largest difference of a host's values from the reference per output, relative to
    the output's largest magnitude in the reference (absolute where that is 0); values: rows
    first_row ... of the reference, the outputs in its order."""
    expected = reference.values[first_row : first_row + len(values)]
    if values.shape != expected.shape:
        raise ValueError(
            f"{values.shape[0]} rows of {values.shape[1]} outputs, not {expected.shape}"
        )
    scale = np.max(np.abs(reference.values), axis=0)
    scale[scale == 0] = 1.0
    worst = np.max(np.abs(values - expected), axis=0) / scale
    return dict(zip(reference.outputs, (float(w) for w in worst)))
