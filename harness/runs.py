"""One run of the study: a vehicle FMU on one road at one operating point, and its criteria.

`run_one` is what every worker executes, whether in a local process pool or on a Dask
cluster; it returns a plain dict (one row of results.csv plus provenance).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .code_version import code_version
from .contract import LIFTOFF, TYRE_FORCES, speed_problem
from .criteria import TYRES, align_to_stations, criteria
from .fmu_runner import FmuRunner, communication_step
from .road.generator import RoadSpec, generate

#: Columns of results.csv, in order (issue 4's schema); provenance columns follow.
RESULT_COLUMNS = (
    ["speed_kmh", "iri", "crossfall_pct", "seed", "study", "variant", "overrides"]
    + [f"mean_{t}" for t in TYRES]
    + [f"dlc_{t}" for t in TYRES]
    + [f"A{p}_{s}_{k}" for p in (1, 4) for s in "LR" for k in ("mean", "p95", "p99")]
    + [f"pd_A{p}_{k}" for p in (1, 4) for k in ("mean", "p95", "p99")]
    + ["liftoff_s", "wall_s", "fmu_sha256"]
)
PROVENANCE_COLUMNS = ["dafc_L", "dafc_R", "relation", "road_sha256", "harness_code", "key"]


@dataclass(frozen=True)
class RunSpec:
    """One operating point. Overrides are FMU parameter names -> SI values."""

    speed_kmh: float
    iri: float
    crossfall_pct: float
    seed: int = 0
    study: str = "base"
    variant: str = "base"
    overrides: tuple[tuple[str, float], ...] = ()
    relation: str = "source"
    length_m: float = 1000.0
    spacing_m: float = 0.01

    def __post_init__(self) -> None:
        # Numbers as floats, so that 80 and 80.0 give one key (the key hashes their JSON).
        for name in ("speed_kmh", "iri", "crossfall_pct", "length_m", "spacing_m"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "overrides", tuple((k, float(v)) for k, v in self.overrides))
        if problem := speed_problem(self.speed_kmh):
            raise ValueError(f"speed {problem}")
        for name in ("iri", "length_m", "spacing_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if not math.isfinite(self.crossfall_pct):
            raise ValueError(f"crossfall_pct must be finite, got {self.crossfall_pct}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")
        self.road_spec(run_out_m=0.0).check()

    def road_spec(self, run_out_m: float) -> RoadSpec:
        """The generated road of this run, with run_out_m of road past the test section."""
        return RoadSpec(
            iri=self.iri,
            seed=self.seed,
            relation=self.relation,
            length_m=self.length_m,
            spacing_m=self.spacing_m,
            run_out_m=run_out_m,
        )

    def parameters(self) -> dict[str, float]:
        """FMU parameters of this run, SI units."""
        return {
            "speed": self.speed_kmh / 3.6,
            "crossfall": self.crossfall_pct / 100.0,
            **dict(self.overrides),
        }

    def describe(self) -> str:
        """The operating point in words, for messages: '80 km/h, IRI 2 m/km, ...'."""
        words = [
            f"{self.speed_kmh:g} km/h",
            f"IRI {self.iri:g} m/km",
            f"crossfall {self.crossfall_pct:g} %",
            f"seed {self.seed}",
        ]
        if self.study not in ("base", "sweep"):
            words.append(f"study {self.study} ({self.variant})")
        words += [f"{name} = {value:g}" for name, value in self.overrides]
        return ", ".join(words)

    def key(self, fmu_sha256: str) -> str:
        """Content hash of everything that determines the stored row: the FMU, the harness code
        that turns a spec into numbers (code_version), parameters, road and the row's labels."""
        payload = {
            "fmu": fmu_sha256,
            "harness": code_version(),
            "labels": [self.study, self.variant],
            "parameters": self.parameters(),
            "road": {
                "iri": self.iri,
                "seed": self.seed,
                "relation": self.relation,
                "length_m": self.length_m,
                "spacing_m": self.spacing_m,
            },
        }
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:24]


@dataclass
class RunFailure:
    """A run that raised; kept out of the store so that a rerun retries it."""

    spec: RunSpec
    message: str
    key: str = field(default="")


_RUNNERS: dict[str, FmuRunner] = {}


