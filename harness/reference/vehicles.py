"""The vehicles the reference traces are of: the dissertation's 4x2 truck (multibody.py, its
parameters the Truck9DoF FMU's defaults) and vehicles built from parts (multibody_articulated.py,
their parameters read from the parameter file), each with its cases and trace folder.

`make-reference --vehicle NAME` writes one vehicle's traces; `validate` picks the folder whose
vehicle the FMU is when no --traces is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .cases import CASES, SECTION_M, SEMITRAILER_CASES, SEMITRAILER_SECTION_M, Case
from .multibody_articulated import VEHICLES
from .traces import MODEL_FILE, ROOT, TRACES

ARTICULATED_MODEL_FILE = Path(__file__).resolve().parent / "multibody_articulated.py"


@dataclass(frozen=True)
class ReferenceVehicle:
    name: str
    cases: tuple[Case, ...]
    traces: Path  # default trace folder
    section_m: float
    #: A vehicle built from parts: its parameter file; None: the 4x2 truck, whose parameters
    #: are the defaults of the FMU make-reference is given (Table C.1).
    parameter_file: Path | None
    model_file: Path


TRUCK = ReferenceVehicle("truck", CASES, TRACES, SECTION_M, None, MODEL_FILE)
SEMITRAILER = ReferenceVehicle(
    "semitrailer",
    SEMITRAILER_CASES,
    ROOT / "reference_data" / "traces_semitrailer",
    SEMITRAILER_SECTION_M,
    VEHICLES / "tractor_semitrailer.toml",
    ARTICULATED_MODEL_FILE,
)
REFERENCE_VEHICLES = {v.name: v for v in (TRUCK, SEMITRAILER)}


def reference_vehicle(name: str) -> ReferenceVehicle:
    """A named reference vehicle, or any parameter file of a vehicle built from parts (its
    traces in reference_data/traces_<file stem>, the semitrailer's cases)."""
    if name in REFERENCE_VEHICLES:
        return REFERENCE_VEHICLES[name]
    path = Path(name)
    if path.suffix != ".toml":
        known = ", ".join(REFERENCE_VEHICLES)
        raise ValueError(f"no reference vehicle {name!r}: known are {known}, or a parameter file")
    if not path.is_file():
        raise FileNotFoundError(f"no parameter file at {path}")
    return ReferenceVehicle(
        path.stem,
        SEMITRAILER_CASES,
        ROOT / "reference_data" / f"traces_{path.stem}",
        SEMITRAILER_SECTION_M,
        path.resolve(),
        ARTICULATED_MODEL_FILE,
    )
