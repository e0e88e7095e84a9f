"""A linear mechanical vehicle model in the form the stepper takes (`stepper.LinearVehicle`).

Models written as M q'' + C q' + K q = f about their static equilibrium on a level road
(q: positions, deviations from that equilibrium), standing on four tyres: tyre i (fl, fr, rl,
rr) presses on coordinate j_i with stiffness k_t,i and carries
Fz_i = static load_i + k_t,i (u_i - q_j_i), u_i its road height. Here they are put into the
first-order form x = [q, q'], dx/dt = A x + B u. Road geometry (crossfall change, curvature
at each axle) changes the static loads by given amounts, applied as forces on the tyres'
coordinates, so that each tyre carries them at rest.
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
    B_geo: np.ndarray
    Dz_geo: np.ndarray
    Dy_geo: np.ndarray

    def static_state(self, road: np.ndarray, geometry: np.ndarray | None = None) -> np.ndarray:
        """The state at rest on constant road heights under the four wheels (and a steady
        road geometry at the axles)."""
        forcing = self.B @ road
        if geometry is not None:
            forcing = forcing + self.B_geo @ geometry
        return np.linalg.solve(self.A, -forcing)


def mechanical_model(
    values: Mapping[str, float],
    mass: np.ndarray,
    damping: np.ndarray,
    suspension_stiffness: np.ndarray,
    tyre_coordinate: Sequence[int],
    tyre_stiffness_n_per_m: Sequence[float],
    static_loads_n: Sequence[float],
    diagnostics: np.ndarray,
    geometry_loads_n: np.ndarray,
) -> MechanicalModel:
    """First-order form of the model; the tyres' stiffness is added to the suspension's here.

    diagnostics (8 x n_q) maps the positions to the contract's diagnostic outputs (zero rows
    for what the model has no physics for). geometry_loads_n (4 x 4) is the static load change
    of each tyre per unit road geometry at the axles (crossfall change and curvature of the
    front, then of the rear axle).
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
    # A load pressing on a tyre's coordinate reaches that tyre at rest only in part where the
    # model couples its axles (PitchPlane's gravity pitch term moves about 0.3 % of it to the
    # other axle): the loads are mixed so that at rest each tyre carries exactly its change.
    pressing = -tyre_force_input
    at_rest = cz @ np.linalg.solve(a, -pressing)  # tyre forces per unit pressing load
    geometry_input = pressing @ np.linalg.solve(at_rest, np.asarray(geometry_loads_n, float))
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
        B_geo=geometry_input,
        Dz_geo=np.zeros((4, 4)),
        Dy_geo=np.zeros((8, 4)),
    )
