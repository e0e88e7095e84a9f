"""TractorSemitrailer: a 6x4 tractor and tri-axle semitrailer built from parts (pitch-roll).

The vehicle is the parameter file multiaxle_lib/vehicles/tractor_semitrailer.toml (Project
Chrono's Kraz 64431 data), shipped in the FMU; the physics is `multiaxle_lib`
(docs/semitrailer.md); the FMI face is vehicle_fmi.slave.MultiAxleSlave.
"""

from multiaxle_lib.fmu import vehicle_face
from vehicle_fmi.slave import MultiAxleSlave

FACE = vehicle_face("tractor_semitrailer")


class TractorSemitrailer(MultiAxleSlave):
    """6x4 tractor + tri-axle semitrailer on a dual-track road with crossfall."""

    description = FACE.description
    parameters = FACE.parameters
    wheel_outputs = FACE.wheel_outputs
    diagnostic_outputs = FACE.diagnostic_outputs
    data_files = FACE.data_files
    libraries = ("multiaxle_lib",)
    make_stepper = staticmethod(FACE.make_stepper)
