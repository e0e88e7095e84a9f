"""PitchPlane: one pitch-plane half-car per wheel path on Truck9DoF's static tyre loads.

The physics is `pitchplane_lib` (docs/model.md, section 10); the FMI face is
vehicle_fmi.slave.VehicleSlave, the contract and the parameters are Truck9DoF's.
"""

from pitchplane_lib.model import pitch_plane_stepper
from truck9dof_lib.parameters import PARAMETERS
from vehicle_fmi.slave import DIAGNOSTIC_OUTPUTS, VehicleSlave

NO_PHYSICS = "0: the pitch-plane model has no roll or lateral dynamics"


class PitchPlane(VehicleSlave):
    """Two pitch-plane half-cars, one per wheel path, under the vehicle contract."""

    description = (
        "One pitch-plane half-car per wheel path (body bounce and pitch, two axle halves) on the"
        " static tyre loads of the 9-DoF truck (Steenkamp 2021); no roll coupling"
    )
    parameters = PARAMETERS
    libraries = ("pitchplane_lib", "truck9dof_lib")
    absent_diagnostics = {
        "pitch_s": "sprung-mass pitch angle, mean of the two paths (+ = nose down)",
        **{name: NO_PHYSICS for name, _, _ in DIAGNOSTIC_OUTPUTS if name != "pitch_s"},
    }
    make_stepper = staticmethod(pitch_plane_stepper)
