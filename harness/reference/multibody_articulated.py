"""The independent multibody reference (Exudyn) of a vehicle built from parts: a rigid truck, or
a tractor and semitrailer coupled at a fifth wheel, on any number of axles.

It takes the place of TruckSim for the vehicles of fmu_src/multiaxle_lib (TractorSemitrailer,
Tractor4x2Semitrailer) as multibody.py does for Truck9DoF, and shares no equations or code with
them: it reads the vehicle's parameter file (TOML) with tomllib, as a user would, and leaves the
physics to Exudyn's rigid bodies, joints and spring-dampers, assembled from the file's parts by
one builder (any number of axles, one or two bodies). Modelling choices (multibody.py's, but
for the axles' fore-and-aft location and the design loads of an indeterminate vehicle):

- Axes: road-aligned (x forward, y left, z up normal to the road); a station s of the file
  (metres behind the first axle) is at x = -s. Crossfall is a tilt of gravity,
  [0, g sin psi, -g cos psi], psi = atan(crossfall).
- Bodies: each body (tractor, trailer or the truck) is one 3-D rigid body with finite rotations
  (Euler parameters). A payload is combined with its body by Exudyn's RigidBodyInertia sum
  (mass, centre of mass and the full inertia tensor about the combined centre of mass); the
  file gives roll and pitch inertias, and the yaw inertia is taken as the pitch inertia (yaw is
  held, so it does not act). A payload off the centreline (trailer_payload_e) gives the body a
  roll-pitch product of inertia, which a model with separate roll and pitch inertias lacks.
- Fifth wheel: a spherical joint at the kingpin (x, y and z coincide; roll, pitch and yaw of
  the trailer free relative to the tractor) and a torsional spring about x between the bodies
  (coupling_k_roll, no damping): vertical, lateral and longitudinal forces pass, pitch is free,
  roll goes through the spring, as TractorSemitrailer's fifth wheel (docs/semitrailer.md
  sections 2-3; its longitudinal coincidence is in its kinetic energy, here in the joint).
- Straight driving, no driver model: the yaw of every body is held (a joint to the ground
  about z), so the combination keeps its articulation angle at 0 and moves sideways as one, as
  in TractorSemitrailer, which has no yaw.
- Roll-centre joints (Exudyn GenericJoint, axes carried by the axle): each axle is pinned to
  its body at its roll centre (x_i, 0, h_rc): longitudinal and lateral position and yaw
  constrained, vertical motion, roll and pitch free; the road holds each axle's pitch. So an
  axle moves fore and aft with its body at its roll centre (the suspension locates it, the
  wheels roll freely): as the tractor pitches, the kingpin moves fore and aft and the trailer
  moves with it, axles included. The road holds the vehicle's station at one point only, the
  towing body's first axle (constant speed, no longitudinal tyre forces elsewhere); a towed
  body is held longitudinally by the kingpin. The wheels' spin inertia is not modelled.
- Suspension: per side a spring-damper along the line from an axle point at (x_i, +-S,
  h_rc - 0.5 m) to a body point at (x_i, +-S, h_rc), preloaded with its design load. The line
  of the spring force passes through the roll-centre height, so the spring loads act on body
  and axle at that height, as the FMU's supports do. Since the axle follows its body fore and
  aft at that height, the line does not tilt fore and aft (a preloaded 0.5 m strut between an
  axle held by the road and a body moving fore and aft would add a negative longitudinal
  stiffness P / 0.5 m: 1.2 % of the tractor's pitch stiffness through the kingpin). Anti-roll
  bars: torsional springs about x between body and axle at the roll centre.
- Design loads (the preloads): the loads the elastic vehicle takes at its design configuration
  on a level road with every centre of gravity on the centreline: the same Exudyn model with
  unstressed springs and tyres (tyres bilateral) at the design configuration, loaded with
  gravity scaled by DESIGN_GRAVITY_SCALE so that it stays in that configuration, solved with
  Exudyn's static solver; forces scaled back. For a body on two axles that is the lever rule;
  for a tandem or tridem on separate springs (load sharing 0) it is the statically
  indeterminate, elastic share, which is how docs/semitrailer.md (section 5) defines the
  vehicle. Equalisers (load sharing > 0) are not modelled: such a file is refused.
- Tyres: one point contact per tyre below its wheel centre; a dual pair is two tyres at
  +-dual_spacing/2 about the pair's centre (track/2), both on the road of their wheel path;
  vertical force max(0, P + k_t (road - lift)), unilateral (Cartesian spring-damper to the
  ground with a user function that follows the road, held per sample, read x_i / V after the
  first axle's); a wheel station's force is the sum of its tyres'. Lateral force per tyre at its
  contact point with a relaxation length and the load-dependent Table B.1 characteristic,
  F_ss = -C_c F_z(t) v_y / V, first-order lag tau = L / V, advanced once per time step with the
  exact exponential.
- Crossfall: with no steering correction the combination drifts downhill at the slip angle that
  makes its tyres carry the lateral weight (tan psi / C_c), as multibody.py's truck; road heights
  depend on the station only, so the drift changes no input.
- Static equilibrium by Exudyn's static solver (sideways held, lateral tyre forces at their
  design share of the lateral weight), then TrapezoidalIndex2 with 0.5 ms steps and modified
  Newton.

Recorded every record_every_s: Fz_<i>l, Fz_<i>r per axle (wheel stations, the FMU's names),
roll_<body>, pitch_<body> (ISO 8855: + = right side down, + = nose down), Fy_<i> (lateral
tyre force of axle i, + = left, crossfall reaction included), M_coupling (the fifth-wheel roll
spring's moment on the towed body, + when the tractor rolls more than the trailer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..runs import interrupts

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
#: Where the vehicles built from parts keep their parameter files (read only).
VEHICLES = ROOT / "fmu_src" / "multiaxle_lib" / "vehicles"
SPRING_LENGTH_M = 0.5
STEP_S = 5e-4
#: Gravity of the design-load solve, as a share of g: small enough that the vehicle stays in its
#: design configuration (deflections under a micrometre), so that gravity's overturning moments
#: of a sagging vehicle stay out of the load shares (at full g they would shift 1.4 % of axle
#: 3's load of the tractor-semitrailer); the shares agree with 1e-6 to 1e-7.
DESIGN_GRAVITY_SCALE = 1e-5
SIDES = (("l", 0, 1.0), ("r", 1, -1.0))  # label, road column, sign of y (left +)


class VehicleModelError(ValueError):
    """A parameter file (or parameter set) this model cannot build; the message says why."""


@dataclass
class ReferenceResult:
    time_s: np.ndarray
    outputs: dict[str, np.ndarray]


@dataclass(frozen=True)
class Structure:
    """What a parameter file says besides its numbers: which parts, which body each axle is on,
    how many tyres it has per side, which axles form groups."""

    name: str
    bodies: tuple[str, ...]
    payloads: tuple[str, ...]  # bodies with a payload block
    coupling: tuple[str, str] | None  # (towing body, towed body)
    axle_bodies: tuple[str, ...]  # per axle, front to rear
    tyres_per_side: tuple[int, ...]
    groups: tuple[tuple[int, ...], ...]  # 1-based axle numbers

    @property
    def n_axles(self) -> int:
        return len(self.axle_bodies)

    def as_json(self) -> dict:
        return {
            "name": self.name,
            "bodies": list(self.bodies),
            "payloads": list(self.payloads),
            "coupling": list(self.coupling) if self.coupling else None,
            "axle_bodies": list(self.axle_bodies),
            "tyres_per_side": list(self.tyres_per_side),
            "groups": [list(g) for g in self.groups],
        }

    @classmethod
    def from_json(cls, data: dict) -> Structure:
        return cls(
            name=data["name"],
            bodies=tuple(data["bodies"]),
            payloads=tuple(data["payloads"]),
            coupling=tuple(data["coupling"]) if data["coupling"] else None,
            axle_bodies=tuple(data["axle_bodies"]),
            tyres_per_side=tuple(int(n) for n in data["tyres_per_side"]),
            groups=tuple(tuple(int(a) for a in g) for g in data["groups"]),
        )


def _numbers(table: dict, prefix: str, skip: tuple[str, ...] = ()) -> dict[str, float]:
    return {
        f"{prefix}{key}": float(value)
        for key, value in table.items()
        if key not in skip and isinstance(value, (int, float)) and not isinstance(value, bool)
    }


def read_vehicle_file(path: Path) -> tuple[Structure, dict[str, float]]:
    """The structure and the numbers of a parameter file, the numbers under the FMU's parameter
    names (docs/semitrailer.md section 1: tractor_m, trailer_payload_h, coupling_k_roll,
    x_axle_3, axle3_k, group2_load_sharing, speed, crossfall, C_c, g)."""
    with open(path, "rb") as handle:
        data = tomllib.load(handle)
    values = _numbers(data, "")
    bodies = tuple(data["bodies"])
    payloads = []
    for body in bodies:
        table = data["bodies"][body]
        values.update(_numbers(table, f"{body}_"))
        if isinstance(table.get("payload"), dict):
            payloads.append(body)
            values.update(_numbers(table["payload"], f"{body}_payload_"))
    coupling = None
    if "coupling" in data:
        coupling = (data["coupling"]["front"], data["coupling"]["rear"])
        values.update(_numbers(data["coupling"], "coupling_"))
    axle_bodies, tyres = [], []
    for i, axle in enumerate(data["axles"], start=1):
        axle_bodies.append(axle["body"])
        tyres.append(int(axle["tyres_per_side"]))
        values[f"x_axle_{i}"] = float(axle["x"])
        values.update(_numbers(axle, f"axle{i}_", skip=("x", "tyres_per_side")))
    groups = []
    for j, group in enumerate(data.get("groups", []), start=1):
        groups.append(tuple(int(a) for a in group["axles"]))
        values.update(_numbers(group, f"group{j}_", skip=("axles",)))
    structure = Structure(
        name=data["name"],
        bodies=bodies,
        payloads=tuple(payloads),
        coupling=coupling,
        axle_bodies=tuple(axle_bodies),
        tyres_per_side=tuple(tyres),
        groups=tuple(groups),
    )
    return structure, values


def wheel_labels(structure: Structure) -> tuple[str, ...]:
    return tuple(f"{i}{side}" for i in range(1, structure.n_axles + 1) for side in "lr")


def output_names(structure: Structure) -> tuple[str, ...]:
    """The recorded outputs, in the FMU's names and order."""
    names = [f"Fz_{label}" for label in wheel_labels(structure)]
    for body in structure.bodies:
        names += [f"roll_{body}", f"pitch_{body}"]
    names += [f"Fy_{i}" for i in range(1, structure.n_axles + 1)]
    if structure.coupling is not None:
        names.append("M_coupling")
    return tuple(names)


