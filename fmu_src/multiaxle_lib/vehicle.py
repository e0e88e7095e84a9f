"""A vehicle built from parts: bodies, an optional coupling, axles and axle groups.

A vehicle is a TOML parameter file in `vehicles/` (read with tomllib) that names its parts, as
Chrono::Vehicle assembles a vehicle from subsystem templates (docs/semitrailer.md, section 2).
Every number in the file becomes one fixed FMI parameter of the vehicle's FMU, named after the
part it belongs to (`tractor_m`, `trailer_payload_h`, `coupling_k_roll`, `axle3_k`, `x_axle_3`,
`group2_load_sharing`); `parts(values)` rebuilds the parts from those flat values, so a master
that sets `trailer_payload_h` moves the payload, and the inertias follow.

Stations `x` are longitudinal positions in metres behind the first axle, heights `h` are above
the road in the design configuration (loaded, level, on a level road), eccentricities `e` are
lateral offsets of a centre of gravity from the vehicle centreline, + = left.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

try:  # Python 3.11+; the host Python of a 3.10 FMU importer needs tomli
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib
from vehicle_fmi.parameters import ParameterSpec, Plausible

VEHICLES = Path(__file__).resolve().parent / "vehicles"

SPEED = Plausible("speeds", 0.1, 100.0)
MASS = Plausible("masses", 1.0, 1.0e5)
PAYLOAD_MASS = Plausible("payload masses", 0.0, 1.0e5)
INERTIA = Plausible("moments of inertia", 1.0, 1.0e7)
PAYLOAD_INERTIA = Plausible("payload moments of inertia", 0.0, 1.0e7)
LENGTH = Plausible("lengths", 0.01, 20.0)
STATION = Plausible("stations (m behind the first axle)", -5.0, 30.0)
STIFFNESS = Plausible("stiffnesses", 100.0, 1.0e8)
DAMPING = Plausible("damping coefficients", 0.0, 1.0e6)
ROLL_STIFFNESS = Plausible("roll stiffnesses", 0.0, 1.0e9)
#: A fifth wheel must couple the bodies in roll (> 0): from 1 N m/rad, far below any real one.
COUPLING_ROLL_STIFFNESS = Plausible("fifth-wheel roll stiffnesses", 1.0, 1.0e9)
CORNERING = Plausible("cornering coefficients", 0.01, 100.0)
GRAVITY = Plausible("gravitational accelerations", 1.0, 30.0)
OFFSET = Plausible("load offsets", -1.0e3, 1.0e3)
SHARE = Plausible("load-sharing coefficients", 0.0, 1.0)
SPACING = Plausible("dual spacings", 0.0, 2.0)

#: field -> (unit, description, must be positive, plausible range); {part} is filled in.
GLOBAL_FIELDS = {
    "speed": ("m/s", "forward speed", True, SPEED),
    "crossfall": ("1", "road crossfall, positive = left side lower (0.02 = 2 %)", False, None),
    "C_c": ("1/rad", "cornering coefficient: cornering stiffness per unit load", True, CORNERING),
    "g": ("m/s2", "gravitational acceleration", True, GRAVITY),
}
BODY_FIELDS = {
    "m": ("kg", "{part} mass (without payload)", True, MASS),
    "x": ("m", "{part} CoG station, behind the first axle", False, STATION),
    "h": ("m", "{part} CoG height above the road", True, LENGTH),
    "e": ("m", "{part} CoG lateral offset, + = left", False, OFFSET),
    "I_roll": ("kg.m2", "{part} roll inertia about its CoG", True, INERTIA),
    "I_pitch": ("kg.m2", "{part} pitch inertia about its CoG", True, INERTIA),
}
PAYLOAD_FIELDS = {
    "m": ("kg", "{part} payload mass", False, PAYLOAD_MASS),
    "x": ("m", "{part} payload CoG station, behind the first axle", False, STATION),
    "h": ("m", "{part} payload CoG height above the road", True, LENGTH),
    "e": ("m", "{part} payload CoG lateral offset (eccentricity), + = left", False, OFFSET),
    "I_roll": ("kg.m2", "{part} payload roll inertia about its own CoG", False, PAYLOAD_INERTIA),
    "I_pitch": ("kg.m2", "{part} payload pitch inertia about its own CoG", False, PAYLOAD_INERTIA),
}
COUPLING_FIELDS = {
    "x": ("m", "fifth-wheel (kingpin) station, behind the first axle", False, STATION),
    "h": ("m", "fifth-wheel height above the road", True, LENGTH),
    "k_roll": (
        "N.m/rad",
        "fifth-wheel roll stiffness between the bodies",
        True,
        COUPLING_ROLL_STIFFNESS,
    ),
}
AXLE_FIELDS = {
    "m": ("kg", "axle {part} mass (axle, hubs, wheels, tyres)", True, MASS),
    "I_roll": ("kg.m2", "axle {part} roll inertia about its CoG", True, INERTIA),
    "track": ("m", "axle {part} track (dual centres), full width", True, LENGTH),
    "spring_track": ("m", "axle {part} spring track, full width", True, LENGTH),
    "k": ("N/m", "axle {part} spring stiffness, per side", True, STIFFNESS),
    "c": ("N.s/m", "axle {part} damper coefficient, per side", False, DAMPING),
    "k_t": ("N/m", "axle {part} tyre vertical stiffness, per tyre", True, STIFFNESS),
    "dual_spacing": ("m", "axle {part} spacing of the tyres of a dual pair", False, SPACING),
    "k_arb": ("N.m/rad", "axle {part} anti-roll bar stiffness", False, ROLL_STIFFNESS),
    "h_rc": ("m", "axle {part} roll-centre height above the road", True, LENGTH),
    "h_u": ("m", "axle {part} CoG (wheel-centre) height above the road", True, LENGTH),
    "relax": ("m", "axle {part} tyre lateral relaxation length", True, LENGTH),
}
GROUP_FIELDS = {
    "load_sharing": (
        "1",
        "axle group {part} load sharing (0 none .. 1 ideal equaliser)",
        False,
        SHARE,
    ),
}


@dataclass(frozen=True)
class Body:
    """A rigid body (a chassis with its payload combined), as the equations use it."""

    name: str
    m: float
    x: float  # CoG station behind the first axle [m]
    h: float  # CoG height [m]
    e: float  # CoG lateral offset, + = left [m]
    I_roll: float
    I_pitch: float


@dataclass(frozen=True)
class Coupling:
    """A fifth wheel: vertical and lateral coincidence at (x, h), pitch free, roll elastic."""

    front: int  # index of the towing body
    rear: int  # index of the towed body
    x: float
    h: float
    k_roll: float


@dataclass(frozen=True)
class Axle:
    """A solid axle pinned to its body at its roll centre (docs/semitrailer.md, section 3)."""

    index: int  # 1-based, front to rear
    body: int
    x: float
    m: float
    I_roll: float
    half_track: float
    half_spring_track: float
    k: float
    c: float
    tyres_per_side: int
    k_t: float  # per tyre
    dual_spacing: float
    k_arb: float
    h_rc: float
    h_u: float
    relax: float


@dataclass(frozen=True)
class Group:
    """Axles whose springs are linked by an equaliser (load_sharing 0..1)."""

    index: int
    axles: tuple[int, ...]  # 0-based axle indices
    load_sharing: float


@dataclass(frozen=True)
class Parts:
    name: str
    bodies: tuple[Body, ...]
    coupling: Coupling | None
    axles: tuple[Axle, ...]
    groups: tuple[Group, ...]
    speed: float
    crossfall: float
    C_c: float
    g: float


class VehicleFile:
    """One parameter file: its structure (which parts, which body each axle is on, tyre counts,
    groups) and its numbers as ParameterSpecs."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        with open(self.path, "rb") as handle:
            data = tomllib.load(handle)
        self.data = data
        self.name = data["name"]
        self.description = data["description"]
        self.body_names = tuple(data["bodies"])
        self.has_payload = {b: "payload" in data["bodies"][b] for b in self.body_names}
        self.coupling = data.get("coupling")
        self.axles = data["axles"]
        self.groups = data.get("groups", [])
        specs = [self._spec(n, data[n], *GLOBAL_FIELDS[n]) for n in GLOBAL_FIELDS]
        for b in self.body_names:
            body = data["bodies"][b]
            specs += [self._spec(f"{b}_{f}", body[f], *BODY_FIELDS[f], part=b) for f in BODY_FIELDS]
            if self.has_payload[b]:
                payload = body["payload"]
                specs += [
                    self._spec(f"{b}_payload_{f}", payload[f], *PAYLOAD_FIELDS[f], part=b)
                    for f in PAYLOAD_FIELDS
                ]
        if self.coupling is not None:
            specs += [
                self._spec(f"coupling_{f}", self.coupling[f], *COUPLING_FIELDS[f])
                for f in COUPLING_FIELDS
            ]
        for i, axle in enumerate(self.axles, start=1):
            specs.append(
                ParameterSpec(
                    f"x_axle_{i}",
                    float(axle["x"]),
                    "m",
                    f"axle {i} station, behind the first axle (the axle layout)",
                    False,
                    STATION,
                )
            )
            specs += [
                self._spec(f"axle{i}_{f}", axle[f], *AXLE_FIELDS[f], part=str(i))
                for f in AXLE_FIELDS
            ]
        for j, group in enumerate(self.groups, start=1):
            specs += [
                self._spec(f"group{j}_{f}", group[f], *GROUP_FIELDS[f], part=str(j))
                for f in GROUP_FIELDS
            ]
        self.parameters: tuple[ParameterSpec, ...] = tuple(specs)
        self.defaults = {s.name: s.default for s in self.parameters}

    @staticmethod
    def _spec(name, value, unit, text, positive, plausible, part="") -> ParameterSpec:
        return ParameterSpec(name, float(value), unit, text.format(part=part), positive, plausible)

    @property
    def n_axles(self) -> int:
        return len(self.axles)

    def parts(self, values: Mapping[str, float]) -> Parts:
        """The parts for a set of flat parameter values (the defaults or a master's)."""
        v = values
        bodies = []
        for b in self.body_names:
            bodies.append(
                combine(
                    b,
                    [v[f"{b}_{f}"] for f in BODY_FIELDS],
                    [v[f"{b}_payload_{f}"] for f in PAYLOAD_FIELDS]
                    if self.has_payload[b]
                    else None,
                )
            )
        coupling = None
        if self.coupling is not None:
            coupling = Coupling(
                front=self.body_names.index(self.coupling["front"]),
                rear=self.body_names.index(self.coupling["rear"]),
                x=v["coupling_x"],
                h=v["coupling_h"],
                k_roll=v["coupling_k_roll"],
            )
        axles = []
        for i, axle in enumerate(self.axles, start=1):
            f = {name: v[f"axle{i}_{name}"] for name in AXLE_FIELDS}
            axles.append(
                Axle(
                    index=i,
                    body=self.body_names.index(axle["body"]),
                    x=v[f"x_axle_{i}"],
                    m=f["m"],
                    I_roll=f["I_roll"],
                    half_track=f["track"] / 2.0,
                    half_spring_track=f["spring_track"] / 2.0,
                    k=f["k"],
                    c=f["c"],
                    tyres_per_side=int(axle["tyres_per_side"]),
                    k_t=f["k_t"],
                    dual_spacing=f["dual_spacing"],
                    k_arb=f["k_arb"],
                    h_rc=f["h_rc"],
                    h_u=f["h_u"],
                    relax=f["relax"],
                )
            )
        groups = tuple(
            Group(j, tuple(a - 1 for a in group["axles"]), v[f"group{j}_load_sharing"])
            for j, group in enumerate(self.groups, start=1)
        )
        return Parts(
            self.name,
            tuple(bodies),
            coupling,
            tuple(axles),
            groups,
            v["speed"],
            v["crossfall"],
            v["C_c"],
            v["g"],
        )


