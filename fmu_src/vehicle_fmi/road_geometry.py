"""Road geometry inputs of a linear vehicle: crossfall change and path curvature per axle.

The FMU takes `road_crossfall` [1] and `road_curvature` [1/m] under the first axle; each axle
sees them at its own station, delayed by its distance behind the first axle over the speed,
through a DelayLine of its own (as the road heights). The models are linear in both (their
operating point is the crossfall at the start), so a step is the heights' step plus, by
superposition, the geometry's own exact contribution: the integral of exp(A s) B_geo over each
constant piece of the delayed geometry. A road whose geometry has been zero from the start
adds nothing and costs nothing: the arithmetic then is that of a vehicle without these inputs,
bit for bit (docs/model.md, section 11).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from .road_delay import DelayLine

#: Largest path curvature the inputs take [1/m]: a 10 m radius (docs/model.md, section 11).
MAX_ABS_CURVATURE_1_M = 0.1


class GeometryDrive:
    """The delayed geometry of every axle, and what it adds to the state and the outputs.

    b_geo (n x 2N) and d_geo (outputs x 2N) are per unit of (crossfall change, curvature) of
    axle 1, ..., N; h maps the state to the outputs; delays_s are axle 2..N's delays.
    """

    def __init__(self, a, b_geo, h, d_geo, delays_s: tuple[float, ...]) -> None:
        self.a, self.b, self.h, self.d = a, b_geo, h, d_geo
        self.delays_s = delays_s
        self.n_states = a.shape[0]
        self.active = False  # any geometry other than zero seen since the start
        self._lines: list[DelayLine] = []
        self._gamma_cache: dict[float, np.ndarray] = {}
        self._fast_cache: dict[tuple, np.ndarray] = {}

    def start(self, crossfall_change: float, curvature_1_m: float) -> np.ndarray | None:
        """The geometry under every axle at rest (all see the initial values), or None if 0."""
        self.active = bool(crossfall_change or curvature_1_m)
        initial = (crossfall_change, curvature_1_m)
        self._lines = [DelayLine(d, initial) for d in self.delays_s] if self.active else []
        if not self.active:
            return None
        return np.tile(np.array(initial, dtype=float), len(self.delays_s) + 1)

    def advance(
        self, time_s: float, step_s: float, crossfall_change: float, curvature_1_m: float
    ) -> list[list[tuple[float, float, float]]] | None:
        """Record the first axle's geometry from time_s on; the delayed axles' pieces over the
        step (as DelayLine.advance), or None while the geometry has been zero throughout."""
        if not self.active:
            if not (crossfall_change or curvature_1_m):
                return None
            # Everything before was zero, which is what a new line holds from -infinity.
            self.active = True
            self._lines = [DelayLine(d, (0.0, 0.0)) for d in self.delays_s]
        return [
            line.advance(time_s, step_s, crossfall_change, curvature_1_m) for line in self._lines
        ]

    def values_at(
        self, front: tuple[float, float], pieces, end_s: float, out: np.ndarray
    ) -> np.ndarray:
        """The geometry of every axle over the sub-interval ending at end_s, into out."""
        out[0], out[1] = front
        for i, axle in enumerate(pieces, start=1):
            _, crossfall, curvature = next(p for p in axle if p[0] >= end_s)
            out[2 * i], out[2 * i + 1] = crossfall, curvature
        return out

    def step_contribution(
        self, step_s: float, front: tuple[float, float], pieces
    ) -> np.ndarray | None:
        """[state change, output change] that the geometry adds over an exact step, or None
        where a delayed axle's geometry switches more than once in the step (the caller then
        integrates the step piecewise)."""
        if any(len(p) > 2 for p in pieces):
            return None
        operand = [front[0], front[1]]
        splits = []
        for axle in pieces:
            if len(axle) == 2:
                (split_s, a_c, a_k), (_, b_c, b_k) = axle
            else:
                split_s, (_, b_c, b_k) = 0.0, axle[0]
                a_c = a_k = 0.0
            operand += [a_c, a_k, b_c, b_k]
            splits.append(round(split_s, 10))
        key = (round(step_s, 10), *splits)
        g = self._fast_cache.get(key)
        if g is None:
            g = self._fast_matrix(key)
        return g @ np.array(operand)

    def _gamma(self, duration_s: float) -> np.ndarray:
        """int_0^t exp(A s) ds B_geo for a geometry held for duration_s."""
        key = round(duration_s, 10)
        gamma = self._gamma_cache.get(key)
        if gamma is None:
            n, m = self.n_states, self.b.shape[1]
            augmented = np.zeros((n + m, n + m))
            augmented[:n, :n] = self.a * duration_s
            augmented[:n, n:] = self.b * duration_s
            gamma = expm(augmented)[:n, n:]
            if len(self._gamma_cache) > 256:
                self._gamma_cache.clear()
            self._gamma_cache[key] = gamma
        return gamma

    def _fast_matrix(self, key: tuple) -> np.ndarray:
        """[dd, dy] = G @ [w_1, (w_a, w_b) of each delayed axle]; axle i holds w_a on
        [0, split_i) and w_b on [split_i, step]; the outputs see w_1 and each w_b."""
        step_s, splits = key[0], key[1:]
        gamma = self._gamma(step_s)
        blocks = [gamma[:, :2]]
        feed = [self.d[:, :2]]
        for i, split_s in enumerate(splits, start=1):
            tail = self._gamma(step_s - split_s)
            columns = slice(2 * i, 2 * i + 2)
            blocks += [gamma[:, columns] - tail[:, columns], tail[:, columns]]
            feed += [np.zeros((self.d.shape[0], 2)), self.d[:, columns]]
        state = np.hstack(blocks)
        g = np.vstack([state, self.h @ state + np.hstack(feed)])
        if len(self._fast_cache) > 64:
            self._fast_cache.clear()
        self._fast_cache[key] = g
        return g