@dataclass(frozen=True)
class DesignLoads:
    """Preloads of the design configuration [N]: per axle, (left, right) spring loads and the
    load of each tyre (left tyres, then right tyres, each side inner to outer as built)."""

    springs: tuple[tuple[float, float], ...]
    tyres: tuple[tuple[float, ...], ...]


class _Values(dict):
    def __missing__(self, key):
        raise VehicleModelError(f"the parameter set has no value for '{key}'")


def _roll_pitch(mbs, exu, body: int) -> tuple[float, float]:
    r = np.asarray(
        mbs.GetObjectOutputBody(body, exu.OutputVariableType.RotationMatrix, [0.0, 0.0, 0.0])
    ).reshape(3, 3)
    return math.atan2(r[2, 1], r[2, 2]), -math.asin(max(-1.0, min(1.0, r[2, 0])))


def _no_files(settings) -> None:
    """No solution/ folder in the working directory."""
    settings.solution.file.write = False


class _Assembly:
    """One Exudyn system of the vehicle.

    design=None: the design-load model (unstressed, level, centred, scaled gravity, bilateral
    tyres, no lateral forces); else the vehicle with those preloads, crossfall and offsets.
    """

    def __init__(self, parameters, structure: Structure, design: DesignLoads | None, road_at):
        import exudyn as exu
        from exudyn.utilities import RigidBodyInertia

        self.exu = exu
        p = self.p = _Values(parameters)
        s = self.s = structure
        self.design = design
        self.road_at = road_at
        if len(s.bodies) > 2 or (len(s.bodies) == 2) != (s.coupling is not None):
            raise VehicleModelError(
                f"{s.name}: this model builds one body, or two coupled at a fifth wheel"
            )
        for j, group in enumerate(s.groups, start=1):
            if p[f"group{j}_load_sharing"] != 0.0:
                raise VehicleModelError(
                    f"{s.name}: group {j} (axles {group}) has load sharing"
                    f" {p[f'group{j}_load_sharing']}; equalisers are not modelled here"
                )
        levelled = design is None
        g = p["g"]
        if levelled:
            psi = 0.0
            gravity = [0.0, 0.0, -g * DESIGN_GRAVITY_SCALE]
        else:
            psi = math.atan(p["crossfall"])
            gravity = [0.0, g * math.sin(psi), -g * math.cos(psi)]
        self.psi = psi
        self.speed = p["speed"]
        sc = self.sc = exu.SystemContainer()
        mbs = self.mbs = sc.AddSystem()
        ground = mbs.CreateGround()

        def offset(name: str) -> float:
            return 0.0 if levelled else p[name]

        # ----- bodies: chassis + payload combined by Exudyn's inertia arithmetic
        self.bodies, self.body_nodes, self.body_position = {}, [], {}
        for name in s.bodies:
            chassis_at = np.array([-p[f"{name}_x"], offset(f"{name}_e"), p[f"{name}_h"]])
            inertia = RigidBodyInertia(
                mass=p[f"{name}_m"],
                inertiaTensor=np.diag(
                    [p[f"{name}_I_roll"], p[f"{name}_I_pitch"], p[f"{name}_I_pitch"]]
                ),
            )
            if name in s.payloads and p[f"{name}_payload_m"] > 0.0:
                load_at = np.array(
                    [
                        -p[f"{name}_payload_x"],
                        offset(f"{name}_payload_e"),
                        p[f"{name}_payload_h"],
                    ]
                )
                i_roll, i_pitch = p[f"{name}_payload_I_roll"], p[f"{name}_payload_I_pitch"]
                inertia = inertia + RigidBodyInertia(
                    mass=p[f"{name}_payload_m"],
                    inertiaTensor=np.diag([i_roll, i_pitch, i_pitch]),
                    com=load_at - chassis_at,
                    inertiaTensorAtCOM=True,
                )
            centre = chassis_at + np.asarray(inertia.com)
            inertia = inertia.Translated(-np.asarray(inertia.com))  # about the combined CoG
            made = mbs.CreateRigidBody(
                referencePosition=list(centre), inertia=inertia, gravity=gravity, returnDict=True
            )
            self.bodies[name] = made["bodyNumber"]
            self.body_nodes.append(made["nodeNumber"])
            self.body_position[name] = centre
            mbs.CreateGenericJoint(  # straight driving: no yaw
                itemNumbers=[ground, made["bodyNumber"]],
                position=list(centre),
                constrainedAxes=[0, 0, 0, 0, 0, 1],
                useGlobalFrame=True,
            )
        front = s.coupling[0] if s.coupling else s.bodies[0]
        towed = s.coupling[1] if s.coupling else None
        # Holds the vehicle sideways for the static solution only.
        self.lateral_hold = mbs.CreateGenericJoint(
            itemNumbers=[ground, self.bodies[front]],
            position=list(self.body_position[front]),
            constrainedAxes=[0, 1, 0, 0, 0, 0],
            useGlobalFrame=True,
        )
        if s.coupling is not None:
            kingpin = [-p["coupling_x"], 0.0, p["coupling_h"]]
            pair = [self.bodies[front], self.bodies[towed]]
            mbs.CreateSphericalJoint(itemNumbers=pair, position=kingpin, useGlobalFrame=True)
            mbs.CreateTorsionalSpringDamper(
                itemNumbers=pair,
                position=kingpin,
                axis=[1.0, 0.0, 0.0],
                stiffness=p["coupling_k_roll"],
                useGlobalFrame=True,
            )

        # ----- axles, roll-centre joints, suspension, tyres
        self.axles, self.axle_nodes, self.springs, self.tyres = [], [], [], []
        # The road holds the vehicle longitudinally at one axle: the towing body's first.
        anchor = 1 + s.axle_bodies.index(front) if front in s.axle_bodies else None
        if anchor is None:
            raise VehicleModelError(f"{s.name}: body {front!r} has no axle")
        for i, body_name in enumerate(s.axle_bodies, start=1):
            if body_name not in self.bodies:
                raise VehicleModelError(f"{s.name}: axle {i} is on an unknown body {body_name!r}")
            a = f"axle{i}_"
            x, h_u, h_rc = -p[f"x_axle_{i}"], p[a + "h_u"], p[a + "h_rc"]
            i_u = p[a + "I_roll"]
            made = mbs.CreateRigidBody(
                referencePosition=[x, 0.0, h_u],
                inertia=RigidBodyInertia(
                    mass=p[a + "m"], inertiaTensor=np.diag([i_u, 0.1 * i_u, i_u])
                ),
                gravity=gravity,
                returnDict=True,
            )
            n = made["bodyNumber"]
            self.axles.append(n)
            self.axle_nodes.append(made["nodeNumber"])
            b = self.bodies[body_name]
            mbs.CreateGenericJoint(
                itemNumbers=[n, b],  # axle first: the joint axes follow the axle
                position=[x, 0.0, h_rc],
                constrainedAxes=[1, 1, 0, 0, 0, 1],
                useGlobalFrame=True,
            )
            mbs.CreateGenericJoint(  # the road: pitch (and, at the anchor, the station)
                itemNumbers=[ground, n],
                position=[x, 0.0, h_u],
                constrainedAxes=[1 if i == anchor else 0, 0, 0, 0, 1, 0],
                useGlobalFrame=True,
            )
            centre = self.body_position[body_name]
            half_spring = p[a + "spring_track"] / 2.0
            pair = []
            for _, column, sign in SIDES:
                lateral = sign * half_spring
                preload = 0.0 if design is None else design.springs[i - 1][column]
                pair.append(
                    mbs.CreateSpringDamper(
                        itemNumbers=[n, b],
                        localPosition0=[0.0, lateral, h_rc - SPRING_LENGTH_M - h_u],
                        localPosition1=list(np.array([x, lateral, h_rc]) - centre),
                        referenceLength=SPRING_LENGTH_M,
                        stiffness=p[a + "k"],
                        damping=p[a + "c"],
                        force=-preload,
                    )  # exudyn: tension positive; the spring pushes
                )
            self.springs.append(pair)
            if p[a + "k_arb"] > 0.0:
                mbs.CreateTorsionalSpringDamper(
                    itemNumbers=[b, n],
                    position=[x, 0.0, h_rc],
                    axis=[1.0, 0.0, 0.0],
                    stiffness=p[a + "k_arb"],
                    useGlobalFrame=True,
                )
            count = s.tyres_per_side[i - 1]
            half_track, spacing = p[a + "track"] / 2.0, p[a + "dual_spacing"]
            for _, column, sign in SIDES:
                for j in range(count):
                    lateral = sign * half_track + (j - (count - 1) / 2.0) * spacing
                    load = 0.0 if design is None else design.tyres[i - 1][column * count + j]
                    self.tyres.append(
                        {
                            "axle": i - 1,
                            "body": n,
                            "x": x,
                            "column": column,
                            "lateral": lateral,
                            "preload": load,
                            "k": p[a + "k_t"],
                            "h_u": h_u,
                            "delay": p[f"x_axle_{i}"] / self.speed,
                            "relax": p[a + "relax"],
                            "Fz": load * math.cos(psi),
                            "Fy": -load * math.sin(psi),
                        }
                    )
        self.solving_statics = True
        for tyre in self.tyres:
            self._add_tyre(ground, tyre)

    def vertical_force(self, tyre: dict, t: float, lift: float) -> float:
        """Point tyre: lift = wheel-centre rise from its design height [m]."""
        if self.design is None:  # the design-load model: bilateral, on a level road
            return -tyre["k"] * lift
        t = 0.0 if self.solving_statics else t
        height = self.road_at(t - tyre["delay"])[tyre["column"]]
        return max(0.0, tyre["preload"] + tyre["k"] * (height - lift))

    def _add_tyre(self, ground, tyre: dict) -> None:
        mbs = self.mbs

        def spring(mbs_, t, item, displacement, velocity_, stiffness, damping, offset, tyre=tyre):
            tyre["Fz"] = self.vertical_force(tyre, t, displacement[2])
            return [0.0, 0.0, -tyre["Fz"]]  # connector force on the axle is minus this

        def lateral_load(mbs_, t, vector, tyre=tyre):
            return [0.0, tyre["Fy"], 0.0]

        mbs.CreateCartesianSpringDamper(
            itemNumbers=[ground, tyre["body"]],
            localPosition0=[tyre["x"], tyre["lateral"], tyre["h_u"]],
            localPosition1=[0.0, tyre["lateral"], 0.0],
            stiffness=[0.0, 0.0, tyre["k"]],
            damping=[0.0, 0.0, 0.0],
            springForceUserFunction=spring,
        )
        if self.design is not None:
            mbs.CreateForce(
                bodyNumber=tyre["body"],
                localPosition=[0.0, tyre["lateral"], -tyre["h_u"]],
                loadVector=[0.0, 0.0, 0.0],
                loadVectorUserFunction=lateral_load,
            )

    # ----- reading the state
    def tyre_forces(self, t: float) -> list[float]:
        position = self.exu.OutputVariableType.Position
        forces = []
        for tyre in self.tyres:
            centre = self.mbs.GetObjectOutputBody(
                tyre["body"], position, localPosition=[0.0, tyre["lateral"], 0.0]
            )
            forces.append(self.vertical_force(tyre, t, centre[2] - tyre["h_u"]))
        return forces

    def station_forces(self, forces: list[float]) -> list[float]:
        """Per wheel station (1l, 1r, 2l, ...): the sum of its tyres."""
        stations = [0.0] * (2 * self.s.n_axles)
        for tyre, force in zip(self.tyres, forces):
            stations[2 * tyre["axle"] + tyre["column"]] += force
        return stations

    def spring_loads(self) -> list[tuple[float, float]]:
        """Compression force of each axle's springs (left, right) [N]."""
        exu, mbs = self.exu, self.mbs
        loads = []
        for pair in self.springs:
            side = []
            for spring in pair:
                force = np.asarray(mbs.GetObjectOutput(spring, exu.OutputVariableType.Force))
                markers = mbs.GetObject(spring)["markerNumbers"]
                ends = [
                    np.asarray(mbs.GetMarkerOutput(m, exu.OutputVariableType.Position))
                    for m in markers
                ]
                direction = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
                side.append(-float(force @ direction))
            loads.append(tuple(side))
        return loads

    def solve_static(self) -> None:
        exu, mbs = self.exu, self.mbs
        mbs.Assemble()
        static = exu.SimulationSettings()
        static.staticSolver.verboseMode = 0
        _no_files(static)
        mbs.SolveStatic(static)
        self.solving_statics = False


