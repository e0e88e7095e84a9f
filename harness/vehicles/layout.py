"""What the harness knows of a vehicle FMU: its axles, where its road goes in and its forces come
out, and in which units (docs/harness.md, "Vehicles").

A vehicle has N >= 1 axles at known distances behind the first, each with a left and a right
wheel. The layout comes from one of three places, tried in this order:
- a vehicle file given with --vehicle, or `<FMU name>.toml` beside the FMU (`vehicle_file`),
  for FMUs with names of their own;
- the project's N-axle convention: parameters `x_axle_1..N` [m behind the first axle] and
  outputs `Fz_<i>l`, `Fz_<i>r`;
- the project's two-axle contract (`contract.check_contract`): outputs Fz_fl..Fz_rr, the rear
  axle a + b (or `wheelbase`) behind the front.

Road heights go in either under the first axle only (the FMU delays them for its other axles)
or one input per wheel, each wheel fed the road at its own station (`RoadMode`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from enum import Enum

import numpy as np
from fmpy.model_description import ModelDescription

from .contract import (
    DIAGNOSTICS,
    LIFTOFF,
    REAL_TYPES,
    ROAD_INPUTS,
    TYRE_FORCES,
    ContractError,
    CrossfallError,
    check_contract,
    crossfall_problem,
)

#: The longest a vehicle may be, first to last axle [m]: road trains of four trailers reach
#: about 53 m; beyond this a length is a slip of the units.
MAX_LENGTH_M = 100.0
#: Wheel labels of a two-axle vehicle, as the results schema has always named them.
TWO_AXLE_LABELS = ("fl", "fr", "rl", "rr")
N_AXLE_FORCE = re.compile(r"Fz_(\d+)([lr])")
N_AXLE_POSITION = "x_axle_{}"

#: Units the harness converts from, per quantity: unit name -> factor to SI (value * factor).
#: Other names are looked up in the modelDescription's UnitDefinitions (BaseUnit factor).
KNOWN_UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2},
    "force": {"N": 1.0, "kN": 1e3},
    "speed": {"m/s": 1.0, "km/h": 1 / 3.6},
}
#: The factors to SI a UnitDefinition of each quantity may have: those of the units a road
#: vehicle's quantities are written in, with room on both sides. Beyond them a factor is a slip
#: (a sign, a lost exponent), not a unit: -0.001 inverts the road, 1e300 makes a road of metres
#: flat (1e-300 one of 1e297 units), 0 has no inverse (docs/harness.md, "Vehicle files").
UNIT_FACTORS: dict[str, tuple[float, float]] = {
    "length": (1e-6, 1e3),
    "force": (1e-3, 1e6),
    "speed": (1e-3, 1e3),
}
#: What each range spans, for the refusal.
UNIT_FACTOR_WORDS = {
    "length": "micrometres to kilometres",
    "force": "millinewtons to meganewtons",
    "speed": "mm/s to km/s",
}
SI_UNITS = {"length": "m", "force": "N", "speed": "m/s"}
#: SI base-unit exponents of each quantity, to recognise a user-defined unit by its BaseUnit.
DIMENSIONS: dict[str, dict[str, int]] = {
    "length": {"m": 1},
    "force": {"kg": 1, "m": 1, "s": -2},
    "speed": {"m": 1, "s": -1},
}
#: How a crossfall parameter is written: unit -> function of the slope (tan of the angle).
CROSSFALL_UNITS = {
    "1": lambda slope: slope,
    "": lambda slope: slope,
    "%": lambda slope: 100.0 * slope,
    "rad": math.atan,
    "deg": lambda slope: math.degrees(math.atan(slope)),
}


class RoadMode(str, Enum):
    """Where the road heights go in."""

    FIRST_AXLE = "first axle"  # two inputs; the FMU delays them for its other axles
    PER_WHEEL = "per wheel"  # one input (or more, for a dual pair) per wheel


class VehicleFileError(ValueError):
    """A vehicle file that is unusable, or does not fit its FMU; the message says where."""


#: A length: metres, or the names of FMU parameters whose values add up to it.
Length = float | tuple[str, ...]


@dataclass(frozen=True)
class Wheel:
    """One wheel (or dual pair) of an axle: the inputs its road height goes to (per-wheel mode),
    the outputs whose sum is its vertical tyre force."""

    roads: tuple[str, ...]
    forces: tuple[str, ...]


@dataclass(frozen=True)
class Axle:
    x: Length  # behind the first axle [m]
    left: Wheel
    right: Wheel
    track: Length | None = None  # between the wheel centres [m]; for crossfall in the road


@dataclass(frozen=True)
class VehicleLayout:
    """Everything the harness needs to drive one vehicle FMU and read its tyre forces."""

    source: str  # where the layout came from, for messages and reports
    axles: tuple[Axle, ...]
    mode: RoadMode
    first_axle_inputs: tuple[str, str] = ROAD_INPUTS
    speed: str = "speed"
    speed_to_si: float = 1.0  # FMU unit -> m/s
    crossfall: str | None = "crossfall"
    crossfall_unit: str = "1"
    crossfall_sign: float = 1.0  # -1 where the FMU's crossfall is + = right side lower
    force_to_si: float = 1.0  # FMU unit -> N, the force sign included
    road_to_si: float = 1.0  # FMU unit -> m
    liftoff: str | None = None
    diagnostics: tuple[str, ...] = ()
    #: The FMU's road geometry inputs under the first axle (crossfall [1], curvature [1/m]),
    #: or None: then the harness runs it at its crossfall parameter and says what it ignores.
    geometry_inputs: tuple[str, str] | None = None

    @property
    def labels(self) -> tuple[str, ...]:
        """Wheel labels, left then right per axle: fl, fr, rl, rr for two axles, else 1l, 1r..."""
        if len(self.axles) == 2:
            return TWO_AXLE_LABELS
        return tuple(f"{i}{side}" for i in range(1, len(self.axles) + 1) for side in "lr")

    @property
    def road_inputs(self) -> tuple[str, ...]:
        """The FMU inputs the harness sets each step, in the order of road_matrix's columns."""
        if self.mode is RoadMode.FIRST_AXLE:
            return self.first_axle_inputs
        return tuple(
            name for axle in self.axles for w in (axle.left, axle.right) for name in w.roads
        )

    @property
    def force_outputs(self) -> tuple[str, ...]:
        return tuple(
            name for axle in self.axles for w in (axle.left, axle.right) for name in w.forces
        )

    @property
    def gravity_tilt(self) -> bool:
        """Whether the vehicle feels crossfall as a tilt of gravity (a crossfall parameter); without
        one the harness puts the crossfall into the road heights only."""
        return self.crossfall is not None

    def axle_positions(self, values: Mapping[str, float]) -> np.ndarray:
        """x of every axle behind the first [m], for parameter values (defaults + overrides)."""
        x = np.array([_length(a.x, values, f"axle {i} x") for i, a in enumerate(self.axles, 1)])
        if not (np.all(np.isfinite(x)) and x[0] == 0.0 and np.all(np.diff(x) > 0)):
            raise VehicleFileError(
                f"{self.source}: the axles stand at {', '.join(f'{v:g}' for v in x)} m behind the"
                " first: they must start at 0 and increase from front to rear"
            )
        if x[-1] > MAX_LENGTH_M:
            raise VehicleFileError(
                f"{self.source}: the last axle stands {x[-1]:g} m behind the first; no road"
                f" vehicle is longer than {MAX_LENGTH_M:g} m (metres, not millimetres?)"
            )
        return x

    def tracks(self, values: Mapping[str, float]) -> np.ndarray:
        """Track of every axle [m]; refuses a missing one (needed for crossfall in the road)."""
        out = []
        for i, axle in enumerate(self.axles, 1):
            if axle.track is None:
                raise VehicleFileError(
                    f"{self.source}: axle {i} has no 'track', which the harness needs to put the"
                    " crossfall into the road heights (the FMU has no crossfall parameter)"
                )
            out.append(_length(axle.track, values, f"axle {i} track"))
        return np.array(out)

    def fmu_parameters(
        self, speed_m_s: float, crossfall: float, overrides: Mapping[str, float]
    ) -> dict[str, float]:
        """The FMU's parameters for a forward speed [m/s] and crossfall [1, + = left lower]:
        in its own names and units. Without a crossfall parameter the crossfall is not among
        them (road_matrix tilts the road instead). A crossfall beyond the models' limit is
        refused here, for every FMU (CrossfallError): one that takes it in its road heights
        checks nothing."""
        if problem := crossfall_problem(crossfall):
            raise CrossfallError(f"crossfall {problem}")
        own = {self.speed: "--speed", self.crossfall: "--crossfall"}
        for name in dict(overrides):
            if name in own:
                raise VehicleFileError(
                    f"--set {name}: it is the vehicle's {own[name][2:]} parameter"
                    f" ({self.source}); use {own[name]} ({own[name]}s in sweep and compare)"
                )
        out = {self.speed: speed_m_s / self.speed_to_si}
        if self.crossfall is not None:
            out[self.crossfall] = CROSSFALL_UNITS[self.crossfall_unit](
                self.crossfall_sign * crossfall
            )
        return {**out, **dict(overrides)}

    def road_matrix(
        self,
        left_m: np.ndarray,
        right_m: np.ndarray,
        spacing_m: float,
        crossfall: float,
        values: Mapping[str, float],
    ) -> np.ndarray:
        """(samples, inputs) road heights in the FMU's units, row k held over step k.

        left_m/right_m are the road under the first axle's wheels at each step. Per wheel, axle
        j gets the road x_j behind: shifted by whole samples where x_j is a whole number of
        them (exactly what an FMU's own delay gives at communication points), interpolated
        otherwise; before the road's start it stands on the first sample, as an FMU's delay
        assumes. Without a crossfall parameter each wheel is lowered by crossfall x its lateral
        position (left side lower for crossfall > 0).
        """
        left = np.asarray(left_m, float)
        right = np.asarray(right_m, float)
        tilt = not self.gravity_tilt and crossfall != 0.0
        if self.mode is RoadMode.FIRST_AXLE:
            columns = [left, right]
            if tilt:  # the FMU delays this tilt to its other axles: one track, or they twist
                tracks = self.tracks(values)
                if not np.allclose(tracks, tracks[0], rtol=1e-12, atol=0.0):
                    listed = ", ".join(f"{t:g}" for t in tracks)
                    raise VehicleFileError(
                        f"{self.source}: the FMU takes the road under its first axle and has no"
                        " crossfall parameter, so the crossfall goes into road heights it delays"
                        f" to every axle; its axles' tracks differ ({listed} m),"
                        " which would twist the vehicle: give the FMU a crossfall parameter or"
                        " road inputs per wheel"
                    )
                half = tracks[0] / 2.0
                columns = [left - crossfall * half, right + crossfall * half]
        else:
            positions = self.axle_positions(values)
            halves = self.tracks(values) / 2.0 if tilt else np.zeros(len(self.axles))
            columns = []
            for axle, x, half in zip(self.axles, positions, halves):
                for wheel, track, sign in ((axle.left, left, -1.0), (axle.right, right, 1.0)):
                    height = delayed(track, x / spacing_m) + sign * crossfall * half
                    columns += [height] * len(wheel.roads)
        with np.errstate(over="ignore", invalid="ignore"):  # FmuRunner names a height beyond
            return np.ascontiguousarray(np.column_stack(columns) / self.road_to_si)

    def wheel_forces(self, outputs: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """label -> vertical tyre force [N, compression positive] from the FMU's outputs."""
        forces = {}
        labels = iter(self.labels)
        for axle in self.axles:
            for wheel in (axle.left, axle.right):
                total = sum(np.asarray(outputs[name], float) for name in wheel.forces)
                forces[next(labels)] = (
                    total * self.force_to_si if self.force_to_si != 1.0 else total
                )
        return forces

    def describe(self) -> str:
        """One line for reports: axles, road mode, crossfall handling."""
        tilt = (
            "gravity tilt by its crossfall parameter"
            if self.gravity_tilt
            else ("crossfall in the road heights only: the vehicle sees no gravity tilt")
        )
        geometry = (
            ""
            if self.geometry_inputs
            else ", no road geometry inputs (crossfall and curvature along the road are ignored)"
        )
        return f"{len(self.axles)} axles, road {self.mode.value}, {tilt}{geometry} ({self.source})"

    def ignored_geometry(self, crossfall: np.ndarray, curvature: np.ndarray) -> str | None:
        """What a run over this road geometry leaves out for this vehicle, in words, or None."""
        if self.geometry_inputs is not None:
            return None
        left_out = [
            what
            for what, values in (
                ("the crossfall along the road", crossfall),
                ("the road's curvature", curvature),
            )
            if np.any(values != 0.0)
        ]
        if not left_out:
            return None
        verb = "are" if len(left_out) > 1 else "is"
        return (
            f"{self.source} has no road_crossfall/road_curvature inputs: {' and '.join(left_out)}"
            f" {verb} ignored; it runs at its crossfall parameter on a straight road"
        )


def delayed(track: np.ndarray, samples: float) -> np.ndarray:
    """track read `samples` samples earlier (fractional: linear interpolation), held at its
    first value before the start."""
    whole = round(samples)
    if abs(samples - whole) <= 1e-9 * max(1.0, abs(samples)):
        if whole <= 0:
            return track.copy()
        return np.concatenate(
            [np.full(min(whole, track.size), track[0]), track[: max(track.size - whole, 0)]]
        )
    index = np.arange(track.size) - samples
    return np.interp(index, np.arange(track.size), track)


def _length(length: Length, values: Mapping[str, float], what: str) -> float:
    if isinstance(length, tuple):
        missing = [name for name in length if name not in values]
        if missing:
            raise VehicleFileError(f"{what}: no value for parameter {', '.join(missing)}")
        return float(sum(values[name] for name in length))
    return float(length)


# ----- the project's own conventions ------------------------------------------------------------
def layout_from_model(md: ModelDescription, source: str) -> VehicleLayout:
    """The layout of an FMU of the project (N-axle convention, else the two-axle contract)."""
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    parameters = {v.name for v in md.modelVariables if v.causality == "parameter"}
    axle_numbers = sorted({int(m.group(1)) for n in outputs if (m := N_AXLE_FORCE.fullmatch(n))})
    diagnostics = tuple(n for n in DIAGNOSTICS if n in outputs)
    liftoff = LIFTOFF if LIFTOFF in outputs else None
    if axle_numbers and not set(TYRE_FORCES) <= outputs:
        return _n_axle_layout(md, source, axle_numbers, outputs, parameters, diagnostics, liftoff)
    check_contract(md, source)  # the two-axle contract, or ContractError naming every gap
    rear = (
        ("a", "b")
        if {"a", "b"} <= parameters
        else ("wheelbase",)
        if "wheelbase" in parameters
        else None
    )
    if rear is None:
        raise ContractError(
            f"{source}: the harness needs the wheelbase to align the rear axle; give the FMU"
            " parameters 'a' and 'b' or 'wheelbase'"
        )
    tracks = [
        ("track_f",) if "track_f" in parameters else None,
        ("track_r",) if "track_r" in parameters else None,
    ]
    axles = tuple(
        Axle(x=x, left=Wheel((), (f"Fz_{a}l",)), right=Wheel((), (f"Fz_{a}r",)), track=t)
        for x, a, t in ((0.0, "f", tracks[0]), (rear, "r", tracks[1]))
    )
    return VehicleLayout(
        source=source,
        axles=axles,
        mode=RoadMode.FIRST_AXLE,
        liftoff=liftoff,
        diagnostics=diagnostics,
        geometry_inputs=geometry_inputs_of(md),
    )


def _n_axle_layout(md, source, numbers, outputs, parameters, diagnostics, liftoff) -> VehicleLayout:
    problems = []
    if numbers != list(range(1, len(numbers) + 1)):
        problems.append(f"its axles are numbered {numbers}, expected 1..{len(numbers)}")
    for i in numbers:
        for name in (f"Fz_{i}l", f"Fz_{i}r"):
            if name not in outputs:
                problems.append(f"missing output '{name}'")
        if N_AXLE_POSITION.format(i) not in parameters:
            problems.append(f"missing parameter '{N_AXLE_POSITION.format(i)}'")
    by_name = {v.name: v for v in md.modelVariables}
    for name in ROAD_INPUTS:
        if by_name.get(name) is None or by_name[name].causality != "input":
            problems.append(f"missing input '{name}'")
    for name in ("speed", "crossfall"):
        if name not in parameters:
            problems.append(f"missing parameter '{name}'")
    if problems:
        raise ContractError(
            f"{source} breaks the N-axle interface contract: " + "; ".join(problems)
        )
    axles = tuple(
        Axle(
            x=(N_AXLE_POSITION.format(i),),
            left=Wheel((), (f"Fz_{i}l",)),
            right=Wheel((), (f"Fz_{i}r",)),
            track=(f"axle{i}_track",) if f"axle{i}_track" in parameters else None,
        )
        for i in numbers
    )
    return VehicleLayout(
        source=source,
        axles=axles,
        mode=RoadMode.FIRST_AXLE,
        liftoff=liftoff,
        diagnostics=diagnostics,
        geometry_inputs=geometry_inputs_of(md),
    )


#: The project's road geometry inputs (every vehicle FMU of the project has them).
GEOMETRY_INPUTS = ("road_crossfall", "road_curvature")


def geometry_inputs_of(md: ModelDescription) -> tuple[str, str] | None:
    """The project's geometry inputs, where the FMU declares both as Real (Float64) inputs."""
    inputs = {v.name for v in md.modelVariables if v.causality == "input" and v.type in REAL_TYPES}
    return GEOMETRY_INPUTS if set(GEOMETRY_INPUTS) <= inputs else None
