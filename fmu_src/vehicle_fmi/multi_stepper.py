"""Time stepping of a linear vehicle with N axles: stepper.ExactStepper's algorithm generalised.

Axle i >= 2 sees the first axle's road heights delayed by x_i / V (x_i: its distance behind the
first axle), each delayed axle through a DelayLine of its own, so every delayed axle has its own
switch point inside a communication step. While every tyre presses, a step is integrated exactly
with the matrix exponential, in one matrix-vector product whose matrix is cached on (step, the
split of every delayed axle); when a tyre force comes within LIFTOFF_MARGIN of the smallest
static load, the step is redone with RK4 sub-steps of at most LIFTOFF_SUBSTEP_S over the pieces
between all the switch points, a tyre that would pull carrying 0 N (docs/semitrailer.md,
"Time stepping").

The two-axle models (Truck9DoF, QuarterCar, PitchPlane) keep stepper.ExactStepper, whose
arithmetic the native C twin reproduces; this module leaves it untouched.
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
from .stepper import (
    LIFTOFF_MARGIN,
    LIFTOFF_SUBSTEP_S,
    MAX_STEP_S,
    MAX_TYRE_FORCE_N,
    StepError,
    growing_mode_problem,
    initial_road_words,
)


class MultiAxleVehicle(Protocol):
    """What an N-axle model hands MultiAxleStepper: dx/dt = A x + B u + c with the road heights
    u = (axle 1 left, axle 1 right, ..., axle N left, axle N right) [m].

    Tyre forces Fz = Cz x + Dz u + fz0, one per wheel station (a dual pair is one), in the order
    of u, compression positive as if a tyre could pull; diagnostics y = Cy x + Dy u + y0. A tyre
    force dF added to the linear one changes dx/dt by tyre_force_input dF. `axle_offsets_m[i]`
    is axle i's distance behind the first axle (0 for the first); `bounded_outputs` maps the
    names of the outputs bounded by MAX_TYRE_FORCE_N to their row in [Fz, diagnostics].
    The road geometry w = (crossfall change, curvature [1/m]) at each station (the axles, then
    any further points such as the bodies' CoGs, `station_offsets_m` behind the first axle)
    adds B_geo w to dx/dt, Dz_geo w to the wheel forces and Dy_geo w to the diagnostics.
    """

    values: Mapping[str, float]
    speed: float  # [m/s]
    axle_offsets_m: tuple[float, ...]
    wheel_names: tuple[str, ...]
    bounded_outputs: Mapping[str, int]
    A: np.ndarray
    B: np.ndarray
    Cz: np.ndarray
    Dz: np.ndarray
    fz0: np.ndarray
    Cy: np.ndarray
    Dy: np.ndarray
    y0: np.ndarray
    tyre_force_input: np.ndarray
    station_offsets_m: tuple[float, ...]
    B_geo: np.ndarray
    Dz_geo: np.ndarray
    Dy_geo: np.ndarray

    def static_state(self, road: np.ndarray, geometry: np.ndarray | None = None) -> np.ndarray:
        """The state at rest on constant road heights under every wheel (and a steady
        geometry w at every station)."""


class MultiAxleStepper:
    """An N-axle linear vehicle driven by the first axle's road heights; outputs are the wheel
    forces, the diagnostics and the lift-off time, as the list the FMU hands out."""

    def __init__(self, eq: MultiAxleVehicle) -> None:
        self.eq = eq
        if problem := growing_mode_problem(eq.A):
            raise ParameterError(problem)
        self.n_states = eq.A.shape[0]
        self.n_axles = len(eq.axle_offsets_m)
        self.n_wheels = 2 * self.n_axles
        self.delays_s = tuple(x / eq.speed for x in eq.axle_offsets_m[1:])
        # Fast-step operand: [d, u_1 (2), per delayed axle: u_a (2), u_b (2), 1].
        self._operand_length = self.n_states + 2 + 4 * (self.n_axles - 1) + 1
        # Deviation coordinates about the rest state on a level road: d' = A d + B u.
        self._x_rest = eq.static_state(np.zeros(self.n_wheels))
        self._fz_rest = eq.Cz @ self._x_rest + eq.fz0
        check_wheels_stand(self._fz_rest, eq, "the set-up")
        self._y_rest = eq.Cy @ self._x_rest + eq.y0
        self._margin_n = LIFTOFF_MARGIN * float(np.min(self._fz_rest))
        self._H = np.vstack([eq.Cz, eq.Cy])
        self._D = np.vstack([eq.Dz, eq.Dy])
        self._out_rest = np.concatenate([self._fz_rest, self._y_rest])
        self._bounded = list(eq.bounded_outputs.items())
        self._geometry = GeometryDrive(
            eq.A,
            eq.B_geo,
            self._H,
            np.vstack([eq.Dz_geo, eq.Dy_geo]),
            tuple(x / eq.speed for x in eq.station_offsets_m[1:]),
        )
        self._fast_cache: dict[tuple, np.ndarray] = {}
        self._gamma_cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.liftoff_time_s = 0.0

    # ----- initial state ------------------------------------------------------------------------
    def start(
        self, left: float, right: float, crossfall_change: float = 0.0, curvature: float = 0.0
    ) -> None:
        """Put the vehicle at rest on the initial road heights and geometry (every wheel and
        station sees them); crossfall_change is beyond the equations' own crossfall [1]."""
        road = np.tile(np.array([left, right], dtype=float), self.n_axles)
        geometry = self._geometry.start(crossfall_change, curvature)
        self._d = self.eq.static_state(road, geometry) - self._x_rest
        self._operand = np.zeros(self._operand_length)
        self._operand[-1] = 1.0
        self._delays = [DelayLine(delay, (left, right)) for delay in self.delays_s]
        self._key: tuple | None = None
        self.liftoff_time_s = 0.0
        w = self.n_wheels
        unclipped = self._H[:w] @ self._d + self._D[:w] @ road + self._out_rest[:w]
        if geometry is not None:
            unclipped += self._geometry.d[:w] @ geometry
        check_wheels_stand(
            unclipped, self.eq, initial_road_words(left, right, curvature, self.eq.speed)
        )
        self._set_outputs(self._outputs(self._d, road, geometry))

    def _set_outputs(self, outputs: np.ndarray) -> None:
        """Publish [Fz (2N), diagnostics, lift-off time] as the list the FMU hands out."""
        self.outputs = [*outputs.tolist(), self.liftoff_time_s]
        self._min_force = min(self.outputs[: self.n_wheels])

    def _outputs(
        self, d: np.ndarray, road: np.ndarray, geometry: np.ndarray | None = None
    ) -> np.ndarray:
        out = self._H @ d + self._D @ road + self._out_rest
        if geometry is not None:
            out += self._geometry.d @ geometry
        np.maximum(out[: self.n_wheels], 0.0, out=out[: self.n_wheels])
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

    def _fast_matrix(self, key: tuple) -> np.ndarray:
        """G with [d_new, outputs] = G @ [d, u_1, (u_a, u_b) of each delayed axle, 1]: delayed
        axle i holds u_a on [0, split_i) and u_b on [split_i, step]."""
        g = self._fast_cache.get(key)
        if g is None:
            step_s, splits = key[0], key[1:]
            phi, gamma = self._gammas(step_s)
            n = self.n_states
            blocks = [phi, gamma[:, :2]]
            feed = np.zeros((self._H.shape[0], self._operand_length))
            feed[:, n : n + 2] = self._D[:, :2]
            for i, split_s in enumerate(splits, start=1):
                _, tail = self._gammas(step_s - split_s)
                columns = slice(2 * i, 2 * i + 2)
                blocks += [gamma[:, columns] - tail[:, columns], tail[:, columns]]
                b_slot = n + 4 * i  # u_b of delayed axle i (u_a at n + 4 i - 2)
                feed[:, b_slot : b_slot + 2] = self._D[:, columns]
            state = np.hstack([*blocks, np.zeros((n, 1))])
            feed[:, -1] = self._out_rest
            g = np.ascontiguousarray(np.vstack([state, self._H @ state + feed]))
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
        """Advance from time_s to time_s + step_s with the first axle's heights held at
        (left, right) and its geometry at (crossfall_change, curvature); the delayed axles and
        stations read their part of the stored staircases."""
        if step_s > MAX_STEP_S:
            raise StepError(
                f"a communication step of {step_s} s is longer than the {MAX_STEP_S:g} s this FMU"
                " takes at once; take shorter steps"
            )
        pieces = [delay.advance(time_s, step_s, left, right) for delay in self._delays]
        front_geometry = (crossfall_change, curvature)
        geometry = self._geometry.advance(time_s, step_s, *front_geometry)
        if self._min_force > self._margin_n and all(len(p) <= 2 for p in pieces):
            n, operand = self.n_states, self._operand
            operand[:n] = self._d
            operand[n] = left
            operand[n + 1] = right
            splits = []
            for i, axle in enumerate(pieces):
                if len(axle) == 2:
                    (split_s, a_left, a_right), (_, b_left, b_right) = axle
                else:
                    split_s, (_, b_left, b_right) = 0.0, axle[0]
                    a_left = a_right = 0.0
                slot = n + 2 + 4 * i
                operand[slot : slot + 4] = (a_left, a_right, b_left, b_right)
                splits.append(round(split_s, 10))  # 0.1 ns: the same matrix is found again
            key = (round(step_s, 10), *splits)
            if key != self._key:
                self._g = self._fast_matrix(key)
                self._key = key
            result = self._g @ operand
            added = (
                None
                if geometry is None
                else self._geometry.step_contribution(step_s, front_geometry, geometry)
            )
            if added is not None:
                result += added
            values = result[n:].tolist()
            lowest = min(values[: self.n_wheels])
            highest = max(abs(values[slot]) for _, slot in self._bounded)
            if (
                lowest > self._margin_n
                and highest <= MAX_TYRE_FORCE_N
                and math.isfinite(sum(values))
                and (geometry is None or added is not None)
            ):
                self._d = result[:n]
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
        pieces: list[list[tuple[float, float, float]]],
        front_geometry: tuple[float, float] = (0.0, 0.0),
        geometry_pieces: list[list[tuple[float, float, float]]] | None = None,
    ) -> None:
        """RK4 over each piece between the switch points of all delayed axles (and stations),
        with unilateral tyre contact."""
        eq = self.eq
        a, b, e_tyre = eq.A, eq.B, eq.tyre_force_input
        cz, dz, fz_rest = eq.Cz, eq.Dz, self._fz_rest
        b_geo, dz_geo = eq.B_geo, eq.Dz_geo
        w = None if geometry_pieces is None else np.zeros(b_geo.shape[1])

        def tyre_forces(d: np.ndarray, road: np.ndarray) -> np.ndarray:
            fz = cz @ d + dz @ road + fz_rest
            return fz if w is None else fz + dz_geo @ w

        def rate(d: np.ndarray, road: np.ndarray) -> np.ndarray:
            pull = np.minimum(tyre_forces(d, road), 0.0)  # what a real tyre cannot give
            if w is None:
                return a @ d + b @ road - e_tyre @ pull
            return a @ d + b @ road + b_geo @ w - e_tyre @ pull

        switches = pieces if geometry_pieces is None else [*pieces, *geometry_pieces]
        ends = sorted({end for axle in switches for end, _, _ in axle} | {step_s})
        d = self._d.copy()
        road = np.zeros(self.n_wheels)
        road[0], road[1] = left, right
        begin = 0.0
        airborne_s = 0.0
        with np.errstate(all="ignore"):  # a diverging step is reported below, not as a warning
            for end in ends:
                for i, axle in enumerate(pieces, start=1):
                    # the piece of axle i covering [begin, end]: the first one ending at or after
                    _, piece_left, piece_right = next(p for p in axle if p[0] >= end)
                    road[2 * i], road[2 * i + 1] = piece_left, piece_right
                if w is not None:
                    self._geometry.values_at(front_geometry, geometry_pieces, end, w)
                duration = end - begin
                if duration > 0.0:
                    count = max(1, math.ceil(duration / LIFTOFF_SUBSTEP_S - 1e-9))
                    h = duration / count
                    for _ in range(count):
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
        for name, slot in self._bounded:
            if abs(outputs[slot]) > MAX_TYRE_FORCE_N:
                raise StepError(
                    f"{name} = {outputs[slot]:.4g} N after the step to t = {time_s + step_s} s is"
                    f" beyond +-{MAX_TYRE_FORCE_N:g} N, more than any tyre can carry: the step"
                    f" diverged (road heights left {left} m, right {right} m)"
                )
        self._d = d
        self.liftoff_time_s += airborne_s
        self._set_outputs(outputs)


def check_wheels_stand(forces_n: np.ndarray, eq: MultiAxleVehicle, what: str) -> None:
    """Refuse a static equilibrium with a wheel at or below 0 N (the vehicle would tip over),
    naming the wheel."""
    lowest = int(np.argmin(forces_n))
    if forces_n[lowest] > 0.0:
        return
    raise ParameterError(
        f"{what} cannot stand: its static equilibrium puts wheel {eq.wheel_names[lowest]} at"
        f" {forces_n[lowest]:.4g} N (<= 0 N); check the load offsets (eccentricities), the"
        f" 'crossfall' (= {eq.values['crossfall']}), the CoG heights and the tracks"
    )