def design_loads(parameters: dict, structure: Structure) -> DesignLoads:
    """The preloads: the elastic vehicle's loads at its design configuration (module doc)."""
    model = _Assembly(parameters, structure, None, None)
    model.solve_static()
    scale = 1.0 / DESIGN_GRAVITY_SCALE
    springs = tuple((left * scale, right * scale) for left, right in model.spring_loads())
    forces = [f * scale for f in model.tyre_forces(0.0)]
    tyres = []
    for i in range(structure.n_axles):
        tyres.append(tuple(f for f, tyre in zip(forces, model.tyres) if tyre["axle"] == i))
    return DesignLoads(springs=springs, tyres=tuple(tyres))


def _held(time_s: np.ndarray, left: np.ndarray, right: np.ndarray):
    t_in = np.asarray(time_s, float)
    road = np.column_stack([left, right]).astype(float)

    def road_at(t: float) -> np.ndarray:
        """Held sample of the first axle's input at time t (before the start: the first)."""
        k = int(np.searchsorted(t_in, t + 1e-12, side="right")) - 1
        return road[max(k, 0)]

    return road_at


def static_wheel_loads(
    parameters: dict, structure: Structure, road: tuple[float, float] = (0.0, 0.0)
) -> dict[str, float]:
    """Wheel-station loads at rest [N] (label -> N) on constant road heights, with the
    parameters' crossfall and offsets: the state every simulation starts from."""
    design = design_loads(parameters, structure)
    model = _Assembly(parameters, structure, design, lambda t: np.asarray(road, float))
    model.solve_static()
    stations = model.station_forces(model.tyre_forces(0.0))
    return dict(zip(wheel_labels(structure), stations))


