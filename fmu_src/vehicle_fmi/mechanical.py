"""A linear mechanical vehicle model in the form the stepper takes (`stepper.LinearVehicle`).

Models written as M q'' + C q' + K q = f about their static equilibrium on a level road
(q: positions, deviations from that equilibrium), standing on four tyres: tyre i (fl, fr, rl,
rr) presses on coordinate j_i with stiffness k_t,i and carries
Fz_i = static load_i + k_t,i (u_i - q_j_i), u_i its road height. Here they are put into the
first-order form x = [q, q'], dx/dt = A x + B u. Road geometry (crossfall change, curvature
at each axle) changes the static loads by given amounts, applied as forces on the tyres'
coordinates, so that each tyre carries them at rest.

In three stages, which the native builds share (fmu_src/native/generate_mechanical.py): the
model's own `SecondOrder` matrices (a model module defines them as
`second_order(values, functions=math)`, evaluable on sympy symbols for the parameters), the
static loads it stands on (QuarterCar and PitchPlane: truck9dof_lib.model.static_tyre_response),
and the composition here: `first_order_blocks` writes the model element by element in the block
layout of the native vehicles (no inverse: it evaluates on symbols too), `mechanical_model`
solves it into the stepper's matrices and mixes the geometry's load changes.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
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


@dataclass
class SecondOrder:
    """M q'' + C q' + K q = f of a model on four tyres: numbers, or (arrays of objects) sympy
    expressions of the parameters.

    diagnostics (8 x n_q) maps the positions to the contract's diagnostic outputs (zero rows
    for what the model has no physics for); tyre i (fl, fr, rl, rr) presses on coordinate
    tyre_coordinate[i] with stiffness tyre_stiffness_n_per_m[i], which the composition adds to
    the suspension's stiffness."""

    mass: np.ndarray
    damping: np.ndarray
    suspension_stiffness: np.ndarray
    tyre_coordinate: Sequence[int]
    tyre_stiffness_n_per_m: Sequence
    diagnostics: np.ndarray


def first_order_blocks(model: SecondOrder, static_loads_n: Sequence) -> dict[str, np.ndarray]:
    """The model in the native vehicles' block layout (fmu_src/native/generate.py, BLOCKS), the
    mass matrix not inverted: x = [q, q'], position rates K x, M q'' = Fx x + Fu u + Fe e + f0
    (u the road heights, e extra tyre forces), no relaxation states (Rx, r0), tyre forces
    Cz x + Dz u + fz0, diagnostics Cy x + Dy u + y0. Element-wise: on sympy symbols too."""
    mass = np.asarray(model.mass)
    n, dtype = mass.shape[0], mass.dtype
    road = np.zeros((n, 4), dtype=dtype)  # generalised force per unit road height: k_t on j_i
    pressed = np.zeros((n, 4), dtype=dtype)  # which coordinate each tyre presses on
    for tyre, (j, k_t) in enumerate(zip(model.tyre_coordinate, model.tyre_stiffness_n_per_m)):
        road[j, tyre] = k_t
        pressed[j, tyre] = 1.0
    stiffness = model.suspension_stiffness + np.diag(road.sum(axis=1))
    zeros = np.zeros((n, n), dtype=dtype)
    return {
        "K": np.hstack([zeros, np.eye(n, dtype=dtype)]),
        "M": mass,
        "Fx": np.hstack([-stiffness, -np.asarray(model.damping)]),
        "Fu": road,
        "Fe": pressed,  # a tyre force dF_i on top of the linear one pushes as the road does
        "f0": np.zeros((n, 1), dtype=dtype),
        "Rx": np.zeros((0, 2 * n), dtype=dtype),
        "r0": np.zeros((0, 1), dtype=dtype),
        "Cz": np.hstack([-road.T, np.zeros((4, n), dtype=dtype)]),
        "Dz": np.diag(np.asarray(model.tyre_stiffness_n_per_m, dtype=dtype)),
        "fz0": np.asarray(static_loads_n, dtype=dtype).reshape(4, 1),
        "Cy": np.hstack([np.asarray(model.diagnostics), np.zeros((8, n), dtype=dtype)]),
        "Dy": np.zeros((8, 4), dtype=dtype),
        "y0": np.zeros((8, 1), dtype=dtype),
    }


def mechanical_model(
    values: Mapping[str, float],
    model: SecondOrder,
    static_loads_n: Sequence[float],
    geometry_loads_n: np.ndarray,
) -> MechanicalModel:
    """First-order form of the model on the given static tyre loads (fl, fr, rl, rr [N]).

    geometry_loads_n (4 x 4) is the static load change of each tyre per unit road geometry at
    the axles (crossfall change and curvature of the front, then of the rear axle).
    """
    blocks = first_order_blocks(model, static_loads_n)
    n = blocks["M"].shape[0]
    inverse = np.linalg.inv(blocks["M"])
    rest = np.zeros((n, 4))  # the position rows of B and of the tyre force input
    a = np.vstack([blocks["K"], inverse @ blocks["Fx"]])
    tyre_force_input = np.vstack([rest, inverse @ blocks["Fe"]])
    cz = blocks["Cz"]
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
        B=np.vstack([rest, inverse @ blocks["Fu"]]),
        Cz=cz,
        Dz=blocks["Dz"],
        fz0=blocks["fz0"][:, 0],
        Cy=blocks["Cy"],
        Dy=blocks["Dy"],
        y0=blocks["y0"][:, 0],
        tyre_force_input=tyre_force_input,
        B_geo=geometry_input,
        Dz_geo=np.zeros((4, 4)),
        Dy_geo=np.zeros((8, 4)),
    )


def second_order_builder(slave: type) -> Callable | None:
    """The `second_order(values, functions=math)` of the model module whose stepper the FMU
    class `slave` makes (its make_stepper's module), or None: the model is not built here."""
    stepper = getattr(slave, "make_stepper", None)
    module = sys.modules.get(getattr(stepper, "__module__", None) or "")
    builder = getattr(module, "second_order", None)
    return builder if callable(builder) else None
