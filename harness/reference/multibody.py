"""The independent multibody truck (Exudyn) that takes TruckSim's place as the reference.

It shares no equations or code with Truck9DoF: three rigid bodies with finite rotations,
joints, spring-dampers and user-function tyres, assembled and integrated by Exudyn.

- Sprung body and two axles are 3-D rigid bodies in road-aligned axes (x forward, y left, z up
  normal to the road); gravity is tilted by the crossfall, [0, g sin psi, -g cos psi].
- Roll-centre joints: each axle is pinned to the body at its roll centre (x, y and yaw
  constrained; vertical motion, roll and pitch free). The road holds each axle's longitudinal
  position and pitch (constant speed, wheels on the road); the body's yaw is held (straight
  driving, no driver model).
- Suspension: a spring-damper per side along the line from an axle point at (x_i, +-S, h_rc - L_s)
  to a body point at (x_i, +-S, h_rc), L_s = 0.5 m; preloaded to carry the design load.
- Anti-roll bars: torsional springs between body and axle about x at the roll centre.
- Tyres: point contact below each wheel centre (+-T, axle height): vertical force
  max(0, P + k_t (road - dz)), unilateral. Lateral force per tyre with a relaxation length and
  the load-dependent Table B.1 characteristic, F_ss = -C_c F_z(t) v_y / V, first-order lag
  tau = L / V, advanced once per time step with the exact exponential.
- Crossfall: the truck drifts downhill at the slip angle that makes its tyres carry the lateral
  weight component (tan psi / C_c), as a truck without steering correction does; road heights
  depend on the station only, so the drift changes no input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..runs import interrupts
from ..vehicles.contract import DIAGNOSTICS, TYRE_FORCES

SPRING_LENGTH_M = 0.5
STEP_S = 5e-4


@dataclass
class ReferenceResult:
    time_s: np.ndarray
    outputs: dict[str, np.ndarray]


def simulate(
    parameters: dict[str, float],
    time_s: np.ndarray,
    road_left: np.ndarray,
    road_right: np.ndarray,
    record_every_s: float,
) -> ReferenceResult:
    """Run the multibody truck on a front-axle road input held constant between samples."""
    import exudyn as exu
    from exudyn.utilities import RigidBodyInertia

    p = dict(parameters)
    g, speed = p["g"], p["speed"]
    psi = math.atan(p["crossfall"])
    gravity = [0.0, g * math.sin(psi), -g * math.cos(psi)]
    wheelbase = p["a"] + p["b"]
    delay = wheelbase / speed
    t_in = np.asarray(time_s, float)
    road = np.column_stack([road_left, road_right]).astype(float)

    def road_at(t: float) -> np.ndarray:
        """Held sample of the front input at time t (before the start: the first sample)."""
        k = int(np.searchsorted(t_in, t + 1e-12, side="right")) - 1
        return road[max(k, 0)]

    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    ground = mbs.CreateGround()
    body = mbs.CreateRigidBody(
        referencePosition=[0.0, p["eccentricity"], p["h_s"]],
        inertia=RigidBodyInertia(
            mass=p["m_s"], inertiaTensor=np.diag([p["I_sr"], p["I_sp"], p["I_sp"]])
        ),
        gravity=gravity,
        returnDict=True,
    )
    axles = []
    for side, x in (("f", p["a"]), ("r", -p["b"])):
        m_u, i_u = p[f"m_u{side}"], p[f"I_u{side}"]
        axle = mbs.CreateRigidBody(
            referencePosition=[x, 0.0, p[f"h_u_{side}"]],
            inertia=RigidBodyInertia(mass=m_u, inertiaTensor=np.diag([i_u, 0.1 * i_u, i_u])),
            gravity=gravity,
            returnDict=True,
        )
        axles.append({"side": side, "x": x, **axle})

    b = body["bodyNumber"]
    mbs.CreateGenericJoint(
        bodyNumbers=[ground, b],
        position=[0.0, 0.0, p["h_s"]],
        constrainedAxes=[0, 0, 0, 0, 0, 1],
        useGlobalFrame=True,
    )
    # Holds the truck sideways for the static solution only: laterally it is free to drift.
    lateral_hold = mbs.CreateGenericJoint(
        bodyNumbers=[ground, b],
        position=[0.0, 0.0, p["h_s"]],
        constrainedAxes=[0, 1, 0, 0, 0, 0],
        useGlobalFrame=True,
    )
    share = {"f": p["b"] / wheelbase, "r": p["a"] / wheelbase}
    tyres = []
    for axle in axles:
        s, n = axle["side"], axle["bodyNumber"]
        x, h_rc, h_u = axle["x"], p[f"h_rc_{s}"], p[f"h_u_{s}"]
        # Longitudinally only the front roll centre is tied: with the road holding both axles,
        # a second tie would repeat the first (the body's pitch axis is the roll-centre line).
        longitudinal = 1 if s == "f" else 0
        mbs.CreateGenericJoint(
            bodyNumbers=[n, b],  # axle first: the joint axes follow the axle
            position=[x, 0.0, h_rc],
            constrainedAxes=[longitudinal, 1, 0, 0, 0, 1],
            useGlobalFrame=True,
        )
        mbs.CreateGenericJoint(
            bodyNumbers=[ground, n],
            position=[x, 0.0, h_u],
            constrainedAxes=[1, 0, 0, 0, 1, 0],
            useGlobalFrame=True,
        )
        spring_load = p["m_s"] * g * share[s] / 2.0
        half_spring = p[f"spring_track_{s}"] / 2.0
        for lateral in (half_spring, -half_spring):
            mbs.CreateSpringDamper(
                bodyNumbers=[n, b],
                localPosition0=[0.0, lateral, h_rc - SPRING_LENGTH_M - h_u],
                localPosition1=[x, lateral - p["eccentricity"], h_rc - p["h_s"]],
                referenceLength=SPRING_LENGTH_M,
                stiffness=p[f"k_{s}"],
                damping=p[f"c_{s}"],
                force=-spring_load,
            )  # exudyn: tension positive; the spring pushes
        if p[f"k_arb_{s}"] > 0:
            mbs.CreateTorsionalSpringDamper(
                bodyNumbers=[b, n],
                position=[x, 0.0, h_rc],
                axis=[1.0, 0.0, 0.0],
                stiffness=p[f"k_arb_{s}"],
                useGlobalFrame=True,
            )
        tyre_load = (p["m_s"] * g * share[s] + p[f"m_u{s}"] * g) / 2.0
        half_track = p[f"track_{s}"] / 2.0
        for index, lateral in ((0, half_track), (1, -half_track)):
            tyres.append(
                {
                    "axle": n,
                    "side": s,
                    "index": index,
                    "lateral": lateral,
                    "preload": tyre_load,
                    "k": p[f"k_t_{s}"],
                    "h_u": h_u,
                    "delay": 0.0 if s == "f" else delay,
                    "relax": p[f"relax_{s}"],
                    "Fz": tyre_load * math.cos(psi),
                    "Fy": -tyre_load * math.cos(psi) * math.tan(psi),
                }
            )

    position = exu.OutputVariableType.Position
    velocity = exu.OutputVariableType.Velocity

    # Exudyn's static solver runs its own load-step time; the rest state belongs to t = 0.
    solving_statics = {"on": True}

    def vertical_force(tyre: dict, t: float, lift: float) -> float:
        """Unilateral point tyre: lift = wheel-centre rise from its design height [m]."""
        t = 0.0 if solving_statics["on"] else t
        height = road_at(t - tyre["delay"])[tyre["index"]]
        return max(0.0, tyre["preload"] + tyre["k"] * (height - lift))

    for tyre in tyres:

        def spring(mbs_, t, item, displacement, velocity_, stiffness, damping, offset, tyre=tyre):
            tyre["Fz"] = vertical_force(tyre, t, displacement[2])
            return [0.0, 0.0, -tyre["Fz"]]  # connector force on the axle is minus this

        def lateral_load(mbs_, t, vector, tyre=tyre):
            return [0.0, tyre["Fy"], 0.0]

        x = p["a"] if tyre["side"] == "f" else -p["b"]
        tyre["connector"] = mbs.CreateCartesianSpringDamper(
            bodyNumbers=[ground, tyre["axle"]],
            localPosition0=[x, tyre["lateral"], tyre["h_u"]],
            localPosition1=[0.0, tyre["lateral"], 0.0],
            stiffness=[0.0, 0.0, tyre["k"]],
            damping=[0.0, 0.0, 0.0],
            springForceUserFunction=spring,
        )
        mbs.CreateForce(
            itemNumber=tyre["axle"],
            localPosition=[0.0, tyre["lateral"], -tyre["h_u"]],
            loadVector=[0.0, 0.0, 0.0],
            loadVectorUserFunction=lateral_load,
        )

    record_times = np.arange(0.0, t_in[-1] + 1e-9, record_every_s)
    names = TYRE_FORCES + DIAGNOSTICS
    recorded = {name: [] for name in names}
    state = {"next": 0, "last_t": 0.0}

    def roll_pitch(n: int) -> tuple[float, float]:
        r = np.asarray(
            mbs.GetObjectOutputBody(
                n, exu.OutputVariableType.RotationMatrix, localPosition=[0.0, 0.0, 0.0]
            )
        ).reshape(3, 3)
        return math.atan2(r[2, 1], r[2, 2]), -math.asin(max(-1.0, min(1.0, r[2, 0])))

    def record(t: float) -> None:
        forces = []
        for tyre in tyres:
            centre = mbs.GetObjectOutputBody(
                tyre["axle"], position, localPosition=[0.0, tyre["lateral"], 0.0]
            )
            forces.append(vertical_force(tyre, t, centre[2] - tyre["h_u"]))
        roll, pitch = roll_pitch(b)
        roll_f, roll_r = (
            roll_pitch(axles[0]["bodyNumber"])[0],
            roll_pitch(axles[1]["bodyNumber"])[0],
        )
        values = (
            *forces,
            roll,
            pitch,
            roll_f,
            roll_r,
            tyres[0]["Fy"] + tyres[1]["Fy"],
            tyres[2]["Fy"] + tyres[3]["Fy"],
            p["k_arb_f"] * (roll - roll_f),
            p["k_arb_r"] * (roll - roll_r),
        )
        for name, value in zip(names, values):
            recorded[name].append(value)

    def pre_step(mbs_, t):
        h = t - state["last_t"]
        state["last_t"] = t
        if h > 0:
            for tyre in tyres:
                contact = mbs.GetObjectOutputBody(
                    tyre["axle"], velocity, localPosition=[0.0, tyre["lateral"], -tyre["h_u"]]
                )
                steady = -p["C_c"] * tyre["Fz"] * contact[1] / speed
                decay = math.exp(-h * speed / tyre["relax"])
                tyre["Fy"] = steady + (tyre["Fy"] - steady) * decay
        while state["next"] < record_times.size and record_times[state["next"]] <= t + 1e-9:
            record(t)
            state["next"] += 1
        return not interrupts.pending()  # False stops the solver: Ctrl-C acts at the next step

    mbs.Assemble()
    static = exu.SimulationSettings()
    static.staticSolver.verboseMode = 0
    static.solutionSettings.writeSolutionToFile = False  # no solution/ folder in the cwd
    mbs.SolveStatic(static)
    solving_statics["on"] = False
    mbs.SetObjectParameter(lateral_hold, "activeConnector", False)
    current = mbs.systemData.GetSystemState(exu.ConfigurationType.Current)
    mbs.systemData.SetSystemState(current, exu.ConfigurationType.Initial)
    drift = speed * math.tan(psi) / p["C_c"]
    velocities = mbs.systemData.GetODE2Coordinates_t(exu.ConfigurationType.Initial)
    for node in (body["nodeNumber"], axles[0]["nodeNumber"], axles[1]["nodeNumber"]):
        velocities[mbs.GetNodeODE2Index(node) + 1] = drift
    mbs.systemData.SetODE2Coordinates_t(velocities, exu.ConfigurationType.Initial)
    mbs.SetPreStepUserFunction(pre_step)

    settings = exu.SimulationSettings()
    settings.timeIntegration.endTime = float(record_times[-1]) + STEP_S
    settings.timeIntegration.numberOfSteps = int(round(settings.timeIntegration.endTime / STEP_S))
    settings.timeIntegration.verboseMode = 0
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.solutionSettings.writeSolutionToFile = False
    settings.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.TrapezoidalIndex2)
    if interrupts.pending():
        raise interrupts.Interrupted("the reference simulation was stopped")
    count = min(len(recorded["Fz_fl"]), record_times.size)
    return ReferenceResult(
        record_times[:count], {k: np.asarray(v[:count]) for k, v in recorded.items()}
    )
