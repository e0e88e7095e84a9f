"""Time stepping of a linear vehicle model: exact while the tyres press, sub-stepped near lift-off.

Every vehicle of the project is linear in its states while all four tyres press on the road
(`LinearVehicle` says what a model provides), and FMI holds
the road inputs constant over a communication step (the rear input is that staircase delayed
by the wheelbase). The step is then integrated exactly with the matrix exponential: the result
does not depend on the communication step at all. When a tyre force comes within
`LIFTOFF_MARGIN` of zero anywhere near the step, the step is redone with fixed RK4 sub-steps of
at most `LIFTOFF_SUBSTEP_S`, where a tyre that would pull carries 0 N instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Protocol

import numpy as np
from scipy.linalg import expm

from .parameters import ParameterError
from .road_delay import DelayLine
from .road_geometry import GeometryDrive

#: Fraction of the smallest static tyre load below which a step is re-integrated with lift-off.
LIFTOFF_MARGIN = 0.05
#: RK4 sub-step used near lift-off [s]; the fastest mode (axle roll hop, ~10 Hz) needs far less.
LIFTOFF_SUBSTEP_S = 1.0e-4
#: Outputs after the state: the four tyre forces and the contract's eight diagnostics.
N_OUTPUTS = 12
#: Largest road height accepted [m]: beyond 10 km a value is no height above any datum on Earth.
MAX_ROAD_HEIGHT_M = 1.0e4
#: Largest tyre force a step may return [N]. No tyre carries more than about 1e6 N (a mining
#: truck's); the stiffest tyre a set-up may have (1e8 N/m) pressed by the largest road step
#: admitted (2 x 10 km) gives 2e12 N, 4e12 N with a full dynamic overshoot. Beyond this bound a
#: result is a diverging step, not a load.
MAX_TYRE_FORCE_N = 1.0e13
#: The tyre forces among the outputs, bounded by MAX_TYRE_FORCE_N: vertical, then lateral.
TYRE_FORCE_SLOTS = {"Fz_fl": 0, "Fz_fr": 1, "Fz_rl": 2, "Fz_rr": 3, "Fy_f": 8, "Fy_r": 9}
#: Longest communication step taken [s]: near lift-off a step is 1e5 RK4 sub-steps per 10 s,
#: and a master that wants longer ones can take several (docs/fmi.md).
MAX_STEP_S = 10.0


class StepError(ArithmeticError):
    """A step not taken (too long, or its result not finite or beyond any tyre's force); the
    state is left as it was before the step."""


class LinearVehicle(Protocol):
    """What a vehicle model hands the stepper: dx/dt = A x + B u + c with the road heights
    u = (front left, front right, rear left, rear right) [m], and its outputs.

    Tyre forces Fz = Cz x + Dz u + fz0 (compression positive, as if a tyre could pull);
    diagnostics y = Cy x + Dy u + y0 in the contract's order (zero rows for what a model has no
    physics for). A tyre force dF added to the linear one changes dx/dt by tyre_force_input dF.
    The road geometry at the axles w = (crossfall change, curvature [1/m]) of the front, then
    of the rear axle adds B_geo w to dx/dt, Dz_geo w to the tyre forces and Dy_geo w to the
    diagnostics.
    """

    values: Mapping[str, float]
    speed: float  # [m/s]
    wheelbase: float  # [m]
    A: np.ndarray
    B: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    fz0: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray
    y0: np.ndarray
    tyre_force_input: np.ndarray
    B_geo: np.ndarray
    Dz_geo: np.ndarray
    Dy_geo: np.ndarray

    def static_state(self, road: np.ndarray, geometry: np.ndarray | None = None) -> np.ndarray:
        """The state at rest on constant road heights under the four wheels (and a steady
        geometry w at the axles)."""


class ExactStepper:
    """A linear vehicle driven by front road heights; outputs are tyre forces and diagnostics."""

    def __init__(self, eq: LinearVehicle) -> None:
        self.eq = eq
        n = eq.A.shape[0]
        if problem := growing_mode_problem(eq.A):
            raise ParameterError(problem)
        self.n_states = n
        # Fast-step buffer: [deviation state, u_front(2), u_rear_a(2), u_rear_b(2), 1, outputs].
        self._operand = n + 7
        self._length = self._operand + N_OUTPUTS
        self.delay_s = eq.wheelbase / eq.speed
        # Deviation coordinates about the rest state on a level road: d' = A d + B u.
        self._x_rest = eq.static_state(np.zeros(4))
        self._fz_rest = eq.Cz @ self._x_rest + eq.fz0
        _check_stands(self._fz_rest, eq.values, "the set-up")
        self._y_rest = eq.Cy @ self._x_rest + eq.y0
        self._margin_n = LIFTOFF_MARGIN * float(np.min(self._fz_rest))
        self._fast_cache: dict[tuple[float, float], np.ndarray] = {}
        self._gamma_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        # Output map: [Fz(4), diagnostics(8)] = H d + D u + rest values.
        self._H = np.vstack([eq.Cz, eq.Cy])
        self._D = np.vstack([eq.Dz, eq.Dy])
        self._out_rest = np.concatenate([self._fz_rest, self._y_rest])
        self._geometry = GeometryDrive(
            eq.A, eq.B_geo, self._H, np.vstack([eq.Dz_geo, eq.Dy_geo]), (self.delay_s,)
        )
        self.liftoff_time_s = 0.0

    # ----- initial state ------------------------------------------------------------------------
    def start(
        self, left: float, right: float, crossfall_change: float = 0.0, curvature: float = 0.0
    ) -> None:
        """Put the truck at rest on the initial road heights and geometry (all four wheels see
        them). crossfall_change is the road's crossfall beyond the one the equations were built
        for [1], curvature the path's [1/m, + = left]."""
        road = np.array([left, right, left, right])
        geometry = self._geometry.start(crossfall_change, curvature)
        # Two buffers [deviation state, u_front, u_rear_a, u_rear_b, 1, outputs]: the fast step
        # multiplies the first OPERAND entries of one into the other, then swaps them, so a
        # rejected step leaves the state untouched without a copy.
        # (buffer, its operand, its input slots, its outputs): views made once, not per step
        self._current, self._spare = self._views(), self._views()
        n = self.n_states
        self._z[:n] = self.eq.static_state(road, geometry) - self._x_rest
        self._z[self._operand - 1] = 1.0
        self._delay = DelayLine(self.delay_s, (left, right))
        self._last_step, self._last_split = math.nan, math.nan
        self.liftoff_time_s = 0.0
        unclipped = self._H @ self._z[:n] + self._D @ road + self._out_rest
        if geometry is not None:
            unclipped += self._geometry.d @ geometry
        _check_stands(
            unclipped[:4], self.eq.values, initial_road_words(left, right, curvature, self.eq.speed)
        )
        self._set_outputs(self._outputs(self._z[:n], road, geometry))

    def _views(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A new fast-step buffer and its views: operand, input slots, outputs."""
        buffer, n = np.zeros(self._length), self.n_states
        return buffer, buffer[: self._operand], buffer[n : n + 6], buffer[self._operand :]

    @property
    def _z(self) -> np.ndarray:
        """The current buffer: [deviation state, inputs, 1, outputs]."""
        return self._current[0]

    def _set_outputs(self, outputs: np.ndarray) -> None:
        """Publish [Fz(4), diagnostics(8), lift-off time] as the list the FMU hands out."""
        self.outputs = [*outputs.tolist(), self.liftoff_time_s]
        self._min_force = min(self.outputs[:4])

    def _outputs(
        self, d: np.ndarray, road: np.ndarray, geometry: np.ndarray | None = None
    ) -> np.ndarray:
        out = self._H @ d + self._D @ road + self._out_rest
        if geometry is not None:
            out += self._geometry.d @ geometry
        np.maximum(out[:4], 0.0, out=out[:4])
        return out

    # ----- exact discretisation -------------------------------------------------------------
    def _gammas(self, duration_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) for a constant input held for duration_s: exp(A t), int exp(A s) ds B."""
        key = round(duration_s, 10)
        cached = self._gamma_cache.get(key)
        if cached is None:
            n, m = self.n_states, self.eq.B.shape[1]
            augmented = np.zeros((n + m, n + m))
            augmented[:n, :n] = self.eq.A * duration_s
            augmented[:n, n:] = self.eq.B * duration_s
            e = expm(augmented)
            cached = (e[:n, :n], e[:n, n:])
            if len(self._gamma_cache) > 256:
                self._gamma_cache.clear()
            self._gamma_cache[key] = cached
        return cached

    def _fast_matrix(self, step_s: float, split_s: float) -> np.ndarray:
        """One matrix for the usual step:
        [d_new, 0 (6), 1, outputs] = G @ [d, u_f, u_rear_a, u_rear_b, 1].

        The rear input is u_rear_a on [0, split_s) and u_rear_b on [split_s, step_s]; the 1
        carries the outputs' rest values and is passed on to the next step's operand.
        """
        key = (round(step_s, 10), round(split_s, 10))  # 0.1 ns: the same matrix is found again
        g = self._fast_cache.get(key)
        if g is None:
            phi, gamma = self._gammas(key[0])
            _, gamma_tail = self._gammas(key[0] - key[1])
            front, rear = gamma[:, :2], gamma[:, 2:]
            rear_tail = gamma_tail[:, 2:]
            n = self.n_states
            state = np.hstack([phi, front, rear - rear_tail, rear_tail, np.zeros((n, 1))])
            feed = np.zeros((self._H.shape[0], state.shape[1]))
            feed[:, n : n + 2] = self._D[:, :2]
            feed[:, n + 4 : n + 6] = self._D[:, 2:]
            feed[:, -1] = self._out_rest
            carry = np.zeros((7, state.shape[1]))
            carry[6, -1] = 1.0
            g = np.ascontiguousarray(np.vstack([state, carry, self._H @ state + feed]))
            if len(self._fast_cache) > 64:
                self._fast_cache.clear()
            self._fast_cache[key] = g
        return g

    # ----- stepping -------------------------------------------------------------------------------
    def step(
        self,
        time_s: float,
        step_s: float,
        left: float,
        right: float,
        crossfall_change: float = 0.0,
        curvature: float = 0.0,
    ) -> None:
        """Advance from time_s to time_s + step_s with the front heights held at (left, right)
        and the front geometry at (crossfall_change, curvature).

        The usual case costs one matrix-vector product (two on a road with geometry); the
        matrix is looked up only when the step size or the position of the delayed input's
        switch within the step changes.
        """
        if step_s > MAX_STEP_S:
            raise StepError(
                f"a communication step of {step_s} s is longer than the {MAX_STEP_S:g} s this FMU"
                " takes at once; take shorter steps"
            )
        pieces = self._delay.advance(time_s, step_s, left, right)
        front_geometry = (crossfall_change, curvature)
        geometry = self._geometry.advance(time_s, step_s, *front_geometry)
        if len(pieces) <= 2 and self._min_force > self._margin_n:
            if len(pieces) == 2:
                (split_s, a_left, a_right), (_, b_left, b_right) = pieces
            else:
                split_s, (_, b_left, b_right) = 0.0, pieces[0]
                a_left = a_right = 0.0
            if step_s != self._last_step or abs(split_s - self._last_split) > 1e-10:
                self._g = self._fast_matrix(step_s, split_s)
                self._last_step, self._last_split = step_s, split_s
            current, spare = self._current, self._spare
            current[2][:] = (left, right, a_left, a_right, b_left, b_right)
            np.dot(self._g, current[1], out=spare[0])
            added = (
                None
                if geometry is None
                else self._geometry.step_contribution(step_s, front_geometry, geometry)
            )
            if added is not None:
                n = self.n_states
                spare[0][:n] += added[:n]
                spare[3][:] += added[n:]
            values = spare[3].tolist()
            lowest = min(values[0], values[1], values[2], values[3])
            highest = max(  # the TYRE_FORCE_SLOTS
                values[0], values[1], values[2], values[3], abs(values[8]), abs(values[9])
            )
            if (
                lowest > self._margin_n
                and highest <= MAX_TYRE_FORCE_N
                and math.isfinite(sum(values))
                and (geometry is None or added is not None)
            ):
                self._current, self._spare = spare, current
                values.append(self.liftoff_time_s)
                self.outputs = values
                self._min_force = lowest
                return
        self._step_with_liftoff(time_s, step_s, left, right, pieces, front_geometry, geometry)

    def _step_with_liftoff(
        self,
        time_s: float,
        step_s: float,
        left: float,
        right: float,
        pieces: list[tuple[float, float, float]],
        front_geometry: tuple[float, float] = (0.0, 0.0),
        geometry_pieces: list[list[tuple[float, float, float]]] | None = None,
    ) -> None:
        """RK4 over each constant-input piece, with unilateral tyre contact."""
        eq = self.eq
        a, b, e_tyre = eq.A, eq.B, eq.tyre_force_input
        cz, dz, fz_rest = eq.Cz, eq.Dz, self._fz_rest
        b_geo, dz_geo = eq.B_geo, eq.Dz_geo
        w = None if geometry_pieces is None else np.zeros(b_geo.shape[1])

        def rate(d: np.ndarray, road: np.ndarray) -> np.ndarray:
            fz = cz @ d + dz @ road + fz_rest
            if w is not None:
                fz += dz_geo @ w
                pull = np.minimum(fz, 0.0)
                return a @ d + b @ road + b_geo @ w - e_tyre @ pull
            pull = np.minimum(fz, 0.0)  # the part of the linear force a real tyre cannot give
            return a @ d + b @ road - e_tyre @ pull

        def tyre_forces(d: np.ndarray, road: np.ndarray) -> np.ndarray:
            fz = cz @ d + dz @ road + fz_rest
            return fz if w is None else fz + dz_geo @ w

        if geometry_pieces is not None:  # split the pieces at the geometry's switches too
            ends = sorted({end for end, _, _ in pieces} | {e for e, _, _ in geometry_pieces[0]})
            pieces = [(end, *next(p for p in pieces if p[0] >= end)[1:]) for end in ends]
        d = self._z[: self.n_states].copy()
        begin = 0.0
        road = np.zeros(4)
        airborne_s = 0.0
        with np.errstate(all="ignore"):  # a diverging step is reported below, not as a warning
            for end, rear_left, rear_right in pieces:
                road[:] = (left, right, rear_left, rear_right)
                if w is not None:
                    self._geometry.values_at(front_geometry, geometry_pieces, end, w)
                duration = end - begin
                n = max(1, math.ceil(duration / LIFTOFF_SUBSTEP_S - 1e-9))
                h = duration / n
                for _ in range(n):
                    if np.min(tyre_forces(d, road)) < 0.0:
                        airborne_s += h
                    k1 = rate(d, road)
                    k2 = rate(d + 0.5 * h * k1, road)
                    k3 = rate(d + 0.5 * h * k2, road)
                    k4 = rate(d + h * k3, road)
                    d = d + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                begin = end
            outputs = self._outputs(d, road, w)
        if not (np.all(np.isfinite(d)) and np.all(np.isfinite(outputs))):
            raise StepError(
                f"the state is not finite after the step to t = {time_s + step_s} s (road"
                f" heights left {left} m, right {right} m)"
            )
        for name, slot in TYRE_FORCE_SLOTS.items():
            if abs(outputs[slot]) > MAX_TYRE_FORCE_N:
                raise StepError(
                    f"{name} = {outputs[slot]:.4g} N after the step to t = {time_s + step_s} s is"
                    f" beyond +-{MAX_TYRE_FORCE_N:g} N, more than any tyre can carry: the step"
                    f" diverged (road heights left {left} m, right {right} m)"
                )
        self._z[: self.n_states] = d
        self.liftoff_time_s += airborne_s
        self._set_outputs(outputs)


def initial_road_words(left: float, right: float, curvature: float, speed_m_s: float) -> str:
    """The initial road in words for a refusal: its heights, and its curve if it has one."""
    words = f"the initial road ({left}, {right}) m"
    if curvature:
        lateral = speed_m_s**2 * curvature
        words += (
            f" in a curve of curvature {curvature:g} 1/m (a lateral acceleration of"
            f" {lateral:.3g} m/s2 at {speed_m_s:.3g} m/s: slower, or a wider curve)"
        )
    return words


def growing_mode_problem(a: np.ndarray) -> str | None:
    """The eigenvalue test: why dx/dt = A x has a mode that grows without bound, or None."""
    largest = float(np.max(np.linalg.eigvals(a).real))
    if largest <= 1e-9:
        return None
    return (
        "unstable set-up: the eigenvalue test finds a growing mode of the equations of motion"
        f" (an eigenvalue with real part {largest:.4g} 1/s > 0), e.g. the body pitching over on"
        " a wheelbase too short for its CoG height; check the stiffnesses, masses, inertias and"
        " geometry"
    )


def _check_stands(tyre_forces_n: np.ndarray, values: Mapping[str, float], what: str) -> None:
    """Refuse a static equilibrium with a tyre at or below 0 N: the truck would tip over."""
    lowest = int(np.argmin(tyre_forces_n))
    if tyre_forces_n[lowest] > 0.0:
        return
    wheel = ("front left", "front right", "rear left", "rear right")[lowest]
    raise ParameterError(
        f"{what} cannot stand: its static equilibrium puts the {wheel} tyre at"
        f" {tyre_forces_n[lowest]:.4g} N (<= 0 N) against a weight of"
        f" {_weight_n(values):.4g} N; check 'eccentricity' (= {values['eccentricity']} m),"
        f" 'crossfall' (= {values['crossfall']}), 'h_s', 'track_f' and 'track_r'"
    )


def _weight_n(values: Mapping[str, float]) -> float:
    return (values["m_s"] + values["m_uf"] + values["m_ur"]) * values["g"]
