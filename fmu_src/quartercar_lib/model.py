"""Four independent 2-DoF quarter cars, one per wheel (derivation: docs/model.md, section 9).

Corner c has a sprung mass (the body's share by the lever rule, halved per side) on its spring
and damper, an unsprung mass (half the axle) on its tyre; positions are deviations from the
static equilibrium. Each corner stands on a static load from the source `static_loads` chooses
(truck9dof_lib.load_sources; by default the load Truck9DoF has at that corner for the same
parameters, crossfall and eccentricity: "the load on each tyre is known"). No roll, pitch or
lateral coupling: the diagnostics are 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from truck9dof_lib.load_sources import MODEL_PARAMETERS, static_load_response
from vehicle_fmi.mechanical import MechanicalModel, SecondOrder, mechanical_model
from vehicle_fmi.stepper import ExactStepper

CORNERS = ("fl", "fr", "rl", "rr")


def corner_masses(values: Mapping[str, float]) -> list[tuple[float, float]]:
    """(sprung, unsprung) mass of each corner [kg]."""
    wheelbase = values["a"] + values["b"]
    front = values["m_s"] * values["b"] / wheelbase / 2.0, values["m_uf"] / 2.0
    rear = values["m_s"] * values["a"] / wheelbase / 2.0, values["m_ur"] / 2.0
    return [front, front, rear, rear]


def second_order(values: Mapping[str, float], functions=math) -> SecondOrder:
    """q = [z_s, z_u] of fl, fr, rl, rr [m]; functions: math for numbers, sympy for symbols
    (the native build's generator: then the arrays hold objects)."""
    n = 2 * len(CORNERS)
    dtype = float if functions is math else object
    mass, damping, stiffness = (np.zeros((n, n), dtype=dtype) for _ in range(3))
    tyre_coordinate, tyre_stiffness = [], []
    for corner, (sprung, unsprung) in zip(CORNERS, corner_masses(values)):
        axle = corner[0]
        s, u = 2 * CORNERS.index(corner), 2 * CORNERS.index(corner) + 1
        mass[s, s], mass[u, u] = sprung, unsprung
        for matrix, coefficient in (
            (stiffness, values[f"k_{axle}"]),
            (damping, values[f"c_{axle}"]),
        ):
            matrix[np.ix_([s, u], [s, u])] += coefficient * np.array([[1.0, -1.0], [-1.0, 1.0]])
        tyre_coordinate.append(u)
        tyre_stiffness.append(values[f"k_t_{axle}"])
    return SecondOrder(
        mass, damping, stiffness, tyre_coordinate, tyre_stiffness, np.zeros((8, n), dtype=dtype)
    )


def quarter_car_model(values: Mapping[str, float]) -> MechanicalModel:
    """The quarter cars on the static tyre loads of their source (its set-up checks first)."""
    loads, per_geometry = static_load_response(values, MODEL_PARAMETERS)
    return mechanical_model(values, second_order(values), loads, per_geometry)


def quarter_car_stepper(values: Mapping[str, float]) -> ExactStepper:
    return ExactStepper(quarter_car_model(values))