def combine(name: str, chassis: list, payload: list | None) -> Body:
    """One rigid body of a chassis (m, x, h, e, I_roll, I_pitch) and its payload: combined mass,
    CoG, and inertias about the combined CoG by the parallel-axis theorem (roll: height and
    lateral offsets; pitch: height and station offsets)."""
    m, x, h, e, i_roll, i_pitch = chassis
    if payload is None or payload[0] == 0.0:
        return Body(name, m, x, h, e, i_roll, i_pitch)
    mp, xp, hp, ep, ip_roll, ip_pitch = payload
    total = m + mp
    xc, hc, ec = (m * x + mp * xp) / total, (m * h + mp * hp) / total, (m * e + mp * ep) / total
    roll = (
        i_roll
        + m * ((h - hc) ** 2 + (e - ec) ** 2)
        + ip_roll
        + mp * ((hp - hc) ** 2 + (ep - ec) ** 2)
    )
    pitch = (
        i_pitch
        + m * ((h - hc) ** 2 + (x - xc) ** 2)
        + ip_pitch
        + mp * ((hp - hc) ** 2 + (xp - xc) ** 2)
    )
    return Body(name, total, xc, hc, ec, roll, pitch)


def vehicle_file(name: str) -> VehicleFile:
    """A shipped vehicle by file stem, e.g. 'tractor_semitrailer'."""
    return VehicleFile(VEHICLES / f"{name}.toml")
