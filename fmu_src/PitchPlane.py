"""PitchPlane: one pitch-plane half-car per wheel path on static tyre loads of a chosen source.

The physics is `pitchplane_lib` (docs/model.md, section 10: the project's half car or the
textbook one, `half_car`), the loads `truck9dof_lib.load_sources` (section 12); the FMI face is
vehicle_fmi.slave.VehicleSlave, the contract is Truck9DoF's, the parameters are Truck9DoF's, the
load source's and half_car.
"""

from pitchplane_lib.model import PITCH_PLANE_PARAMETERS, pitch_plane_stepper
from vehicle_fmi.slave import DIAGNOSTIC_OUTPUTS, VehicleSlave

NO_PHYSICS = "0: the pitch-plane model has no roll or lateral dynamics"


class PitchPlane(VehicleSlave):
    """Two pitch-plane half-cars, one per wheel path, under the vehicle contract."""

    description = (
        "One pitch-plane half-car per wheel path (body bounce and pitch, two axle halves), the"
        " 9-DoF truck's (Steenkamp 2021) or the textbook one (half_car), on static tyre loads"
        " from the truck or another source (static_loads); no roll coupling"
    )
    parameters = PITCH_PLANE_PARAMETERS
    libraries = ("pitchplane_lib", "truck9dof_lib")
    absent_diagnostics = {
        "pitch_s": "sprung-mass pitch angle, mean of the two paths (+ = nose down)",
        **{name: NO_PHYSICS for name, _, _ in DIAGNOSTIC_OUTPUTS if name != "pitch_s"},
    }
    make_stepper = staticmethod(pitch_plane_stepper)