def simulate(
    parameters: dict,
    structure: Structure,
    time_s: np.ndarray,
    road_left: np.ndarray,
    road_right: np.ndarray,
    record_every_s: float,
) -> ReferenceResult:
    """Run the vehicle on a first-axle road input held constant between samples."""
    design = design_loads(parameters, structure)
    model = _Assembly(parameters, structure, design, _held(time_s, road_left, road_right))
    exu, mbs, p, s = model.exu, model.mbs, model.p, structure
    speed = model.speed
    velocity = exu.OutputVariableType.Velocity
    t_end = float(np.asarray(time_s, float)[-1])
    record_times = np.arange(0.0, t_end + 1e-9, record_every_s)
    names = output_names(s)
    recorded = {name: [] for name in names}
    state = {"next": 0, "last_t": 0.0}
    k_roll = p["coupling_k_roll"] if s.coupling else 0.0

    def record(t: float) -> None:
        values = model.station_forces(model.tyre_forces(t))
        angles = {b: _roll_pitch(mbs, exu, model.bodies[b]) for b in s.bodies}
        for b in s.bodies:
            values += list(angles[b])
        lateral = [0.0] * s.n_axles
        for tyre in model.tyres:
            lateral[tyre["axle"]] += tyre["Fy"]
        values += lateral
        if s.coupling:
            values.append(k_roll * (angles[s.coupling[0]][0] - angles[s.coupling[1]][0]))
        for name, value in zip(names, values):
            recorded[name].append(value)

    def pre_step(mbs_, t):
        h = t - state["last_t"]
        state["last_t"] = t
        if h > 0:
            for tyre in model.tyres:
                contact = mbs.GetObjectOutputBody(
                    tyre["body"], velocity, localPosition=[0.0, tyre["lateral"], -tyre["h_u"]]
                )
                steady = -p["C_c"] * tyre["Fz"] * contact[1] / speed
                decay = math.exp(-h * speed / tyre["relax"])
                tyre["Fy"] = steady + (tyre["Fy"] - steady) * decay
        while state["next"] < record_times.size and record_times[state["next"]] <= t + 1e-9:
            record(t)
            state["next"] += 1
        return not interrupts.pending()  # False stops the solver: Ctrl-C acts at the next step

    model.solve_static()
    mbs.SetObjectParameter(model.lateral_hold, "activeConnector", False)
    current = mbs.systemData.GetSystemState(exu.ConfigurationType.Current)
    mbs.systemData.SetSystemState(current, exu.ConfigurationType.Initial)
    drift = speed * math.tan(model.psi) / p["C_c"]
    velocities = mbs.systemData.GetODE2Coordinates_t(exu.ConfigurationType.Initial)
    for node in (*model.body_nodes, *model.axle_nodes):
        velocities[mbs.GetNodeODE2Index(node) + 1] = drift
    mbs.systemData.SetODE2Coordinates_t(velocities, exu.ConfigurationType.Initial)
    mbs.SetPreStepUserFunction(pre_step)

    settings = exu.SimulationSettings()
    settings.timeIntegration.endTime = float(record_times[-1]) + STEP_S
    settings.timeIntegration.numberOfSteps = int(round(settings.timeIntegration.endTime / STEP_S))
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.newton.useModifiedNewton = True
    _no_files(settings)
    settings.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.TrapezoidalIndex2)
    if interrupts.pending():
        raise interrupts.Interrupted("the reference simulation was stopped")
    count = min(len(recorded[names[0]]), record_times.size)
    return ReferenceResult(
        record_times[:count], {k: np.asarray(v[:count]) for k, v in recorded.items()}
    )
