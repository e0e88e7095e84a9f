"""The Truck9DoF model as the FMI face builds it: checked parameters, equations, exact stepper."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from vehicle_fmi.parameters import ParameterError
from vehicle_fmi.stepper import ExactStepper

from .equations import TruckEquations
from .parameters import parameter_problems


def truck_equations(values: Mapping[str, float]) -> TruckEquations:
    """The truck's equations for a parameter set it can run with, or ParameterError."""
    problems = parameter_problems(values)
    if problems:
        raise ParameterError("; ".join(problems))
    equations = TruckEquations(values)
    equations.check_roll_stability()
    return equations


def truck_stepper(values: Mapping[str, float]) -> ExactStepper:
    return ExactStepper(truck_equations(values))


def static_tyre_loads(values: Mapping[str, float]) -> np.ndarray:
    """Truck9DoF's tyre loads at rest on a level road with the set-up's crossfall and
    eccentricity: fl, fr, rl, rr [N]."""
    return static_tyre_response(values)[0]


def static_tyre_response(values: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """static_tyre_loads, and their change per unit road geometry at the axles (4 x 4, per
    equations.GEOMETRY_INPUTS) [N per 1, N per 1/m]. QuarterCar and PitchPlane stand on these:
    on a road whose crossfall or curvature changes, each corner's load follows the truck's
    static load for the local geometry (docs/model.md, section 11)."""
    equations = truck_equations(values)
    loads = equations.Cz @ equations.static_state(np.zeros(4)) + equations.fz0
    per_geometry = equations.Cz @ np.linalg.solve(equations.A, -equations.B_geo)
    return loads, per_geometry + equations.Dz_geo
