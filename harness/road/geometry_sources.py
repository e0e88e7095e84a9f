"""Where a road comes from, by file type: heights (CSV, ERD, OpenCRG) and geometry (geometry
CSV, OpenCRG, OpenDRIVE), for the commands' --road and --geometry options.

A CRG file is both: its surface gives the wheel-path heights above the crossfall plane, its
reference line and cross slope the geometry. An OpenDRIVE file is geometry only; its roughness
comes from a profile or the generator. Readers are imported when a file needs them, so that a
command that reads no CRG file does not load the OpenCRG library.
"""

from __future__ import annotations

from pathlib import Path

from .generator import RoadProfile
from .geometry import GeometryError, RoadGeometry, read_geometry_csv

GEOMETRY_SUFFIXES = (".csv", ".crg", ".xodr")


def read_geometry(
    path: str | Path,
    track_m: float = 2.0,
    lane_offset_m: float = 0.0,
    road_id: str | None = None,
    lane_id: int = -1,
    spacing_m: float | None = None,
) -> RoadGeometry:
    """The crossfall and curvature along the road a file describes, by its suffix.

    track_m [m] and lane_offset_m (of the vehicle's centre from the reference line, + = left)
    choose the wheel paths of a CRG surface; road_id and lane_id the lane of an OpenDRIVE
    network; spacing_m [m] the stations (None: the file's own; OpenDRIVE 1 m)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".crg":
        from .opencrg import read_crg

        return read_crg(path, track_m, lane_offset_m, spacing_m).geometry
    if suffix == ".xodr":
        from .opendrive import read_opendrive

        return read_opendrive(path, road_id, lane_id, 1.0 if spacing_m is None else spacing_m)
    if suffix == ".csv":
        return read_geometry_csv(path)
    raise GeometryError(
        f"{path}: road geometry is read from a geometry CSV (x,crossfall,curvature), an OpenCRG"
        " .crg or an OpenDRIVE .xodr file"
    )


def read_road(
    path: str | Path, track_m: float = 2.0, lane_offset_m: float = 0.0
) -> tuple[RoadProfile, RoadGeometry | None]:
    """The wheel-path heights of a road file (CSV, ERD, CRG) and, for a CRG file, its geometry
    too (track_m and lane_offset_m as read_geometry's)."""
    path = Path(path)
    if path.suffix.lower() == ".crg":
        from .opencrg import read_crg

        road = read_crg(path, track_m, lane_offset_m)
        return road.profile, road.geometry
    from .profile_io import read_profile

    return read_profile(path), None
