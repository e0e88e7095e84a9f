"""Truck9DoF: the dissertation's 9-DoF pitch-roll 4x2 truck as an FMI 2.0 co-simulation slave.

The physics is `truck9dof_lib` (docs/model.md); the FMI face is vehicle_fmi.slave.VehicleSlave.
"""

from truck9dof_lib.model import truck_stepper
from truck9dof_lib.parameters import PARAMETERS
from vehicle_fmi.slave import VehicleSlave


class Truck9DoF(VehicleSlave):
    """9-DoF pitch-roll 4x2 truck on a dual-track road with crossfall."""

    description = (
        "9-DoF pitch-roll 4x2 truck (Steenkamp 2021) on a dual-track road with crossfall;"
        " inputs: road heights under the front wheels; outputs: vertical tyre forces"
    )
    parameters = PARAMETERS
    libraries = ("truck9dof_lib",)
    make_stepper = staticmethod(truck_stepper)
