"""The road of a real-road run: a CRG file (the user's, or the project's demo road written first)
read at stations the vehicle can be driven over, and what was read from it.

The harness feeds one road sample per communication step and holds it over the step. A CRG
file's u increment is the natural spacing (the demo road's 0.01 m), but a hand-made sample with
1 m between cross sections would be a staircase of 1 m treads: wherever the increment is coarser
than MAX_SPACING_M the surface is evaluated at a finer spacing that divides it (every cross
section stays a station), which is linear interpolation between cross sections, as OpenCRG
itself evaluates the surface; the geometry is interpolated linearly too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..cli_common import UsageError
from ..road.opencrg import CrgRoad, generated_curved_road, read_crg, write_crg
from ..runs.drive import test_section
from ..vehicles.fmu_runner import file_sha256

#: The coarsest station spacing driven [m]: at 80 km/h a 2.3 ms step, some 40 samples per
#: period of the truck's fastest mode (wheel hop, about 10 Hz); the harness's generated roads
#: use 0.01 m.
MAX_SPACING_M = 0.05
#: The demo road's file name in the output folder.
DEMO_FILE = "demo_road.crg"


@dataclass(frozen=True)
class RealRoad:
    """A CRG road as driven: the library's reading (crg), the file as the user knows it (file,
    sha256) and whether its stations are finer than its cross sections (resampled)."""

    crg: CrgRoad
    file: Path
    sha256: str
    demo: bool
    resampled: bool

    @property
    def u_start_m(self) -> float:
        """u of the first station [m]: x = u - u_start_m (read_crg counts x from 0)."""
        return self.crg.u_range_m[0]

    @property
    def increment_m(self) -> float:
        """The file's u increment [m], the distance between its cross sections."""
        return self.crg.reference_line.increment_m

    @property
    def spacing_m(self) -> float:
        """The stations' spacing [m], one road sample per FMU step."""
        return float(self.crg.profile.spacing_m)


def station_spacing(increment_m: float) -> float:
    """The file's u increment, or the largest spacing <= MAX_SPACING_M that divides it."""
    parts = math.ceil(increment_m / MAX_SPACING_M - 1e-9)
    return increment_m / max(parts, 1)


def write_demo_road(folder: Path) -> Path:
    """The project's demo road (opencrg.generated_curved_road: ISO 8608 IRI 2, 1.5 km, a
    right-hand and a left-hand curve with clothoids and superelevation 2 % -> 6 %) written as
    CRG into folder, to be read back like any user's file."""
    profile, geometry = generated_curved_road()
    comment = ["harness real-road demo road: opencrg.generated_curved_road() (IRI 2, seed 0)"]
    return write_crg(Path(folder) / DEMO_FILE, profile, geometry, comment=comment)


def read_road(
    path: Path, track_m: float, lane_offset_m: float, shown_as: Path | None = None
) -> RealRoad:
    """Read a CRG file's wheel paths and geometry at the stations to drive (station_spacing).

    shown_as: the name the file goes by in the outputs (the demo road is read from a temporary
    copy and written into the output folder only once the run has succeeded)."""
    crg = read_crg(path, track_m, lane_offset_m)
    increment = crg.reference_line.increment_m
    spacing = station_spacing(increment)
    resampled = spacing < increment * (1 - 1e-9)
    if resampled:
        crg = read_crg(path, track_m, lane_offset_m, spacing)
    return RealRoad(
        crg,
        Path(shown_as or path),
        file_sha256(path),
        demo=shown_as is not None,
        resampled=resampled,
    )


def section_x(road: RealRoad, last_axle_m: float) -> tuple[float, float]:
    """The test section in x [m]: harness drive's (the last axle crosses all of it), starting at
    u = 0 where the file has road before it (a lead-in, as the demo road's 50 m, where the
    generator ramps the roughness in)."""
    start, end = test_section(road.crg.profile, last_axle_m, str(road.file))
    u_start, u_end = road.crg.u_range_m
    if u_start < 0.0 < u_end:
        start = max(start, -u_start)
    if end <= start:
        raise UsageError(
            f"{road.file}: the road from u = {start + u_start:g} m is shorter than the vehicle"
            f" (first to last axle {last_axle_m:g} m)"
        )
    return start, end


def read_summary(road: RealRoad) -> dict[str, object]:
    """What was read from the file, for the row and the report: its extent, increment, encoding,
    the stations, and the ranges of its geometry (over all stations)."""
    crg, geometry = road.crg, road.crg.geometry
    curvature, crossfall = geometry.curvature_1_m, geometry.crossfall
    sharpest = float(np.max(np.abs(curvature)))
    line = crg.reference_line
    return {
        "road": str(road.file),
        "road_sha256": road.sha256,
        "demo_road": road.demo,
        "encoding": crg.encoding,
        "u_start_m": crg.u_range_m[0],
        "u_end_m": crg.u_range_m[1],
        "length_m": crg.u_range_m[1] - crg.u_range_m[0],
        "v_right_m": crg.v_range_m[0],
        "v_left_m": crg.v_range_m[1],
        "u_increment_m": road.increment_m,
        "spacing_m": road.spacing_m,
        "resampled": road.resampled,
        "crossfall_from": crg.crossfall_from,
        "crossfall_min_pct": 100.0 * float(np.min(crossfall)),
        "crossfall_max_pct": 100.0 * float(np.max(crossfall)),
        "curvature_min_1_m": float(np.min(curvature)),
        "curvature_max_1_m": float(np.max(curvature)),
        "min_radius_m": 1.0 / sharpest if sharpest > 0 else math.inf,
        "heading_change_rad": float(line.heading_rad[-1] - line.heading_rad[0]),
        "elevation_change_m": float(line.elevation_m[-1] - line.elevation_m[0]),
    }
