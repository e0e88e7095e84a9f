"""Equations of motion of the 9-DoF pitch-roll 4x2 truck (derivation: docs/model.md).

Everything is written in road-aligned axes (x forward, y left, z normal to the road plane) with
ISO 8855 signs: roll positive = right side down, pitch positive = nose down. Positions are
deviations from the design configuration: level body on a flat road without crossfall, where the
springs and tyres carry the lever-rule static loads. Crossfall and eccentricity then act as
disturbances whose static response is solved for, not assumed.

The model is linear in its states except for tyre lift-off (a tyre cannot pull), which the
integrator adds through `TruckEquations.tyre_force_input`.

`TruckForces` evaluates the force elements; it runs on floats (with `math`) or on sympy symbols
(with sympy's functions), which is how the native FMU's C code is generated from this very file
(fmu_src/native/generate.py). `TruckEquations` extracts the numeric matrices from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from vehicle_fmi.parameters import ParameterError
from vehicle_fmi.stepper import growing_mode_problem

# State vector layout. Positions are followed by the generalised velocities (the lateral
# position of the truck is not a state: no force depends on it) and the two lateral tyre-force
# relaxation states.
POSITIONS = ("z_s", "pitch", "roll", "z_uf", "roll_uf", "z_ur", "roll_ur")
VELOCITIES = ("vz_s", "vpitch", "vroll", "vy", "vz_uf", "vroll_uf", "vz_ur", "vroll_ur")
RELAXATION = ("Fyd_f", "Fyd_r")
STATES = POSITIONS + VELOCITIES + RELAXATION
N_STATES = len(STATES)
N_POS, N_VEL = len(POSITIONS), len(VELOCITIES)

# Road inputs: heights under the four wheels [m], front left/right then rear left/right.
ROAD_INPUTS = ("road_fl", "road_fr", "road_rl", "road_rr")
# Road geometry at each axle's station, as deviations from the operating point (the crossfall
# the equations were built for, on a straight road): crossfall [1] and path curvature [1/m].
GEOMETRY_INPUTS = ("crossfall_f", "curvature_f", "crossfall_r", "curvature_r")
TYRES = ("fl", "fr", "rl", "rr")
# Diagnostic outputs after the four tyre forces, in this order.
DIAGNOSTICS = ("roll_s", "pitch_s", "roll_uf", "roll_ur", "Fy_f", "Fy_r", "M_arb_f", "M_arb_r")

LEFT, RIGHT = +1.0, -1.0


@dataclass(frozen=True)
class Axle:
    """Geometry and force elements of one axle, in the units of docs/model.md."""

    x: float  # longitudinal position relative to the sprung CoG, + forward [m]
    share: float  # lever-rule share of the sprung weight carried [1]
    m_u: float  # axle mass [kg]
    I_u: float  # axle roll inertia about its CoG [kg m2]
    half_track: float  # T [m]
    half_spring_track: float  # S [m]
    k: float  # spring stiffness per side [N/m]
    c: float  # damper per side [N s/m]
    k_t: float  # tyre stiffness per tyre [N/m]
    k_arb: float  # anti-roll bar [N m/rad]
    h_rc: float  # roll-centre height [m]
    h_u: float  # axle CoG height [m]
    relax: float  # lateral relaxation length [m]


class TruckForces:
    """The force elements, the mass matrix and the outputs, evaluated one by one as derived.

    `functions` supplies atan, cos and sin: the math module for numbers, sympy for symbols (then
    arrays hold objects).
    """

    def __init__(self, values: Mapping[str, float], functions=math) -> None:
        v = dict(values)
        self.values = v
        self._dtype = float if functions is math else object
        self.speed = v["speed"]
        g = v["g"]
        psi = functions.atan(v["crossfall"])
        self.g_normal = g * functions.cos(psi)  # gravity along -z [m/s2]
        self.g_lateral = g * functions.sin(psi)  # gravity along +y (toward the low, left side)
        # Specific forces per unit road geometry at a station, linearised about psi
        # (docs/model.md, section 11): d(g sin psi)/dc = g cos^3 psi, d(g cos psi)/dc =
        # -g sin psi cos^2 psi for a crossfall change dc; a path curvature kappa adds the
        # d'Alembert force of the centripetal acceleration V^2 kappa (horizontal, toward the
        # centre): -V^2 kappa cos psi along y and -V^2 kappa sin psi along z.
        cos_psi, sin_psi = functions.cos(psi), functions.sin(psi)
        self.lateral_per_crossfall = g * cos_psi**3
        self.normal_per_crossfall = -g * sin_psi * cos_psi**2
        self.lateral_per_curvature = -(self.speed**2) * cos_psi
        self.normal_per_curvature = self.speed**2 * sin_psi
        self.m_s = v["m_s"]
        self.e = v["eccentricity"]
        self.h_s = v["h_s"]
        wheelbase = v["a"] + v["b"]
        self.wheelbase = wheelbase
        self.axles = (
            self._axle(v, "f", x=v["a"], share=v["b"] / wheelbase),
            self._axle(v, "r", x=-v["b"], share=v["a"] / wheelbase),
        )
        f, r = self.axles
        self.h_pitch_axis = f.share * f.h_rc + r.share * r.h_rc  # pitch axis height [m]
        self.I_sr, self.I_sp = v["I_sr"], v["I_sp"]
        self.mass_matrix = self._mass_matrix()

    def _zeros(self, shape) -> np.ndarray:
        return np.zeros(shape, dtype=self._dtype)

    @staticmethod
    def _axle(v: Mapping[str, float], side: str, x: float, share: float) -> Axle:
        return Axle(
            x=x,
            share=share,
            m_u=v[f"m_u{side}"],
            I_u=v[f"I_u{side}"],
            half_track=v[f"track_{side}"] / 2.0,
            half_spring_track=v[f"spring_track_{side}"] / 2.0,
            k=v[f"k_{side}"],
            c=v[f"c_{side}"],
            k_t=v[f"k_t_{side}"],
            k_arb=v[f"k_arb_{side}"],
            h_rc=v[f"h_rc_{side}"],
            h_u=v[f"h_u_{side}"],
            relax=v[f"relax_{side}"],
        )

    # ----- static loads of the design configuration -------------------------------------------
    def design_spring_load(self, axle: Axle) -> float:
        """Sprung weight carried by the axle's two springs in the design configuration [N]."""
        return self.m_s * self.values["g"] * axle.share

    def design_tyre_load(self, axle: Axle) -> float:
        """Weight carried by the axle's two tyres in the design configuration [N]."""
        return self.design_spring_load(axle) + axle.m_u * self.values["g"]

    def static_lateral_reaction(self, axle: Axle) -> float:
        """Steady lateral contact force reacting crossfall gravity on this axle [N, + = left].

        The body's lateral weight component reaches the axles through the roll centres by the
        lever rule; the axle adds its own. The tyres push uphill (to the right), hence the sign.
        """
        return -(self.m_s * axle.share + axle.m_u) * self.g_lateral

    # ----- road geometry along the path ---------------------------------------------------------
    def station_lateral_change(self, w: np.ndarray, i: int):
        """Change of the lateral specific force at axle i's station [m/s2, + = left]."""
        return self.lateral_per_crossfall * w[2 * i] + self.lateral_per_curvature * w[2 * i + 1]

    def station_normal_change(self, w: np.ndarray, i: int):
        """Change of the normal specific force (gravity-like, along -z) at axle i [m/s2]."""
        return self.normal_per_crossfall * w[2 * i] + self.normal_per_curvature * w[2 * i + 1]

    def body_change(self, w: np.ndarray, change) -> float:
        """A station quantity at the sprung CoG: linear between the axle stations, which are
        the lever-rule shares (the CoG is a from the front axle, b from the rear)."""
        return sum(axle.share * change(w, i) for i, axle in enumerate(self.axles))

    def lateral_reaction_change(self, w: np.ndarray, i: int) -> float:
        """Change of axle i's steady lateral reaction with the road geometry [N]: its lever-rule
        share of the body's lateral force (at the CoG) and its own mass's (at its station)."""
        axle = self.axles[i]
        body = self.body_change(w, self.station_lateral_change)
        return -(self.m_s * axle.share * body + axle.m_u * self.station_lateral_change(w, i))

    def cornering_stiffness(self, axle: Axle) -> float:
        """Axle cornering stiffness C_c * F_z at the static axle load [N/rad]."""
        return self.values["C_c"] * self.design_tyre_load(axle) * self.g_normal / self.values["g"]

    # ----- kinematics and force elements ------------------------------------------------------
    def _axle_states(self, x: np.ndarray, i: int) -> tuple[float, float, float, float]:
        """(heave, roll, heave rate, roll rate) of axle i."""
        return x[3 + 2 * i], x[4 + 2 * i], x[11 + 2 * i], x[12 + 2 * i]

    def spring_damper_forces(self, x: np.ndarray, i: int) -> tuple[float, float]:
        """Suspension forces (left, right) of axle i, pushing the body up [N]."""
        axle = self.axles[i]
        z_s, pitch, roll = x[0], x[1], x[2]
        vz_s, vpitch, vroll = x[7], x[8], x[9]
        z_u, roll_u, vz_u, vroll_u = self._axle_states(x, i)
        preload = self.design_spring_load(axle) / 2.0
        forces = []
        for side in (LEFT, RIGHT):
            s = side * axle.half_spring_track
            # Compression = axle seat displacement minus body point displacement (CoG-relative).
            compression = z_u + s * roll_u - (z_s + (s - self.e) * roll - axle.x * pitch)
            rate = vz_u + s * vroll_u - (vz_s + (s - self.e) * vroll - axle.x * vpitch)
            forces.append(preload + axle.k * compression + axle.c * rate)
        return forces[0], forces[1]

    def tyre_forces_linear(self, x: np.ndarray, u: np.ndarray, i: int) -> tuple[float, float]:
        """Tyre vertical forces (left, right) of axle i if the tyres could pull [N]."""
        axle = self.axles[i]
        z_u, roll_u, _, _ = self._axle_states(x, i)
        preload = self.design_tyre_load(axle) / 2.0
        return tuple(
            preload + axle.k_t * (u[2 * i + j] - z_u - side * axle.half_track * roll_u)
            for j, side in enumerate((LEFT, RIGHT))
        )

    def anti_roll_moment(self, x: np.ndarray, i: int) -> float:
        """Anti-roll bar moment acting on the axle, + = positive roll [N m]."""
        return self.axles[i].k_arb * (x[2] - self._axle_states(x, i)[1])

    def lateral_tyre_force(self, x: np.ndarray, i: int, w: np.ndarray | None = None) -> float:
        """Total lateral tyre force of axle i: steady reaction (crossfall, curvature) + dynamic
        state [N]. The steady part follows the road at once: the driver steers the path."""
        force = self.static_lateral_reaction(self.axles[i]) + x[15 + i]
        if w is not None:
            force += self.lateral_reaction_change(w, i)
        return force

    # ----- equations of motion ----------------------------------------------------------------
    def _mass_matrix(self) -> np.ndarray:
        """Mass matrix after eliminating the roll-centre joint forces (docs/model.md, sec. 4)."""
        m = self._zeros((N_VEL, N_VEL))
        m[0, 0] = self.m_s
        m[1, 1] = self.I_sp + self.m_s * (self.h_s - self.h_pitch_axis) ** 2
        m[2, 2] = self.I_sr
        m[3, 3] = self.m_s
        for i, axle in enumerate(self.axles):
            hp, d = self.h_s - axle.h_rc, axle.h_rc - axle.h_u
            r = 5 + 2 * i  # axle roll row
            # Lateral acceleration of the axle CoG: a_y + hp * roll'' + d * roll_u''.
            lever = self._zeros(N_VEL)
            lever[3], lever[2], lever[r] = 1.0, hp, d
            m[3] += axle.m_u * lever
            m[2] += axle.m_u * hp * lever
            m[r] += axle.m_u * d * lever
            m[r, r] += axle.I_u
            m[4 + 2 * i, 4 + 2 * i] = axle.m_u
        return m

    def generalised_forces(
        self,
        x: np.ndarray,
        u: np.ndarray,
        tyre_force_extra: np.ndarray | None = None,
        w: np.ndarray | None = None,
    ) -> np.ndarray:
        """Right-hand side f of M a = f, acceleration order as VELOCITIES [N, N m].

        w: road geometry at the axles (GEOMETRY_INPUTS), None on a straight road of the
        operating crossfall (the arithmetic then is the original model's, bit for bit)."""
        f = self._zeros(N_VEL)
        roll, pitch = x[2], x[1]
        g_n, g_y = self.g_normal, self.g_lateral
        f[0] = -self.m_s * g_n
        f[1] = self.m_s * g_n * (self.h_s - self.h_pitch_axis) * pitch
        f[3] = self.m_s * g_y
        if w is not None:
            f[0] -= self.m_s * self.body_change(w, self.station_normal_change)
            f[3] += self.m_s * self.body_change(w, self.station_lateral_change)
        for i, axle in enumerate(self.axles):
            s_left, s_right = self.spring_damper_forces(x, i)
            t_left, t_right = self.tyre_forces_linear(x, u, i)
            if tyre_force_extra is not None:
                t_left += tyre_force_extra[2 * i]
                t_right += tyre_force_extra[2 * i + 1]
            roll_u = self._axle_states(x, i)[1]
            m_arb = self.anti_roll_moment(x, i)
            f_y = self.lateral_tyre_force(x, i, w)
            a_y = axle.m_u * g_y  # the axle's own lateral load [N]
            if w is not None:
                a_y += axle.m_u * self.station_lateral_change(w, i)
            hp, d = self.h_s - axle.h_rc, axle.h_rc - axle.h_u
            springs, spring_diff = s_left + s_right, s_left - s_right
            w_s = self.design_spring_load(axle)
            f[0] += springs
            f[1] -= axle.x * springs
            # Body roll about its CoG: spring couple, eccentric offset of the spring lines, the
            # lateral shift of those lines as the body rolls about the roll centre (gravity's
            # overturning moment), the joint force at the roll centre, and the anti-roll bar.
            f[2] += (
                axle.half_spring_track * spring_diff
                - self.e * springs
                + hp * w_s * roll
                + hp * (f_y + a_y)
                - m_arb
            )
            f[3] += f_y + a_y
            f[4 + 2 * i] = t_left + t_right - springs - axle.m_u * g_n
            if w is not None:
                f[4 + 2 * i] -= axle.m_u * self.station_normal_change(w, i)
            f[5 + 2 * i] = (
                axle.half_track * (t_left - t_right)
                - axle.half_spring_track * spring_diff
                + d * w_s * roll_u
                + axle.h_rc * f_y
                + d * axle.m_u * g_y
                + m_arb
            )
            if w is not None:
                f[5 + 2 * i] += d * axle.m_u * self.station_lateral_change(w, i)
        return f

    def position_rates(self, x: np.ndarray) -> np.ndarray:
        """d/dt of the positions: the generalised velocities (vy has no position state)."""
        return x[[7, 8, 9, 11, 12, 13, 14]]

    def relaxation_rates(self, x: np.ndarray) -> np.ndarray:
        """d/dt of the dynamic lateral tyre forces of both axles [N/s]."""
        rates = self._zeros(len(RELAXATION))
        for i, axle in enumerate(self.axles):
            hp = self.h_s - axle.h_rc
            contact_lateral_velocity = x[10] + hp * x[9] + axle.h_rc * x[12 + 2 * i]
            # First-order relaxation (Eqs. 27-30): (L/V) dF/dt + F = -C_alpha * v_y / V.
            rates[i] = (
                -self.cornering_stiffness(axle) * contact_lateral_velocity - self.speed * x[15 + i]
            ) / axle.relax
        return rates

    # ----- outputs -----------------------------------------------------------------------------
    def tyre_forces(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Unclipped vertical tyre forces fl, fr, rl, rr [N]."""
        forces = [*self.tyre_forces_linear(x, u, 0), *self.tyre_forces_linear(x, u, 1)]
        return np.array(forces, dtype=self._dtype)

    def diagnostics(self, x: np.ndarray, u: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
        """The DIAGNOSTICS outputs [rad, N, N m]."""
        return np.array(
            [
                x[2],
                x[1],
                x[4],
                x[6],
                self.lateral_tyre_force(x, 0, w),
                self.lateral_tyre_force(x, 1, w),
                self.anti_roll_moment(x, 0),
                self.anti_roll_moment(x, 1),
            ],
            dtype=self._dtype,
        )

    # ----- static equilibrium and stability ---------------------------------------------------
    def roll_stability_margin(self) -> tuple[float, float]:
        """(roll stiffness, overturning stiffness) about the roll axis [N m/rad].

        Roll stiffness: suspension and anti-roll bar of both axles, each in series with its
        tyres. Overturning stiffness: gravity acting on the sprung CoG above the roll axis.
        """
        stiffness = 0.0
        overturning = 0.0
        for axle in self.axles:
            suspension = 2.0 * axle.k * axle.half_spring_track**2 + axle.k_arb
            tyres = 2.0 * axle.k_t * axle.half_track**2
            stiffness += suspension * tyres / (suspension + tyres)
            overturning += self.design_spring_load(axle) * (self.h_s - axle.h_rc)
        return stiffness, overturning * self.g_normal / self.values["g"]


class TruckEquations(TruckForces):
    """Affine equations of motion dx/dt = A x + B u + c, with tyre contact forces exposed.

    The matrices are read off the element-wise evaluation of TruckForces (one evaluation path
    for the physics), column by column.
    """

    def __init__(self, values: Mapping[str, float]) -> None:
        super().__init__(values)
        self._mass_inverse = np.linalg.inv(self.mass_matrix)
        self.A, self.B, self.c = self._affine_system()
        self.tyre_force_input = self._tyre_force_input()
        self.Cz, self.Dz, self.fz0 = self._affine_outputs(self.tyre_forces)
        self.Cy, self.Dy, self.y0 = self._affine_outputs(self.diagnostics)
        self.B_geo, self.Dz_geo, self.Dy_geo = self._geometry_inputs()

    def derivatives(
        self,
        x: np.ndarray,
        u: np.ndarray,
        tyre_force_extra: np.ndarray | None = None,
        w: np.ndarray | None = None,
    ) -> np.ndarray:
        """dx/dt, evaluated element by element (slow; the integrator uses the matrices)."""
        dx = np.empty(N_STATES)
        dx[:N_POS] = self.position_rates(x)
        dx[N_POS : N_POS + N_VEL] = self._mass_inverse @ self.generalised_forces(
            x, u, tyre_force_extra, w
        )
        dx[N_POS + N_VEL :] = self.relaxation_rates(x)
        return dx

    # ----- matrix extraction -------------------------------------------------------------------
    def _affine_system(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A, B, c of dx/dt = A x + B u + c, read off the element-wise evaluation (affine)."""
        x0, u0 = np.zeros(N_STATES), np.zeros(len(ROAD_INPUTS))
        c = self.derivatives(x0, u0)
        a = np.column_stack([self.derivatives(e, u0) - c for e in np.eye(N_STATES)])
        b = np.column_stack([self.derivatives(x0, e) - c for e in np.eye(len(ROAD_INPUTS))])
        return a, b, c

    def _tyre_force_input(self) -> np.ndarray:
        """E such that an extra tyre force vector dF adds E @ dF to dx/dt."""
        x0, u0 = np.zeros(N_STATES), np.zeros(len(ROAD_INPUTS))
        base = self.derivatives(x0, u0)
        return np.column_stack([self.derivatives(x0, u0, e) - base for e in np.eye(len(TYRES))])

    def _affine_outputs(self, output) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x0, u0 = np.zeros(N_STATES), np.zeros(len(ROAD_INPUTS))
        y0 = output(x0, u0)
        cy = np.column_stack([output(e, u0) - y0 for e in np.eye(N_STATES)])
        dy = np.column_stack([output(x0, e) - y0 for e in np.eye(len(ROAD_INPUTS))])
        return cy, dy, y0

    def _geometry_inputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """B_geo, Dz_geo, Dy_geo: what the road geometry at the axles (GEOMETRY_INPUTS) adds to
        dx/dt, to the tyre forces and to the diagnostics, per unit."""
        x0, u0 = np.zeros(N_STATES), np.zeros(len(ROAD_INPUTS))
        units = np.eye(len(GEOMETRY_INPUTS))
        b = np.column_stack([self.derivatives(x0, u0, None, e) - self.c for e in units])
        dz = np.zeros((len(TYRES), len(GEOMETRY_INPUTS)))  # the tyres see heights only
        y0 = self.diagnostics(x0, u0)
        dy = np.column_stack([self.diagnostics(x0, u0, e) - y0 for e in units])
        return b, dz, dy

    def static_state(self, road: np.ndarray, geometry: np.ndarray | None = None) -> np.ndarray:
        """The state at rest on constant road heights under the four wheels (and a steady road
        geometry at the axles, GEOMETRY_INPUTS, if given)."""
        forcing = self.B @ road + self.c
        if geometry is not None:
            forcing = forcing + self.B_geo @ geometry
        return np.linalg.solve(self.A, -forcing)

    def check_roll_stability(self) -> None:
        """Refuse a set-up that gravity would roll over, then one with any other growing mode
        (ParameterError naming the test that failed and the remedies)."""
        roll_stiffness, overturning = self.roll_stability_margin()
        if overturning >= roll_stiffness:
            raise ParameterError(
                "roll-unstable set-up: gravity's overturning stiffness m_s*g*(h_s - h_rc) ="
                f" {overturning:.4g} N m/rad exceeds the roll stiffness {roll_stiffness:.4g}"
                " N m/rad of springs (k_f, k_r, spring_track_f/r), anti-roll bars (k_arb_f/r)"
                " and tyres (k_t_f/r, track_f/r); lower h_s or stiffen the suspension"
            )
        if problem := growing_mode_problem(self.A):
            raise ParameterError(problem)
