"""QuarterCar: four independent 2-DoF quarter cars on static tyre loads of a chosen source.

The physics is `quartercar_lib` (docs/model.md, section 9), the loads `truck9dof_lib.load_sources`
(section 12); the FMI face is vehicle_fmi.slave.VehicleSlave, the contract is Truck9DoF's, the
parameters are Truck9DoF's and the load source's.
"""

from quartercar_lib.model import quarter_car_stepper
from truck9dof_lib.load_sources import MODEL_PARAMETERS
from vehicle_fmi.slave import DIAGNOSTIC_OUTPUTS, VehicleSlave

NO_PHYSICS = "0: the quarter-car model has no roll, pitch or lateral dynamics"


class QuarterCar(VehicleSlave):
    """Four independent quarter cars (one per wheel) under the vehicle contract."""

    description = (
        "Four independent 2-DoF quarter cars (one per wheel) on static tyre loads from the 9-DoF"
        " truck (Steenkamp 2021) or another source (static_loads), rear wheels on the delayed"
        " road; no roll or pitch"
    )
    parameters = MODEL_PARAMETERS
    libraries = ("quartercar_lib", "truck9dof_lib")
    absent_diagnostics = {name: NO_PHYSICS for name, _, _ in DIAGNOSTIC_OUTPUTS}
    make_stepper = staticmethod(quarter_car_stepper)
