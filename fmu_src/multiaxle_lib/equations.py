"""Equations of motion of a vehicle built from parts, assembled element by element.

Derivation: docs/semitrailer.md. Road-aligned axes (x forward, y left, z normal to the road),
ISO 8855 signs (roll + = right side down, pitch + = nose down), positions are deviations from
the design configuration (level, loaded, on a level road). Every element (spring, damper, tyre,
anti-roll bar, fifth-wheel roll spring, mass) acts between points whose displacements are
linear in the generalised coordinates q: a row J with displacement = J q. Then

    M = sum m J^T J,   K = sum k J^T J + K_geo,   C = sum c J^T J,

and the generalised forces of preloads, gravity, road inputs and lateral tyre forces are
sum F J^T. The fifth wheel's vertical and lateral coincidence is built into the coordinates
(the towed body's heave and lateral position are functions of the others), so no stiff element
stands for it. K_geo is gravity's overturning stiffness: for each rigid body and each of its
rotations, the static vertical forces acting on it times their heights (section 4).

`PartsForces` runs on floats (functions=math) and on sympy symbols (functions=sympy; arrays hold
objects), so that C can be generated from this file as fmu_src/native/generate.py does for the
truck. `VehicleEquations` turns it into the affine system the stepper takes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from vehicle_fmi.parameters import ParameterError

from .vehicle import Parts

LEFT, RIGHT = +1.0, -1.0
SIDES = (LEFT, RIGHT)


class PartsForces:
    """Kinematic rows, element matrices and static loads of a vehicle made of Parts."""

    def __init__(self, parts: Parts, functions=math) -> None:
        self.parts = parts
        self.functions = functions
        self._dtype = float if functions is math else object
        bodies, axles = parts.bodies, parts.axles
        if len(bodies) == 2 and parts.coupling is None:
            raise ParameterError("two bodies need a coupling between them")
        if len(bodies) > 2:
            raise ParameterError("this model couples at most two bodies (one fifth wheel)")
        self.n_bodies, self.n_axles = len(bodies), len(axles)
        # Generalised coordinates q: body 0 (z, pitch, roll), towed body (pitch, roll), the
        # combination's lateral position y, then per axle (z_u, roll_u).
        names = ["z_0", "pitch_0", "roll_0"]
        if self.n_bodies == 2:
            names += ["pitch_1", "roll_1"]
        self.y_index = len(names)
        names.append("y")
        for axle in axles:
            names += [f"z_u{axle.index}", f"roll_u{axle.index}"]
        self.q_names = tuple(names)
        self.n_q = len(names)
        self.position_index = tuple(i for i in range(self.n_q) if i != self.y_index)
        psi = functions.atan(parts.crossfall)
        self.g_normal = parts.g * functions.cos(psi)
        self.g_lateral = parts.g * functions.sin(psi)
        # Specific forces per unit road geometry at a station (crossfall change, curvature),
        # linearised about psi as Truck9DoF's (docs/model.md, section 11).
        cos_psi, sin_psi, v2 = functions.cos(psi), functions.sin(psi), parts.speed**2
        self.lateral_per_geometry = (parts.g * cos_psi**3, -v2 * cos_psi)
        self.normal_per_geometry = (-parts.g * sin_psi * cos_psi**2, v2 * sin_psi)
        # Geometry stations: every axle, then every body's CoG (each mass at its own).
        self.n_stations = len(axles) + len(bodies)
        # Design loads: the elastic static solution on a level road with the CoGs centred
        # (docs/semitrailer.md, section 5).
        design = PartsForces._rows(self, centred=True)
        self._design_rows = design
        self.spring_loads, self.tyre_loads, self.coupling_load = self._design_loads(design)
        self.rows = self._rows(centred=False)

    # ----- small helpers ------------------------------------------------------------------------
    def _zeros(self, shape) -> np.ndarray:
        return np.zeros(shape, dtype=self._dtype)

    def _unit(self, name: str) -> np.ndarray:
        row = self._zeros(self.n_q)
        row[self.q_names.index(name)] = 1
        return row

    def _solve(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self._dtype is float:
            return np.linalg.solve(a, b)
        import sympy

        # Round-off leaves entries of 1e-12 where the physics has zeros (e.g. roll-pitch terms
        # of a centred body); LU must not pivot on them.
        def is_zero(entry):
            return abs(entry) < 1e-6 if entry.is_Number else entry.is_zero

        solution = sympy.Matrix(a).LUsolve(sympy.Matrix(b), iszerofunc=is_zero)
        return np.array(solution, dtype=object).reshape(b.shape)

    # ----- kinematics ---------------------------------------------------------------------------
    def _rows(self, centred: bool) -> dict:
        """Rows (displacement = row @ q) of every body and axle point the elements act on.

        centred: CoGs on the centreline (the design configuration's load path)."""
        parts = self.parts
        bodies = [replace(b, e=0.0) if centred else b for b in parts.bodies]
        rows: dict = {"Z": [], "pitch": [], "roll": [], "Y": [], "X": []}
        rows["bodies"] = bodies
        # Body 0: its CoG heave, pitch, roll and lateral position are coordinates.
        rows["Z"].append(self._unit("z_0"))
        rows["pitch"].append(self._unit("pitch_0"))
        rows["roll"].append(self._unit("roll_0"))
        rows["Y"].append(self._unit("y"))
        rows["X"].append(None)  # longitudinal: set once the pitch-axis height is known
        if self.n_bodies == 2:
            c = parts.coupling
            front, rear = bodies[c.front], bodies[c.rear]
            pitch_r, roll_r = self._unit("pitch_1"), self._unit("roll_1")
            z_f, p_f, r_f, y_f = rows["Z"][0], rows["pitch"][0], rows["roll"][0], rows["Y"][0]
            # Fifth-wheel point (on the centreline, offset -e from each CoG): same vertical
            # and lateral displacement on both bodies. Forward offset from a CoG: x_b - x_c.
            dx_f, dx_r = front.x - c.x, rear.x - c.x
            z_point = z_f - front.e * r_f - dx_f * p_f
            rows["Z"].append(z_point + rear.e * roll_r + dx_r * pitch_r)
            rows["pitch"].append(pitch_r)
            rows["roll"].append(roll_r)
            y_point = y_f - (c.h - front.h) * r_f
            rows["Y"].append(y_point + (c.h - rear.h) * roll_r)
            rows["X"].append(None)
        rows["axles"] = []
        for axle in parts.axles:
            b = axle.body
            body = bodies[b]
            z_u, roll_u = self._unit(f"z_u{axle.index}"), self._unit(f"roll_u{axle.index}")
            dx = body.x - axle.x  # axle forward of the CoG
            # Roll centre (pin, body point on the centreline): lateral displacement.
            y_rc = rows["Y"][b] - (axle.h_rc - body.h) * rows["roll"][b]
            d = axle.h_rc - axle.h_u
            springs = []
            for side in SIDES:
                s = side * axle.half_spring_track
                seat_body = rows["Z"][b] + (s - body.e) * rows["roll"][b] - dx * rows["pitch"][b]
                seat_axle = z_u + s * roll_u
                springs.append(seat_axle - seat_body)  # compression
            wheels = [z_u + side * axle.half_track * roll_u for side in SIDES]
            rows["axles"].append(
                {
                    "z": z_u,
                    "roll": roll_u,
                    "Y": y_rc + d * roll_u,  # axle CoG lateral
                    "contact": y_rc + axle.h_rc * roll_u,  # tyre contact lateral
                    "springs": springs,
                    "wheels": wheels,  # wheel-centre vertical (tyre compression = road - it)
                    "arb": rows["roll"][b] - roll_u,
                }
            )
        return rows

    # ----- element stiffnesses -------------------------------------------------------------------
    def spring_pairs(self) -> list[tuple[int, int, int, object]]:
        """(axle a, axle b, side, k_ab): the suspension stiffness between the compressions of
        the springs of axles a, b on one side (a == b: the axle's own spring).

        An axle group with load sharing lambda links its springs on each side:
        K = (1 - lambda) diag(k) + lambda k k^T / sum(k): the mean compression mode keeps the
        springs' total stiffness, the modes that tilt the group keep (1 - lambda) of theirs,
        and with lambda = 1 the spring forces stand in the ratio of the spring rates whatever
        the axles' heights (an ideal equaliser, docs/semitrailer.md, section 3)."""
        axles = self.parts.axles
        grouped: dict[int, tuple[tuple[int, ...], object]] = {}
        for group in self.parts.groups:
            for a in group.axles:
                grouped[a] = (group.axles, group.load_sharing)
        pairs = []
        for side in range(2):
            for a, axle in enumerate(axles):
                if a not in grouped:
                    pairs.append((a, a, side, axle.k))
                    continue
                members, share = grouped[a]
                total = sum(axles[m].k for m in members)
                for b in members:
                    k_ab = share * axle.k * axles[b].k / total
                    if a == b:
                        k_ab = k_ab + (1 - share) * axle.k
                    pairs.append((a, b, side, k_ab))
        return pairs

    def tyre_stiffness(self, i: int):
        """Vertical stiffness of one wheel station (a dual pair counts its tyres) [N/m]."""
        axle = self.parts.axles[i]
        return axle.tyres_per_side * axle.k_t

    def dual_roll_stiffness(self, i: int):
        """Roll stiffness of axle i from the spread of its dual tyres about their centre, both
        sides [N m/rad]: sum k_t o_j^2 over the tyres at offsets o_j from the pair's centre."""
        axle = self.parts.axles[i]
        n = axle.tyres_per_side
        offsets = [(j - (n - 1) / 2) * axle.dual_spacing for j in range(n)]
        return 2 * axle.k_t * sum(o * o for o in offsets)

    def elastic_stiffness(self, rows: dict) -> np.ndarray:
        """sum k J^T J of springs (with load sharing), tyres, dual spread, anti-roll bars and the
        fifth-wheel roll spring, on q."""
        k = self._zeros((self.n_q, self.n_q))
        axle_rows = rows["axles"]
        for a, b, side, k_ab in self.spring_pairs():
            k += k_ab * np.outer(axle_rows[a]["springs"][side], axle_rows[b]["springs"][side])
        for i, ax in enumerate(axle_rows):
            k_t = self.tyre_stiffness(i)
            for wheel in ax["wheels"]:
                k += k_t * np.outer(wheel, wheel)
            k += self.dual_roll_stiffness(i) * np.outer(ax["roll"], ax["roll"])
            k += self.parts.axles[i].k_arb * np.outer(ax["arb"], ax["arb"])
        if self.parts.coupling is not None:
            c = self.parts.coupling
            twist = rows["roll"][c.front] - rows["roll"][c.rear]
            k += c.k_roll * np.outer(twist, twist)
        return k

    def _design_loads(self, rows: dict):
        """(spring load per axle and side, tyre load per wheel, fifth-wheel load) [N] of the
        design configuration: the elastic solution on a level road, CoGs centred, with g."""
        g = self.parts.g
        f = self._zeros(self.n_q)
        for body, z in zip(rows["bodies"], rows["Z"]):
            f += -body.m * g * z
        for axle, ax in zip(self.parts.axles, rows["axles"]):
            f += -axle.m * g * ax["z"]
        idx = list(self.position_index)
        k = self.elastic_stiffness(rows)[np.ix_(idx, idx)]
        q = self._zeros(self.n_q)
        q[idx] = self._solve(k, f[idx])
        compressions = [[float_or(s @ q) for s in ax["springs"]] for ax in rows["axles"]]
        springs = [[0 * g, 0 * g] for _ in self.parts.axles]
        for a, b, side, k_ab in self.spring_pairs():
            springs[a][side] = springs[a][side] + k_ab * compressions[b][side]
        tyres = []
        for i, ax in enumerate(rows["axles"]):
            tyres += [-self.tyre_stiffness(i) * (w @ q) for w in ax["wheels"]]
        coupling_load = None
        if self.parts.coupling is not None:
            rear = self.parts.coupling.rear
            carried = sum(
                springs[i][0] + springs[i][1]
                for i, axle in enumerate(self.parts.axles)
                if axle.body == rear
            )
            coupling_load = rows["bodies"][rear].m * g - carried
        return springs, tyres, coupling_load

    # ----- static loads and the geometric stiffness -------------------------------------------
    def axle_spring_load(self, i: int):
        """Design load of axle i's springs, both sides [N]."""
        return self.spring_loads[i][0] + self.spring_loads[i][1]

    def pitch_axis_height(self, b: int):
        """Height at which body b is held longitudinally: its axles' roll centres, weighted by
        their spring loads (the truck's pitch axis); a towed body hangs on the fifth wheel."""
        c = self.parts.coupling
        if c is not None and b == c.rear:
            return c.h
        axles = [(i, a) for i, a in enumerate(self.parts.axles) if a.body == b]
        total = sum(self.axle_spring_load(i) for i, _ in axles)
        return sum(self.axle_spring_load(i) * a.h_rc for i, a in axles) / total

    def overturning_terms(self) -> tuple[list, list]:
        """(body sums, axle sums) of F_z h over the static vertical forces on each body and on
        each axle, at the heights of the points where they act (supports at their pivots: roll
        centres, the fifth wheel, the wheel centres). The potential of gravity and preloads as
        a rigid part rotates by a small angle a is -(1/2) a^2 * sum F_z h (sum F_z = 0), hence a
        stiffness sum F_z h on that rotation (negative: overturning). Scaled by g cos(psi)/g:
        the normal loads on the crossfall (section 4)."""
        parts, scale = self.parts, self.g_normal / self.parts.g
        bodies = self._design_rows["bodies"]
        body_sums = [-body.m * parts.g * body.h for body in bodies]
        for i, axle in enumerate(parts.axles):
            body_sums[axle.body] = body_sums[axle.body] + self.axle_spring_load(i) * axle.h_rc
        if parts.coupling is not None:
            c, w = parts.coupling, self.coupling_load
            body_sums[c.front] = body_sums[c.front] - w * c.h
            body_sums[c.rear] = body_sums[c.rear] + w * c.h
        axle_sums = [
            -self.axle_spring_load(i) * (axle.h_rc - axle.h_u) for i, axle in enumerate(parts.axles)
        ]
        return [scale * s for s in body_sums], [scale * s for s in axle_sums]

    # ----- the assembled matrices -------------------------------------------------------------
    def matrices(self) -> dict:
        """M, K, C on q; road input matrix Bq (q x 2N); constant forces f0; lateral force rows;
        everything as element sums."""
        parts, rows = self.parts, self.rows
        n = self.n_q
        # Longitudinal rows: body 0 held at its pitch axis; a towed body hangs on the kingpin.
        bodies = rows["bodies"]
        x_rows = [(bodies[0].h - self.pitch_axis_height(0)) * rows["pitch"][0]]
        if self.n_bodies == 2:
            c = parts.coupling
            kingpin = x_rows[0] + (c.h - bodies[0].h) * rows["pitch"][0]
            x_rows.append(kingpin + (bodies[1].h - c.h) * rows["pitch"][1])
        m = self._zeros((n, n))
        for body, z, y, xr, pitch, roll in zip(
            bodies, rows["Z"], rows["Y"], x_rows, rows["pitch"], rows["roll"]
        ):
            m += body.m * (np.outer(z, z) + np.outer(y, y) + np.outer(xr, xr))
            m += body.I_roll * np.outer(roll, roll) + body.I_pitch * np.outer(pitch, pitch)
        for axle, ax in zip(parts.axles, rows["axles"]):
            # An axle moves fore and aft with its body at its roll centre, where it is tied to
            # it: a towed body's axles swing with the tractor's pitch through the kingpin.
            b = axle.body
            x_axle = x_rows[b] + (axle.h_rc - bodies[b].h) * rows["pitch"][b]
            m += axle.m * (np.outer(ax["z"], ax["z"]) + np.outer(ax["Y"], ax["Y"]))
            m += axle.m * np.outer(x_axle, x_axle)
            m += axle.I_roll * np.outer(ax["roll"], ax["roll"])
        k = self.elastic_stiffness(rows)
        body_sums, axle_sums = self.overturning_terms()
        for b in range(self.n_bodies):
            k += body_sums[b] * (
                np.outer(rows["roll"][b], rows["roll"][b])
                + np.outer(rows["pitch"][b], rows["pitch"][b])
            )
        for s, ax in zip(axle_sums, rows["axles"]):
            k += s * np.outer(ax["roll"], ax["roll"])
        damping = self._zeros((n, n))
        for axle, ax in zip(parts.axles, rows["axles"]):
            for spring in ax["springs"]:
                damping += axle.c * np.outer(spring, spring)
        geometry = self.geometry_forces(rows)
        # Constant generalised forces: preloads, gravity (normal and lateral), static lateral
        # tyre reactions.
        f0 = self._zeros(n)
        g_n, g_y = self.g_normal, self.g_lateral
        for body, z, y in zip(bodies, rows["Z"], rows["Y"]):
            f0 += -body.m * g_n * z + body.m * g_y * y
        road = self._zeros((n, 2 * self.n_axles))
        for i, (axle, ax) in enumerate(zip(parts.axles, rows["axles"])):
            f0 += -axle.m * g_n * ax["z"] + axle.m * g_y * ax["Y"]
            for side in range(2):
                f0 += -self.spring_loads[i][side] * ax["springs"][side]
                f0 += self.tyre_loads[2 * i + side] * ax["wheels"][side]
                road[:, 2 * i + side] = self.tyre_stiffness(i) * ax["wheels"][side]
            f0 += self.static_lateral_reaction(i) * ax["contact"]
        return {"M": m, "K": k, "C": damping, "Bq": road, "f0": f0, "Gq": geometry}

    # ----- road geometry along the path ---------------------------------------------------------
    def lateral_shares(self) -> list[list]:
        """s[b][i]: the share of body b's lateral load that axle i reacts [1].

        The lateral loads take the path of the static vertical ones: a body's load goes to its
        axles in proportion to their design spring loads, and a towed body's kingpin share on
        to the towing body's axles the same way. On a road of one geometry this is the rule of
        static_lateral_reaction (each axle reacts its own static load's share), exactly."""
        parts = self.parts
        n_axles = self.n_axles
        own = [[0 * parts.g] * n_axles for _ in parts.bodies]
        totals = [0 * parts.g for _ in parts.bodies]
        for i, axle in enumerate(parts.axles):
            own[axle.body][i] = self.axle_spring_load(i)
            totals[axle.body] = totals[axle.body] + self.axle_spring_load(i)
        shares = [[load / totals[b] for load in own[b]] for b in range(len(parts.bodies))]
        c = parts.coupling
        if c is not None:
            kingpin = self.coupling_load / (self.coupling_load + totals[c.rear])
            shares[c.rear] = [
                (1 - kingpin) * own_share + kingpin * front_share
                for own_share, front_share in zip(shares[c.rear], shares[c.front])
            ]
        return shares

    def lateral_reaction_rows(self) -> np.ndarray:
        """R (axles x 2 stations): the change of each axle's steady lateral reaction [N] per
        unit geometry (crossfall change, curvature) at each station. Every mass's lateral load
        at its own station is reacted at the contacts, so the reactions change with it and the
        combination is not pushed sideways by the path (the driver steers it)."""
        parts, n_axles = self.parts, self.n_axles
        r = self._zeros((n_axles, 2 * self.n_stations))
        for i, axle in enumerate(parts.axles):
            for k in range(2):
                r[i, 2 * i + k] = r[i, 2 * i + k] - axle.m * self.lateral_per_geometry[k]
        for b, (body, shares) in enumerate(zip(parts.bodies, self.lateral_shares())):
            station = n_axles + b
            for i in range(n_axles):
                for k in range(2):
                    column = 2 * station + k
                    r[i, column] = r[i, column] - shares[i] * body.m * self.lateral_per_geometry[k]
        return r

    def geometry_forces(self, rows: dict) -> np.ndarray:
        """Gq (q x 2 stations): generalised forces per unit geometry at each station: the
        lateral and normal specific-force changes on every mass at its station, and the
        lateral reactions (lateral_reaction_rows) at the tyre contacts."""
        parts, n_axles = self.parts, self.n_axles
        g = self._zeros((self.n_q, 2 * self.n_stations))
        masses = [
            (axle.m, ax["Y"], ax["z"], i)
            for i, (axle, ax) in enumerate(zip(parts.axles, rows["axles"]))
        ]
        masses += [
            (body.m, y, z, n_axles + b)
            for b, (body, y, z) in enumerate(zip(rows["bodies"], rows["Y"], rows["Z"]))
        ]
        for mass, lateral, vertical, station in masses:
            for k in range(2):
                g[:, 2 * station + k] += mass * (
                    self.lateral_per_geometry[k] * lateral - self.normal_per_geometry[k] * vertical
                )
        reactions = self.lateral_reaction_rows()
        for i, ax in enumerate(rows["axles"]):
            g += np.outer(ax["contact"], reactions[i])
        return g

    # ----- lateral -----------------------------------------------------------------------------
    def static_lateral_reaction(self, i: int):
        """Steady lateral contact force of axle i reacting crossfall gravity [N, + = left]: in
        proportion to the axle's static load (as its cornering stiffness), so the reactions sum
        to the whole weight's lateral component."""
        axle = self.parts.axles[i]
        return -(self.axle_spring_load(i) / self.parts.g + axle.m) * self.g_lateral

    def cornering_stiffness(self, i: int):
        """C_c times the axle's static tyre load on the crossfall [N/rad]."""
        axle = self.parts.axles[i]
        load = self.axle_spring_load(i) + axle.m * self.parts.g
        return self.parts.C_c * load * self.g_normal / self.parts.g


def float_or(value):
    """A numpy scalar as a float; anything else (a sympy expression) as it is."""
    return float(value) if isinstance(value, (float, np.floating)) else value


class VehicleEquations(PartsForces):
    """dx/dt = A x + B u + c for the stepper (vehicle_fmi.multi_stepper.MultiAxleVehicle).

    x = [positions (q without y), velocities (q'), dynamic lateral tyre forces (one per
    axle)]; u = road heights (axle 1 left, right, ..., axle N left, right)."""

    def __init__(self, parts: Parts, values) -> None:
        super().__init__(parts)
        self.values = dict(values)
        self.speed = parts.speed
        self.axle_offsets_m = tuple(a.x - parts.axles[0].x for a in parts.axles)
        #: Geometry stations behind the first axle: the axles, then the bodies' CoGs (a CoG
        #: ahead of the first axle takes the first axle's geometry: the FMU cannot look ahead).
        self.station_offsets_m = self.axle_offsets_m + tuple(
            max(0.0, b.x - parts.axles[0].x) for b in parts.bodies
        )
        self.wheel_names = tuple(f"Fz_{a.index}{side}" for a in parts.axles for side in ("l", "r"))
        mats = self.matrices()
        self.mass_matrix, self.stiffness, self.damping = mats["M"], mats["K"], mats["C"]
        n_q, n_a = self.n_q, self.n_axles
        idx = list(self.position_index)
        n_p = len(idx)
        n = n_p + n_q + n_a
        self.n_states = n
        m_inv = np.linalg.inv(mats["M"])
        a = np.zeros((n, n))
        a[:n_p, n_p : n_p + n_q] = np.eye(n_q)[idx]
        a[n_p : n_p + n_q, :n_p] = -m_inv @ mats["K"][:, idx]
        a[n_p : n_p + n_q, n_p : n_p + n_q] = -m_inv @ mats["C"]
        contacts = np.array([ax["contact"] for ax in self.rows["axles"]], dtype=float)
        a[n_p : n_p + n_q, n_p + n_q :] = m_inv @ contacts.T
        for i, axle in enumerate(parts.axles):
            row = n_p + n_q + i
            # (L/V) dF/dt + F = -C_alpha v_contact / V
            a[row, n_p : n_p + n_q] = -self.cornering_stiffness(i) * contacts[i] / axle.relax
            a[row, row] = -self.speed / axle.relax
        b = np.zeros((n, 2 * n_a))
        b[n_p : n_p + n_q] = m_inv @ mats["Bq"]
        self.B_geo = np.zeros((n, 2 * self.n_stations))
        self.B_geo[n_p : n_p + n_q] = m_inv @ np.asarray(mats["Gq"], dtype=float)
        c = np.zeros(n)
        c[n_p : n_p + n_q] = m_inv @ mats["f0"]
        self.A, self.B, self.c = a, b, c
        wheels = np.array([w for ax in self.rows["axles"] for w in ax["wheels"]], dtype=float)
        k_t = np.array([self.tyre_stiffness(i) for i in range(n_a) for _ in range(2)])
        self.tyre_force_input = np.zeros((n, 2 * n_a))
        self.tyre_force_input[n_p : n_p + n_q] = m_inv @ wheels.T
        self.Cz = np.zeros((2 * n_a, n))
        self.Cz[:, :n_p] = -(k_t[:, None] * wheels)[:, idx]
        self.Dz = np.diag(k_t)
        self.fz0 = np.array(self.tyre_loads, dtype=float)
        self._diagnostics(idx, n_p, n_q)

    def _diagnostics(self, idx, n_p, n_q) -> None:
        """Roll and pitch of each body, lateral tyre force of each axle, fifth-wheel moment."""
        rows, parts = self.rows, self.parts
        names, c_rows, y0 = [], [], []
        n = self.n_states
        for b, body in enumerate(parts.bodies):
            for what in ("roll", "pitch"):
                r = np.zeros(n)
                r[:n_p] = np.asarray(rows[what][b], dtype=float)[idx]
                sense = "ISO 8855, + = right side down" if what == "roll" else "+ = nose down"
                names.append((f"{what}_{body.name}", "rad", f"{body.name} {what} angle ({sense})"))
                c_rows.append(r)
                y0.append(0.0)
        self.bounded_outputs = {}
        for i, axle in enumerate(parts.axles):
            r = np.zeros(n)
            r[n_p + n_q + i] = 1.0
            name = f"Fy_{axle.index}"
            names.append(
                (
                    name,
                    "N",
                    f"axle {axle.index} lateral tyre force (+ = left), crossfall reaction included",
                )
            )
            self.bounded_outputs[name] = 2 * self.n_axles + len(c_rows)
            c_rows.append(r)
            y0.append(float(self.static_lateral_reaction(i)))
        if parts.coupling is not None:
            c = parts.coupling
            twist = np.asarray(rows["roll"][c.front] - rows["roll"][c.rear], dtype=float)
            r = np.zeros(n)
            r[:n_p] = c.k_roll * twist[idx]
            names.append(("M_coupling", "N.m", "fifth-wheel roll moment on the towed body"))
            c_rows.append(r)
            y0.append(0.0)
        for j, wheel in enumerate(self.wheel_names):
            self.bounded_outputs[wheel] = j
        self.diagnostic_specs = tuple(names)
        self.Cy = np.array(c_rows)
        self.Dy = np.zeros((len(c_rows), 2 * self.n_axles))
        self.y0 = np.array(y0)
        self.Dz_geo = np.zeros((2 * self.n_axles, 2 * self.n_stations))
        self.Dy_geo = np.zeros((len(c_rows), 2 * self.n_stations))
        first_fy = 2 * len(parts.bodies)  # the Fy rows follow each body's roll and pitch
        self.Dy_geo[first_fy : first_fy + self.n_axles] = np.asarray(
            self.lateral_reaction_rows(), dtype=float
        )

    def static_state(self, road: np.ndarray, geometry: np.ndarray | None = None) -> np.ndarray:
        """The state at rest on constant road heights under every wheel (and a steady road
        geometry at every station, if given)."""
        forcing = self.B @ road + self.c
        if geometry is not None:
            forcing = forcing + self.B_geo @ geometry
        return np.linalg.solve(self.A, -forcing)

    def static_wheel_loads(self, road: np.ndarray | None = None) -> np.ndarray:
        """Wheel-station loads at rest [N] (Fz_1l, Fz_1r, ...), on a level road by default."""
        road = np.zeros(2 * self.n_axles) if road is None else road
        return self.Cz @ self.static_state(road) + self.Dz @ road + self.fz0
