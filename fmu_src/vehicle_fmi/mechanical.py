"""A linear mechanical vehicle model in the form the stepper takes (`stepper.LinearVehicle`).

Models written as M q'' + C q' + K q = f about their static equilibrium on a level road
(q: positions, deviations from that equilibrium), standing on four tyres: tyre i (fl, fr, rl,
rr) presses on coordinate j_i with stiffness k_t,i and carries
Fz_i = static load_i + k_t,i (u_i - q_j_i), u_i its road height. Here they are put into the
first-order form x = [q, q'], dx/dt = A x + B u.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class MechanicalModel:
    """The matrices the stepper reads (see stepper.LinearVehicle)."""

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

    def static_state(self, road: np.ndarray) -> np.ndarray:
        """The state at rest on constant road heights under the four wheels."""
        return np.linalg.solve(self.A, -(self.B @ road))


def mechanical_model(
    values: Mapping[str, float],
    mass: np.ndarray,
    damping: np.ndarray,
    suspension_stiffness: np.ndarray,
    tyre_coordinate: Sequence[int],
    tyre_stiffness_n_per_m: Sequence[float],
    static_loads_n: Sequence[float],
    diagnostics: np.ndarray,
) -> MechanicalModel:
    """First-order form of the model; the tyres' stiffness is added to the suspension's here.

    diagnostics (8 x n_q) maps the positions to the contract's diagnostic outputs (zero rows
    for what the model has no physics for).
    """
    n = mass.shape[0]
    road = np.zeros((n, 4))  # generalised force per unit road height: k_t on j_i
    for tyre, (j, k_t) in enumerate(zip(tyre_coordinate, tyre_stiffness_n_per_m)):
        road[j, tyre] = k_t
    stiffness = suspension_stiffness + np.diag(road.sum(axis=1))
    inverse = np.linalg.inv(mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -inverse @ stiffness
    a[n:, n:] = -inverse @ damping
    b = np.zeros((2 * n, 4))
    b[n:] = inverse @ road
    # A tyre force dF_i on top of the linear one pushes its coordinate as the road does.
    tyre_force_input = np.zeros((2 * n, 4))
    tyre_force_input[n:] = inverse @ (road > 0).astype(float)
    cz = np.zeros((4, 2 * n))
    cz[:, :n] = -road.T
    cy = np.zeros((8, 2 * n))
    cy[:, :n] = diagnostics
    return MechanicalModel(
        values=values,
        speed=values["speed"],
        wheelbase=values["a"] + values["b"],
        A=a,
        B=b,
        Cz=cz,
        Dz=np.diag(np.asarray(tyre_stiffness_n_per_m, float)),
        fz0=np.asarray(static_loads_n, float),
        Cy=cy,
        Dy=np.zeros((8, 4)),
        y0=np.zeros(8),
        tyre_force_input=tyre_force_input,
    )
