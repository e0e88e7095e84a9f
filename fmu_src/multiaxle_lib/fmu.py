"""What a vehicle's FMU script needs: the FMI face of one parameter file in vehicles/."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from vehicle_fmi.multi_stepper import MultiAxleStepper
from vehicle_fmi.parameters import ParameterSpec

from .model import vehicle_equations, vehicle_stepper
from .vehicle import VehicleFile, vehicle_file


@dataclass(frozen=True)
class VehicleFace:
    vehicle: VehicleFile
    description: str
    parameters: tuple[ParameterSpec, ...]
    wheel_outputs: tuple[tuple[str, str, str], ...]
    diagnostic_outputs: tuple[tuple[str, str, str], ...]
    data_files: tuple[str, ...]

    def make_stepper(self, values: Mapping[str, float]) -> MultiAxleStepper:
        return vehicle_stepper(self.vehicle, values)


def vehicle_face(name: str) -> VehicleFace:
    """The FMU face of vehicles/<name>.toml: its parameters (every number of the file), one
    vertical force output per wheel station and the diagnostics of its bodies and axles."""
    vehicle = vehicle_file(name)
    equations = vehicle_equations(vehicle, vehicle.defaults)
    wheels = []
    for axle in vehicle.parts(vehicle.defaults).axles:
        pair = " (dual pair: sum of both tyres)" if axle.tyres_per_side > 1 else ""
        for side, word in (("l", "left"), ("r", "right")):
            wheels.append(
                (
                    f"Fz_{axle.index}{side}",
                    "N",
                    f"axle {axle.index} {word} vertical tyre force{pair}, >= 0",
                )
            )
    return VehicleFace(
        vehicle=vehicle,
        description=vehicle.description,
        parameters=vehicle.parameters,
        wheel_outputs=tuple(wheels),
        diagnostic_outputs=equations.diagnostic_specs,
        data_files=(str(vehicle.path),),
    )
