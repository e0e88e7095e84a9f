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
    eccentricity: fl, fr, rl, rr [N]. QuarterCar and PitchPlane stand on these."""
    equations = truck_equations(values)
    return equations.Cz @ equations.static_state(np.zeros(4)) + equations.fz0
