"""QuarterCar: four independent 2-DoF quarter cars on Truck9DoF's static tyre loads.

The physics is `quartercar_lib` (docs/model.md, section 9); the FMI face is
vehicle_fmi.slave.VehicleSlave, the contract and the parameters are Truck9DoF's.
"""

from quartercar_lib.model import quarter_car_stepper
from truck9dof_lib.parameters import PARAMETERS
from vehicle_fmi.slave import DIAGNOSTIC_OUTPUTS, VehicleSlave

NO_PHYSICS = "0: the quarter-car model has no roll, pitch or lateral dynamics"


class QuarterCar(VehicleSlave):
    """Four independent quarter cars (one per wheel) under the vehicle contract."""

    description = (
        "Four independent 2-DoF quarter cars (one per wheel) on the static tyre loads of the"
        " 9-DoF truck (Steenkamp 2021), rear wheels on the delayed road; no roll or pitch"
    )
    parameters = PARAMETERS
    libraries = ("quartercar_lib", "truck9dof_lib")
    absent_diagnostics = {name: NO_PHYSICS for name, _, _ in DIAGNOSTIC_OUTPUTS}
    make_stepper = staticmethod(quarter_car_stepper)
