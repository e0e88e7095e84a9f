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
from pathlib import Path

import numpy as np

from ..road.generator import RoadSpec, generate, iri_problem
from ..road.geometry import MAX_ABS_CURVATURE_1_M, GeometryError, RoadGeometry, read_geometry_csv
from ..vehicles.contract import MAX_ABS_CROSSFALL, crossfall_problem, speed_problem
from ..vehicles.fmu_runner import FmuRunner, communication_step
from .code_version import code_version
from .criteria import (
    DISSERTATION_STATIC,
    POWER_UNIT,
    POWERS,
    SIDES,
    TYRES,
    align_to_stations,
    axle_groups,
    criteria,
    group_criteria,
    per_wheel,
    power_law_columns,
    static_aggregates,
)

KEYS = ("mean", "p95", "p99")
#: Columns of results.csv, in order (issue 4's schema, for a two-axle vehicle, with the
#: power-law damage per pass F{n}_* of criteria.power_law_columns after pd_A*); a vehicle of
#: N axles has per-wheel columns (criteria.per_wheel: mean_, dlc_, F{n}_p95_) of its own
#: labels (1l, 1r, ...) instead, which results.csv puts after the provenance columns.
#: Provenance columns follow the schema.
RESULT_COLUMNS = (
    ["speed_kmh", "iri", "crossfall_pct", "seed", "study", "variant", "overrides"]
    + [f"mean_{t}" for t in TYRES]
    + [f"dlc_{t}" for t in TYRES]
    + [f"A{p}_{s}_{k}" for p in POWERS for s in SIDES for k in KEYS]
    + [f"pd_A{p}_{k}" for p in POWERS for k in KEYS]
    + power_law_columns(TYRES)
    + ["liftoff_s", "wall_s", "fmu_sha256"]
)
#: The aggregates in absolute units, and the static aggregates they were normalised by.
ABSOLUTE_COLUMNS = [f"A{p}_{s}_{k}_{POWER_UNIT[p]}" for p in POWERS for s in SIDES for k in KEYS]
ABSOLUTE_COLUMNS += ["static_A1_N", "static_A4_N4", "normalisation"]
PROVENANCE_COLUMNS = ["dafc_L", "dafc_R", "axles", "axle_groups", "vehicle", "relation"]
PROVENANCE_COLUMNS += ["curvature_1_m", "geometry", "ignored", "road_sha256"]
PROVENANCE_COLUMNS += ["harness_code", "key"]
#: What every row has, whatever the vehicle's axle count.
COMMON_COLUMNS = [
    c for c in RESULT_COLUMNS + ABSOLUTE_COLUMNS + PROVENANCE_COLUMNS if not per_wheel(c)
]
#: How the aggregate criteria are normalised (RunSpec.normalisation).
NORMALISATIONS = ("vehicle", "dissertation")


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
    #: Aggregates divided by the vehicle's own static aggregate, or by the dissertation's base
    #: model's (reproduce: Tables E.1-E.49 compare as published).
    normalisation: str = "vehicle"
    #: A steady curve [1/m, + = curving left] from the start (0: straight).
    curvature_1_m: float = 0.0
    #: A geometry CSV (x,crossfall,curvature) along the road, and its sha256 (the key's): its
    #: crossfall adds to crossfall_pct, its curvature to curvature_1_m; "" for none.
    geometry_file: str = ""
    geometry_sha256: str = ""

    def __post_init__(self) -> None:
        # Numbers as floats, so that 80 and 80.0 give one key (the key hashes their JSON).
        for name in ("speed_kmh", "iri", "crossfall_pct", "length_m", "spacing_m", "curvature_1_m"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "overrides", tuple((k, float(v)) for k, v in self.overrides))
        if problem := speed_problem(self.speed_kmh):
            raise ValueError(f"speed {problem}")
        if problem := iri_problem(self.iri):
            raise ValueError(f"IRI {problem}")
        for name in ("length_m", "spacing_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if problem := crossfall_problem(self.crossfall):
            raise ValueError(f"crossfall {problem}")
        if not abs(self.curvature_1_m) <= MAX_ABS_CURVATURE_1_M:
            raise ValueError(
                f"curvature must be within +-{MAX_ABS_CURVATURE_1_M} 1/m (a 10 m radius),"
                f" got {self.curvature_1_m}"
            )
        if bool(self.geometry_file) != bool(self.geometry_sha256):
            raise ValueError("a geometry file needs its sha256 (and the sha256 its file)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {self.seed!r}")
        if self.normalisation not in NORMALISATIONS:
            raise ValueError(f"normalisation must be one of {NORMALISATIONS}")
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

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def crossfall(self) -> float:
        """Crossfall as a slope [1, + = left side lower]."""
        return self.crossfall_pct / 100.0

    def setup(self) -> tuple[float, float, tuple[tuple[str, float], ...]]:
        """(speed [m/s], crossfall [1], overrides): what the FMU is instantiated with."""
        return self.speed_m_s, self.crossfall, self.overrides

    def parameters(self) -> dict[str, float]:
        """The set-up in the contract's names (speed, crossfall) and the overrides, SI units."""
        return {"speed": self.speed_m_s, "crossfall": self.crossfall, **dict(self.overrides)}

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
        if self.curvature_1_m:
            words.append(f"curve radius {1 / abs(self.curvature_1_m):g} m")
            words[-1] += " (left)" if self.curvature_1_m > 0 else " (right)"
        if self.geometry_file:
            words.append(f"geometry {self.geometry_file}")
        words += [f"{name} = {value:g}" for name, value in self.overrides]
        return ", ".join(words)

    def geometry(self, x_m: np.ndarray, stored: RoadGeometry | None = None) -> RoadGeometry | None:
        """The run's road geometry over the road's stations x_m, or None on a straight road of
        the one crossfall. The geometry file's first values hold over the road's lead-in.

        stored: the geometry file's content, where the set-up is checked before the file is
        written (a refused set-up leaves nothing behind); it keeps its source's name."""
        if not (self.curvature_1_m or self.geometry_file):
            return None
        if not self.geometry_file:
            return RoadGeometry.constant(0.0, self.curvature_1_m, "steady curve")
        geometry = stored if stored is not None else self.geometry_file_content()
        crossfall, curvature = geometry.at(x_m)
        return RoadGeometry(
            x_m, crossfall, curvature + self.curvature_1_m, geometry.source, geometry.metadata
        )

    def geometry_file_content(self) -> RoadGeometry:
        """The geometry file as written, refused if it changed since the run was keyed."""
        return _geometry_file(self.geometry_file, self.geometry_sha256)

    def key(self, vehicle_identity: str) -> str:
        """Content hash of everything that determines the stored row: the FMU and its vehicle
        file (FmuRunner.identity), the harness code that turns a spec into numbers
        (code_version), parameters, road and the row's labels."""
        payload = {
            "fmu": vehicle_identity,
            "harness": code_version(),
            "labels": [self.study, self.variant],
            "normalisation": self.normalisation,
            "parameters": self.parameters(),
            "road": {
                "iri": self.iri,
                "seed": self.seed,
                "relation": self.relation,
                "length_m": self.length_m,
                "spacing_m": self.spacing_m,
                "curvature_1_m": self.curvature_1_m,
                "geometry_sha256": self.geometry_sha256,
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


_RUNNERS: dict[tuple[str, str | None], FmuRunner] = {}


class VehicleChangedError(RuntimeError):
    """The FMU or its vehicle file is not what the sweep's keys were computed from."""


def _runner(fmu_path: str, vehicle_file: str | None = None, identity: str | None = None):
    """One FmuRunner (one extraction) per FMU and vehicle file per process, read anew when the
    files changed since: a run is stored under the key of what computed it, or not at all."""
    key = (fmu_path, vehicle_file)
    runner = _RUNNERS.get(key)
    if runner is None or (identity is not None and runner.identity != identity):
        runner = _RUNNERS[key] = FmuRunner(fmu_path, vehicle_file)
    if identity is not None and runner.identity != identity:
        what = f"{fmu_path} or {vehicle_file}" if vehicle_file else fmu_path
        raise VehicleChangedError(f"{what} changed since the sweep began; rerun it")
    return runner


@lru_cache(maxsize=16)
def _road(spec: RoadSpec):
    return generate(spec)


@lru_cache(maxsize=4)
def _geometry_file(path: str, sha256: str) -> RoadGeometry:
    """A run's geometry CSV, refused if it is not the file the run was keyed by."""
    found = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    if found != sha256:
        raise GeometryError(f"{path} changed since the sweep was set up (sha256 {found[:12]})")
    return read_geometry_csv(path)


def total_crossfall_problem(
    geometry: RoadGeometry, x_m: np.ndarray, crossfall: float
) -> str | None:
    """Where a road geometry's crossfall with the set-up's [1] passes the models' limit over the
    stations x_m [m] (and the geometry's own stations between them, where a geometry linear
    between its stations peaks), naming the geometry's source; None where it does not."""
    x = np.asarray(x_m, dtype=float)
    inside = geometry.x_m[(geometry.x_m > np.min(x)) & (geometry.x_m < np.max(x))]
    x = np.union1d(x, inside)
    road = geometry.at(x)[0]
    beyond = np.flatnonzero(~(np.abs(road + crossfall) <= MAX_ABS_CROSSFALL))
    if not beyond.size:
        return None
    k = int(beyond[0])
    return (
        f"{geometry.source}: its crossfall {100.0 * road[k]:g} % at x = {x[k]:g} m with the"
        f" set-up's {100.0 * crossfall:g} %: {crossfall_problem(road[k] + crossfall)}"
    )


def axle_positions_of(
    runner: FmuRunner, speed_m_s: float, crossfall: float, overrides
) -> np.ndarray:
    """Every axle's distance behind the first [m], after overrides."""
    parameters = runner.layout.fmu_parameters(speed_m_s, crossfall, dict(overrides))
    return runner.layout.axle_positions({**runner.defaults(), **parameters})


def static_wheel_loads(runner: FmuRunner, speed_m_s: float, overrides=()) -> tuple[float, ...]:
    """The vehicle's static load per wheel label on a level road without crossfall [N]: its
    outputs at t = 0 (the static equilibrium the FMU starts from); computed once per set-up."""
    key = (speed_m_s, tuple(sorted(dict(overrides).items())))
    if key not in runner.static_loads:
        forces = runner.check_setup(speed_m_s, 0.0, dict(overrides)).forces
        runner.static_loads[key] = tuple(float(forces[label][0]) for label in runner.layout.labels)
    return runner.static_loads[key]


def static_normaliser(runner: FmuRunner, spec: RunSpec) -> tuple[float, float]:
    """The (A1, A4) a run's aggregates are divided by (RunSpec.normalisation)."""
    if spec.normalisation == "dissertation":
        return DISSERTATION_STATIC
    return static_aggregates(static_wheel_loads(runner, spec.speed_m_s, spec.overrides))


def drive_section(
    runner: FmuRunner,
    x_m,
    left_m,
    right_m,
    spacing_m: float,
    setup: tuple[float, float, tuple],
    section_m: tuple[float, float],
    outputs=(),
    geometry: RoadGeometry | None = None,
):
    """Drive the FMU over a sampled road; (tyre forces on the test section, the raw run).

    setup is (speed [m/s], crossfall [1], overrides). One road sample per communication step.
    Output k+1 is read after the step that began with the first axle on station k, so it
    belongs to station x_k + spacing. geometry (crossfall on top of setup's, curvature) is
    taken at x_k during step k, as the heights are; the raw run's notes say what an FMU
    without geometry inputs left out.
    """
    speed_m_s, crossfall, overrides = setup
    step = communication_step(spacing_m, speed_m_s)
    sampled = None if geometry is None else geometry.at(x_m)
    result = runner.drive(
        left_m, right_m, step, speed_m_s, crossfall, dict(overrides), outputs, sampled
    )
    check_not_rolled_over(result.forces, np.asarray(x_m), speed_m_s)
    forces = {label: trace[1:] for label, trace in result.forces.items()}
    positions = axle_positions_of(runner, *setup)
    section = align_to_stations(
        forces, np.asarray(x_m) + spacing_m, positions, section_m, runner.layout.labels
    )
    return section, result


class CriteriaError(ArithmeticError):
    """Criteria that are not finite numbers (e.g. a wheel off the road all the time)."""


class RolledOverError(CriteriaError):
    """A run in which the vehicle rolled over: the linear model's forces ran away."""


#: A wheel force beyond this many times the whole vehicle's weight is no load but a linear
#: model rolling over (its inner wheels off the road, its roll running away): no bump of a
#: road the harness takes presses one wheel with twice the vehicle.
ROLLOVER_WEIGHTS = 2.0


def check_not_rolled_over(forces: dict[str, np.ndarray], x_m: np.ndarray, speed_m_s: float) -> None:
    """Refuse a run whose wheel forces passed ROLLOVER_WEIGHTS times the weight (the sum of the
    forces at rest, t = 0), naming the station and the wheel (RolledOverError)."""
    weight = sum(float(trace[0]) for trace in forces.values())
    for label, trace in forces.items():
        over = np.flatnonzero(trace > ROLLOVER_WEIGHTS * weight)
        if over.size:
            k = min(int(over[0]), len(x_m)) - 1  # output k+1 follows station k
            raise RolledOverError(
                f"the vehicle rolled over on the road near x = {float(x_m[max(k, 0)]):.1f} m"
                f" (wheel {label}: {float(trace[over[0]]):.3g} N, more than"
                f" {ROLLOVER_WEIGHTS:g} times its weight of {weight:.4g} N, a linear model"
                f" running away once its inner wheels leave the road) at {speed_m_s * 3.6:.4g}"
                " km/h: drive slower, or take a wider curve or less adverse crossfall"
            )


def finite_criteria(
    section,
    static: tuple[float, float] = DISSERTATION_STATIC,
    static_wheel_loads_n: tuple[float, ...] | None = None,
) -> dict[str, float]:
    """criteria(section, static, static_wheel_loads_n), refusing a result that is not a finite
    number anywhere."""
    try:
        with np.errstate(all="ignore"):
            values = criteria(section, static, static_wheel_loads_n)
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


def vehicle_columns(runner: FmuRunner, groups: list[list[int]]) -> dict[str, object]:
    """What a row says of the vehicle: its axle count and groups (axle numbers, '1|2-3|4-6'),
    how it took the road."""
    return {
        "axles": len(runner.layout.axles),
        "axle_groups": "|".join(
            f"{g[0] + 1}" + (f"-{g[-1] + 1}" if len(g) > 1 else "") for g in groups
        ),
        "vehicle": runner.layout.describe(),
    }


def run_one(
    fmu_path: str, spec: RunSpec, vehicle_file: str | None = None, identity: str | None = None
) -> dict:
    """Drive the FMU over the spec's road and return its results row (raises on failure).

    identity: the FmuRunner.identity the caller keyed the run by; a runner of other files is
    refused (VehicleChangedError)."""
    start = time.perf_counter()
    runner = _runner(str(fmu_path), vehicle_file, identity)
    setup = spec.setup()
    last_axle = float(axle_positions_of(runner, *setup)[-1])
    run_out = math.ceil((last_axle + 0.5) / spec.spacing_m) * spec.spacing_m
    road = _road(spec.road_spec(run_out_m=round(run_out, 9)))
    liftoff = runner.layout.liftoff
    section, result = drive_section(
        runner,
        road.x,
        road.left,
        road.right,
        spec.spacing_m,
        setup,
        (0.0, spec.length_m),
        (liftoff,) if liftoff else (),
        spec.geometry(road.x),
    )
    loads = static_wheel_loads(runner, spec.speed_m_s, spec.overrides)  # the power laws' own
    values = finite_criteria(section, static_normaliser(runner, spec), loads)
    groups = axle_groups(axle_positions_of(runner, *setup))
    values.update(group_criteria(section, groups))
    row = {
        "speed_kmh": spec.speed_kmh,
        "iri": spec.iri,
        "crossfall_pct": spec.crossfall_pct,
        "seed": spec.seed,
        "study": spec.study,
        "variant": spec.variant,
        "overrides": json.dumps(dict(spec.overrides), sort_keys=True),
        **values,
        "normalisation": spec.normalisation,
        "liftoff_s": float(result.outputs[liftoff][-1]) if liftoff else float("nan"),
        "fmu_sha256": runner.sha256,
        **vehicle_columns(runner, groups),
        "relation": spec.relation,
        "curvature_1_m": spec.curvature_1_m,
        "geometry": spec.geometry_file,
        "ignored": "; ".join(result.notes),
        "road_sha256": hashlib.sha256(road.left.tobytes() + road.right.tobytes()).hexdigest()[:16],
        "harness_code": code_version(),
        "key": spec.key(runner.identity),
    }
    row["wall_s"] = round(time.perf_counter() - start, 3)
    return row
