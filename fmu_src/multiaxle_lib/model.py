"""A vehicle as the FMI face builds it: checked parameters, equations, exact N-axle stepper."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from vehicle_fmi.multi_stepper import MultiAxleStepper
from vehicle_fmi.parameters import MAX_ABS_CROSSFALL, ParameterError, range_problems

from .equations import VehicleEquations
from .vehicle import VehicleFile


def parameter_problems(vehicle: VehicleFile, values: Mapping[str, float]) -> list[str]:
    """Every reason the parameter set is unusable, each naming the parameter at fault."""
    problems = range_problems(vehicle.parameters, values)
    if problems:
        return problems
    if abs(values["crossfall"]) > MAX_ABS_CROSSFALL:
        problems.append(
            f"parameter 'crossfall' = {values['crossfall']} is beyond +-{MAX_ABS_CROSSFALL}"
            " (15 %), outside the small-angle model's range"
        )
    if values["x_axle_1"] != 0.0:
        problems.append(
            f"parameter 'x_axle_1' = {values['x_axle_1']} m must be 0: stations are measured"
            " from the first axle"
        )
    for i in range(2, vehicle.n_axles + 1):
        if not values[f"x_axle_{i}"] > values[f"x_axle_{i - 1}"]:
            problems.append(
                f"parameter 'x_axle_{i}' = {values[f'x_axle_{i}']} m must lie behind axle"
                f" {i - 1} (x_axle_{i - 1} = {values[f'x_axle_{i - 1}']} m)"
            )
    for i in range(1, vehicle.n_axles + 1):
        if not values[f"axle{i}_h_u"] < values[f"axle{i}_h_rc"]:
            problems.append(
                f"parameter 'axle{i}_h_rc' = {values[f'axle{i}_h_rc']} m must lie above the"
                f" axle's wheel centre 'axle{i}_h_u' = {values[f'axle{i}_h_u']} m"
            )
    return problems


def vehicle_equations(vehicle: VehicleFile, values: Mapping[str, float]) -> VehicleEquations:
    """The equations for a parameter set the model can run with, or ParameterError."""
    problems = parameter_problems(vehicle, values)
    if problems:
        raise ParameterError("; ".join(problems))
    try:
        return VehicleEquations(vehicle.parts(values), values)
    except np.linalg.LinAlgError as error:
        raise ParameterError(
            f"the set-up of {vehicle.name} has no static equilibrium ({error}): check that every"
            " body stands on its axles and the coupling"
        ) from error


def vehicle_stepper(vehicle: VehicleFile, values: Mapping[str, float]) -> MultiAxleStepper:
    return MultiAxleStepper(vehicle_equations(vehicle, values))