def _runner(fmu_path: str) -> FmuRunner:
    """One FmuRunner (one extraction) per FMU per process."""
    if fmu_path not in _RUNNERS:
        _RUNNERS[fmu_path] = FmuRunner(fmu_path)
    return _RUNNERS[fmu_path]


@lru_cache(maxsize=16)
def _road(spec: RoadSpec):
    return generate(spec)


def wheelbase_of(runner: FmuRunner, parameters: dict[str, float]) -> float:
    """a + b of the vehicle (or its 'wheelbase' parameter), after overrides [m]."""
    values = {**runner.defaults(), **parameters}
    if "a" in values and "b" in values:
        return values["a"] + values["b"]
    if "wheelbase" in values:
        return values["wheelbase"]
    raise ValueError(
        f"{runner.path.name}: the harness needs the wheelbase to align the rear axle; give the"
        " FMU parameters 'a' and 'b' or 'wheelbase'"
    )


def drive_section(
    runner: FmuRunner,
    x_m,
    left_m,
    right_m,
    spacing_m: float,
    parameters: dict[str, float],
    wheelbase_m: float,
    section_m: tuple[float, float],
    outputs=TYRE_FORCES,
):
    """Drive the FMU over a sampled road; (tyre forces on the test section, the raw run).

    One road sample per communication step. Output k+1 is read after the step that began with
    the front axle on station k, so it belongs to station x_k + spacing.
    """
    step = communication_step(spacing_m, parameters["speed"])
    result = runner.run(left_m, right_m, step, parameters, outputs=outputs)
    forces = {name: result.outputs[name][1:] for name in TYRE_FORCES}
    return align_to_stations(forces, x_m + spacing_m, wheelbase_m, section_m), result


class CriteriaError(ArithmeticError):
    """Criteria that are not finite numbers (e.g. a wheel off the road all the time)."""


def finite_criteria(section) -> dict[str, float]:
    """criteria(section), refusing a result that is not a finite number anywhere."""
    try:
        with np.errstate(all="ignore"):
            values = criteria(section)
    except ZeroDivisionError:  # a mean force of 0 N: DLC and Eq. 35 have no value
        values = {"mean_force": math.nan}
    bad = [name for name, value in values.items() if not math.isfinite(value)]
    if bad:
        lowest = min(float(np.min(t)) for t in section.traces())
        raise CriteriaError(
            f"criteria {', '.join(bad[:4])}{' ...' if len(bad) > 4 else ''} are not finite"
            f" (lowest tyre force on the section {lowest:.4g} N): no result is stored"
        )
    return values


def run_one(fmu_path: str, spec: RunSpec) -> dict:
    """Drive the FMU over the spec's road and return its results row (raises on failure)."""
    start = time.perf_counter()
    runner = _runner(str(fmu_path))
    parameters = spec.parameters()
    wheelbase = wheelbase_of(runner, parameters)
    run_out = math.ceil((wheelbase + 0.5) / spec.spacing_m) * spec.spacing_m
    road = _road(spec.road_spec(run_out_m=round(run_out, 9)))
    outputs = TYRE_FORCES + ((LIFTOFF,) if runner.contract.has_liftoff else ())
    section, result = drive_section(
        runner,
        road.x,
        road.left,
        road.right,
        spec.spacing_m,
        parameters,
        wheelbase,
        (0.0, spec.length_m),
        outputs,
    )
    values = finite_criteria(section)
    row = {
        "speed_kmh": spec.speed_kmh,
        "iri": spec.iri,
        "crossfall_pct": spec.crossfall_pct,
        "seed": spec.seed,
        "study": spec.study,
        "variant": spec.variant,
        "overrides": json.dumps(dict(spec.overrides), sort_keys=True),
        **values,
        "liftoff_s": float(result.outputs[LIFTOFF][-1]) if LIFTOFF in outputs else float("nan"),
        "fmu_sha256": runner.sha256,
        "relation": spec.relation,
        "road_sha256": hashlib.sha256(road.left.tobytes() + road.right.tobytes()).hexdigest()[:16],
        "harness_code": code_version(),
        "key": spec.key(runner.sha256),
    }
    row["wall_s"] = round(time.perf_counter() - start, 3)
    return row
