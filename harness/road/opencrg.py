"""ASAM OpenCRG road surfaces (.crg) in and out: the two wheel paths and the road geometry.

A CRG file is a grid of heights z(u, v) along a reference line: u runs along the line, v across
it (+ = left), and the surface is z = grid(u, v) + z_ref(u) + banking(u) v, with z_ref the
integral of the line's slope (OpenCRG's crgEvalz.c). The reference line's heading phi(u) is
given per segment between cross sections. `read_crg` turns this into what the harness drives
vehicles over: a `RoadProfile` (the left and right wheel-path heights above the crossfall plane)
and a `RoadGeometry` (crossfall and path curvature per station). docs/opencrg.md has the why.

Reading is done by PyPI `pycrg`, the bindings of the official OpenCRG C API (loader, modifiers,
evaluation); writing by its `pycrg.write`, which follows the OpenCRG MATLAB tools' crg_write
(the C API has no writer). The C loader accepts some damaged files silently (a binary file whose
line ends were converted reads as heights of 1e30 m; a hole in the grid is filled with its
neighbour), so the file is checked here before and after the library reads it.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import stat
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pycrg

from ..vehicles.contract import MAX_ROAD_HEIGHT_M
from .generator import RoadProfile, RoadSpec, generate
from .geometry import MAX_ABS_CROSSFALL, MAX_ABS_CURVATURE_1_M, GeometryError, RoadGeometry
from .limits import (
    MAX_CRG_BYTES,
    MAX_CRG_HEADER_BYTES,
    MAX_CRG_HEADER_LINE_BYTES,
    MAX_ROAD_LENGTH_M,
    MAX_SAMPLES,
)
from .profile_io import ProfileFileError

#: Binary CRG data is stored in records of this many bytes, the last padded with NaN (spec 3.4.7).
RECORD_BYTES = 80
#: Bytes per value of the binary encodings; the text ones are LRFI and LDFI.
BINARY_VALUE_BYTES = {"KRBI": 4, "KDBI": 8}
ENCODINGS = ("KRBI", "KDBI", "LRFI", "LDFI")
#: Chord on either side of a cross section over which the heading change is taken for the
#: curvature [m]: the OpenCRG C library's own choice (crgEvalpk.c, "road sections of 0.5 m"),
#: which keeps a measured reference line's heading noise out of the curvature.
CURVATURE_CHORD_M = 0.5
#: Lateral samples across the track for the surface's least-squares cross slope: at the grid's
#: own v spacing, but at least 9 (a coarse grid) and at most 41 (a 1 cm grid would give 201).
SURFACE_SAMPLES_MIN, SURFACE_SAMPLES_MAX = 9, 41
#: Stations evaluated at once for the cross slope (41 samples each: 16 MB of float64).
STATIONS_PER_CHUNK = 50_000
#: The OpenCRG library's messages kept in a road's metadata at most (a run may give hundreds).
MESSAGES_KEPT = 20
CROSSFALL_SOURCES = ("auto", "banking", "surface")
#: A header line as the C loader cuts it: to its first CR or LF and every CR and LF after it.
_LOADER_LINE = re.compile(rb"[^\r\n]*[\r\n]*")
#: The sections a top-level '$' line opens, matched as the C loader matches them: by prefix,
#: case-insensitively, in this order (crgLoader.c, sLoaderCallbacksCommon); any other '$' line
#: (a '$!***' rule) opens none.
_LOADER_SECTIONS = (
    "$ROAD_CRG_MODS",
    "$ROAD_CRG_OPTS",
    "$ROAD_CRG_FILE",
    "$ROAD_CRG_MPRO",
    "$ROAD_CRG",
    "$CT",
    "$KD_DEFINITION",
)
_V_TOLERANCE_M = 1e-9


# ----- results -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ReferenceLine:
    """The reference line as the OpenCRG library holds it after the file's modifiers.

    Per cross section u_m [m]: heading_rad (of the segment ahead; the last that of the segment
    behind, unwrapped so that it runs continuously), curvature_1_m (+ = turning left, see
    `vertex_curvature`), elevation_m (z_ref, the integral of the slope) and banking [1] (dz/dv,
    + = left side higher). increment_m is the u increment [m]; has_banking says whether the
    file defines a banking at all."""

    u_m: np.ndarray
    increment_m: float
    heading_rad: np.ndarray
    curvature_1_m: np.ndarray
    elevation_m: np.ndarray
    banking: np.ndarray
    has_banking: bool


@dataclass(frozen=True)
class CrgRoad:
    """What `read_crg` read: the wheel-path profile and the geometry, and where they came from.

    u_range_m and v_range_m are the surface's extent [m] (v + = left), encoding the data format
    (KRBI/KDBI binary, LRFI/LDFI text), crossfall_from "banking" or "surface" (see read_crg).
    metadata holds the rest, JSON-ready (also in profile.metadata["opencrg"])."""

    profile: RoadProfile
    geometry: RoadGeometry
    path: str
    u_range_m: tuple[float, float]
    v_range_m: tuple[float, float]
    encoding: str
    crossfall_from: str
    reference_line: ReferenceLine
    metadata: dict = field(default_factory=dict)


# ----- reading -----------------------------------------------------------------------------------
def read_crg(
    path: str | Path,
    track_m: float = 2.0,
    lane_offset_m: float = 0.0,
    spacing_m: float | None = None,
    *,
    crossfall_from: str = "auto",
    crossfall_window_m: float = 0.0,
) -> CrgRoad:
    """Read a CRG file (text or binary) into the two wheel paths and the road geometry.

    The wheel paths run at v = lane_offset_m +- track_m / 2 (left = +v), sampled along u every
    spacing_m [m] (default: the file's own u increment) from the start of the surface; the
    stations are x = u - u_start, so x starts at 0. Per station:

    - crossfall plane: its lateral slope b is the file's banking where the file defines one (a
      banking channel, or a non-zero banking in the header), because there the file itself
      separates the designed cross slope (banking) from the roughness (the grid): a fit would
      move part of the two tracks' height difference into the crossfall. Where the file has no
      banking (a measured surface usually carries its cross slope in the grid) b is the
      least-squares lateral slope dz/dv of the surface across the track, from 9-41 samples
      between the wheel paths, taken per station, or averaged over crossfall_window_m [m] along
      u to keep the short-wave difference between the tracks in the heights.
      crossfall_from="banking" or "surface" forces either. crossfall = -b: v is + to the left,
      so a left side lower (dz/dv < 0) is a positive crossfall, as the vehicle models count it.
    - heights: the surface above that plane, which passes through the reference line:
      left = z(u, v_left) - z_ref(u) - b v_left, likewise right. The reference line's own
      elevation (its slope: the longitudinal grade) is removed, since the vehicle models have
      no grade; a grade inside the grid itself stays (metadata "grid_grade" reports it). With
      the file's banking the heights are the file's grid; the heights are what the OpenCRG
      library evaluates, with the file's modifiers and options.
    - curvature: d phi/du of the reference line's heading (`vertex_curvature`), moved to the
      path at v = lane_offset_m: kappa / (1 - v kappa), + = curving left. x stays u along the
      reference line (the path is longer by the factor 1 - v kappa: metadata
      "max_path_stretch").

    Bad road data is one ProfileFileError naming the file and the fault: a missing file or one
    that is not CRG, a damaged or cut binary data section, data that does not match the header,
    a hole (NaN) in the grid where the wheel paths run (CRG allows NaN, and OpenCRG fills it with
    a neighbour's height), wheel paths off the surface. Crossfall beyond 15 % and curvature
    beyond 1/10 m are a GeometryError naming the station.
    """
    path = Path(path)
    track_m, lane_offset_m = _checked_arguments(track_m, lane_offset_m, crossfall_from)
    window_m = _checked_window(crossfall_window_m)
    header, encoding = _checked_header(path)
    with _loaded(path) as (dataset, stored, messages):
        grid = dataset.grid()
        line = _reference_line(path, header, dataset, grid)
        v = np.asarray(grid.v, dtype=float)
        del grid  # the whole grid as float64: not kept while the surface is evaluated
        wheel_v = _wheel_paths(path, v, lane_offset_m, track_m)
        _check_band(path, stored, v, wheel_v)
        x = _stations(path, line, spacing_m)
        u = line.u_m[0] + x
        source = _crossfall_source(crossfall_from, line)
        surface = _surface(path, dataset, line, u, v, wheel_v, source, window_m)
    u_range, v_range = (float(line.u_m[0]), float(line.u_m[-1])), (float(v[0]), float(v[-1]))
    curvature, stretch = _path_curvature(path, line, u, lane_offset_m)
    _check_limits(path, u, u_range[0], -surface.slope, curvature)
    metadata = _metadata(
        path, header, encoding, line, u_range, v_range, track_m, lane_offset_m, x, source
    )
    metadata |= {
        "crossfall_window_m": window_m,
        "crossfall_samples": surface.samples,
        "max_path_stretch": stretch,
        "grid_grade": _grade(x, (surface.left + surface.right) / 2),
        "opencrg_messages": messages[:MESSAGES_KEPT],
        "opencrg_message_count": len(messages),
    }
    profile = RoadProfile(x, surface.left, surface.right, _profile_metadata(path, metadata, x))
    geometry = RoadGeometry(
        x, -surface.slope + 0.0, curvature, str(path), {"source": "opencrg", "file": str(path)}
    )
    return CrgRoad(profile, geometry, str(path), u_range, v_range, encoding, source, line, metadata)


def reference_line(path: str | Path) -> ReferenceLine:
    """The reference line of a CRG file (heading, curvature, elevation, banking), with no limit
    applied: for a file whose curvature read_crg refuses, and for inspection."""
    path = Path(path)
    header, _ = _checked_header(path)
    with _loaded(path) as (dataset, _stored, _messages):
        return _reference_line(path, header, dataset, dataset.grid())


def vertex_curvature(heading_rad: np.ndarray, du_m: float) -> np.ndarray:
    """Curvature [1/m] at the cross sections of a reference line given by segment headings.

    A CRG reference line is a polygon: heading_rad[i] is the heading of the segment from cross
    section i to i + 1 (n - 1 values for n sections), and the line turns only at the sections.
    Its curvature at section i is the heading change there over the chord: the mean heading of
    the k segments ahead minus that of the k behind, over k du, with k du = 0.5 m as in the
    OpenCRG C library (one segment when du >= 0.5 m: exactly d phi / du), fewer near the ends.
    The library takes the sine of that angle (its cross product of chords); the angle itself is
    d phi/du, and the two differ by (d phi)^2 / 6 relative (0.3 % at 0.14 rad). The end sections,
    with no segment on one side, take their neighbour's value. + = turning left (phi grows
    counter-clockwise, v is + to the left)."""
    headings = np.unwrap(np.asarray(heading_rad, dtype=float))
    sections = headings.size + 1
    if sections < 3:
        return np.zeros(sections)
    chord = max(1, math.floor(CURVATURE_CHORD_M / du_m + 1e-9))
    summed = np.concatenate([[0.0], np.cumsum(headings)])
    i = np.arange(1, sections - 1)
    k = np.minimum(chord, np.minimum(i, sections - 1 - i))
    ahead = (summed[i + k] - summed[i]) / k
    behind = (summed[i] - summed[i - k]) / k
    inner = (ahead - behind) / (k * du_m)
    return np.concatenate([inner[:1], inner, inner[-1:]])


def _checked_arguments(track_m: float, lane_offset_m: float, source: str) -> tuple[float, float]:
    """Refuse arguments no road can be read with, before the file is opened."""
    track_m, lane_offset_m = float(track_m), float(lane_offset_m)
    if not (math.isfinite(track_m) and track_m > 0):
        raise ProfileFileError(f"track must be a finite width > 0 m, got {track_m}")
    if not math.isfinite(lane_offset_m):
        raise ProfileFileError(f"lane offset must be a finite v [m], got {lane_offset_m}")
    if source not in CROSSFALL_SOURCES:
        raise ProfileFileError(f"crossfall_from must be one of {CROSSFALL_SOURCES}, got {source!r}")
    return track_m, lane_offset_m


def _checked_window(window_m: float) -> float:
    window_m = float(window_m)
    if not (math.isfinite(window_m) and window_m >= 0):
        raise ProfileFileError(f"crossfall window must be >= 0 m, got {window_m}")
    return window_m


# ----- the file before the library reads it ------------------------------------------------------
def _checked_header(path: Path) -> tuple[pycrg.CrgHeader, str]:
    """The parsed header and the data encoding, refusing what is no CRG file or a damaged one
    before the C loader reads it (which reads some damaged files without a word)."""
    if problem := _file_problem(path):
        raise ProfileFileError(f"{path}: {problem}")
    offset = _data_offset(path)
    try:
        header = pycrg.read_header(path)
    except (OSError, UnicodeDecodeError) as error:
        raise ProfileFileError(f"{path}: cannot read the CRG header ({error})") from error
    encoding = _encoding(path, header)
    _check_header_values(path, header)
    if encoding in BINARY_VALUE_BYTES:
        _check_binary_data(path, header, encoding, offset)
    return header, encoding


def _file_problem(path: Path) -> str | None:
    """Why path cannot be a CRG file, from its file system entry alone (a FIFO would block the
    reader, a device or a huge file would be read without end)."""
    try:
        info = path.stat()
    except (OSError, ValueError):
        return "no such file"
    if stat.S_ISDIR(info.st_mode):
        return "is a folder, not a CRG file"
    if not stat.S_ISREG(info.st_mode):
        return "is not a regular file; a CRG road surface is a .crg file"
    if info.st_size > MAX_CRG_BYTES:
        return (
            f"{info.st_size} bytes is more than a CRG file may have here, {MAX_CRG_BYTES} bytes"
            " (OpenCRG holds the grid in memory, pycrg copies it once more); cut the surface"
        )
    return None


def _data_offset(path: Path) -> int:
    """The byte offset of the data section, where the C loader starts it (_loader_data_start);
    every header line before it must be read as the loader reads it."""
    try:
        with path.open("rb") as handle:
            head = handle.read(MAX_CRG_HEADER_BYTES)
    except OSError as error:
        raise ProfileFileError(f"{path}: cannot read ({error.strerror or error})") from error
    separator = re.search(rb"(?m)^ *\$\$\$\$", head)
    if separator is None or b"\0" in head[: separator.start()]:
        raise ProfileFileError(f"{path}: {_no_header_end(head)}")
    offset = _loader_data_start(path, head)
    if offset is None:
        raise ProfileFileError(f"{path}: {_no_header_end(head)}")
    if not re.search(rb"(?mi)^ *\$KD_DEFINITION", head[:offset]):
        raise ProfileFileError(
            f"{path}: not an OpenCRG file: no $KD_DEFINITION section defines its data channels"
        )
    return offset


def _no_header_end(head: bytes) -> str:
    """Why the first MAX_CRG_HEADER_BYTES hold no '$$$$' line: a binary file, no CRG file, or a
    CRG header longer than is read here."""
    if b"\0" in head[:4096]:
        what = "binary bytes before any"
    elif len(head) == MAX_CRG_HEADER_BYTES and re.search(rb"(?mi)^ *\$(CT|ROAD_CRG)", head):
        return (
            f"its header (the text before the '$$$$' line) is longer than {MAX_CRG_HEADER_BYTES}"
            " bytes, the longest CRG header read here (the OpenCRG samples' are 4-10 kB);"
            " shorten its comments"
        )
    else:
        what = "no"
    return (
        f"not an OpenCRG file: {what} '$$$$' line (the start of the data section) in its first"
        f" {MAX_CRG_HEADER_BYTES} bytes"
    )


def _loader_data_start(path: Path, head: bytes) -> int | None:
    """Where the C loader starts the data: after the first '$$$$' line outside any section
    (crgLoader.c parseFileHeader: the data starts only when setSection enters
    dFileSectionDataContent, which it does from dFileSectionNone alone; inside a section the
    section's table matches '$$$$' by its "$" entry, which only ends the section, as pycrg's
    read_header does). Each line is checked (_check_header_line) before it is interpreted, so
    the lines walked here are the loader's own; a '$$$$' line that ends a section is refused
    (a reader stopping at the first '$$$$' would take the header for shorter). None: the head
    holds no such line."""
    section, start, number = None, 0, 0
    while start < len(head):
        end = head.find(b"\n", start)
        end = len(head) if end < 0 else end + 1
        line, number = head[start:end], number + 1
        _check_header_line(path, number, line.rstrip(b"\n"))
        if section is None and _is_data_line(line):
            return _loader_line_end(head, start)
        section = _next_section(path, number, section, line)
        start = end
    return None


def _is_data_line(line: bytes) -> bool:
    """A line the loader's top-level table (sLoaderCallbacksCommon) takes for '$$$$'."""
    return line.lstrip(b" ").startswith(b"$$$$")


def _next_section(path: Path, number: int, section: str | None, line: bytes) -> str | None:
    """The section after this header line, as crgLoader.c parseFileHeader reads it: blank and
    '*' lines are comments (isComment), except in $CT; a '$' ends $CT and $ROAD_CRG_FILE only in
    column 1 (tagIsEndOfSection), any other section after leading blanks (scanTagsForCallback);
    at the top level a '$' line opens the section whose name it begins with."""
    text = line.rstrip(b"\r\n")
    tag = text.lstrip(b" ")
    if section != "$CT" and (not tag or tag.startswith(b"*")):
        return section
    if section is None:
        upper = tag.upper()
        return next((name for name in _LOADER_SECTIONS if upper.startswith(name.encode())), None)
    if not (text if section in ("$CT", "$ROAD_CRG_FILE") else tag).startswith(b"$"):
        return section
    if tag.startswith(b"$$$$"):
        raise ProfileFileError(
            f"{path}: line {number} of the header is a '$$$$' line inside its {section}"
            " section, which ends only that section for the OpenCRG loader (its data starts"
            " at a later '$$$$' line); end the section with a '$' line"
        )
    return None


def _loader_line_end(head: bytes, start: int) -> int:
    """The end of the loader's line from start: up to the first line end and every CR and LF
    byte after it, at most MAX_CRG_HEADER_LINE_BYTES (crgLoader.c getLineFromData). After the
    '$$$$' line this is the data's first byte: the CR and LF bytes the loader takes with it
    are not data to it."""
    end = _LOADER_LINE.match(head, start).end()
    return min(end, start + MAX_CRG_HEADER_LINE_BYTES)


def _check_header_line(path: Path, number: int, line: bytes) -> None:
    """Refuse a header line the C loader would read otherwise than pycrg's read_header, whose
    reading the checks here use: the loader reads at most MAX_CRG_HEADER_LINE_BYTES of a line
    at a time and takes the rest for a line of its own, it ends a line at a CR as at a LF, and
    its search for the line end stops at a NUL byte (crgLoader.c getLineFromData, strchr),
    where read_header splits at LF only."""
    content = line[:-1] if line.endswith(b"\r") else line
    if len(content) > MAX_CRG_HEADER_LINE_BYTES:
        raise ProfileFileError(
            f"{path}: line {number} of the header is {len(content)} bytes long, more than"
            f" the {MAX_CRG_HEADER_LINE_BYTES} the OpenCRG loader reads as one line (it"
            " would read the rest as a line of its own); wrap it"
        )
    if b"\r" in content:
        raise ProfileFileError(
            f"{path}: line {number} of the header holds a carriage return (CR) inside it,"
            " which the OpenCRG loader reads as a line end and pycrg's header reader does"
            " not; remove it"
        )
    if b"\0" in content:
        raise ProfileFileError(
            f"{path}: line {number} of the header holds a NUL byte, after which the OpenCRG"
            f" loader reads {MAX_CRG_HEADER_LINE_BYTES} bytes as one line whatever their line"
            " ends; remove it"
        )


def _encoding(path: Path, header: pycrg.CrgHeader) -> str:
    """The data format; a file without one is KRBI, as the specification says."""
    encoding = (header.data_format or "KRBI").upper()
    if encoding not in ENCODINGS:
        raise ProfileFileError(
            f"{path}: unknown data format '#:{header.data_format}'; OpenCRG knows"
            f" {', '.join(ENCODINGS)}"
        )
    return encoding


def _check_header_values(path: Path, header: pycrg.CrgHeader) -> None:
    """The header entries the loader takes on trust: an increment of 0 gives heights of inf."""
    road = header.road
    for key, value in road.items():
        if isinstance(value, float) and not math.isfinite(value):
            raise ProfileFileError(f"{path}: {key.upper()} = {value} is not a finite number")
    increment = road.get("reference_line_increment")
    if increment is None:
        raise ProfileFileError(
            f"{path}: no REFERENCE_LINE_INCREMENT in $ROAD_CRG, the one road parameter the"
            " OpenCRG specification makes mandatory"
        )
    for key in ("reference_line_increment", "long_section_v_increment"):
        value = road.get(key, 1.0)
        if not (isinstance(value, float) and math.isfinite(value) and value > 0):
            raise ProfileFileError(f"{path}: {key.upper()} = {value} must be a number > 0 m")
    start_u, end_u = road.get("reference_line_start_u", 0.0), road.get("reference_line_end_u")
    if isinstance(end_u, float) and not end_u > start_u:
        raise ProfileFileError(
            f"{path}: REFERENCE_LINE_END_U = {end_u:g} m must be beyond START_U = {start_u:g} m"
        )
    if isinstance(end_u, float):
        _check_u_range_size(path, end_u - start_u, road["reference_line_increment"])
    right, left = road.get("long_section_v_right"), road.get("long_section_v_left")
    if isinstance(right, float) and isinstance(left, float) and not right < left:
        raise ProfileFileError(
            f"{path}: LONG_SECTION_V_RIGHT = {right:g} m must be right of (less than)"
            f" LONG_SECTION_V_LEFT = {left:g} m"
        )
    if header.long_section_count < 2:
        raise ProfileFileError(
            f"{path}: {header.long_section_count} long section(s) in $KD_DEFINITION; a surface"
            " needs at least 2"
        )


def _check_u_range_size(path: Path, length_m: float, increment_m: float) -> None:
    """The header's u range within the longest road and its cross sections within the most
    samples a road may have (limits.py), before any count is made from them."""
    if length_m > MAX_ROAD_LENGTH_M:
        raise ProfileFileError(
            f"{path}: the header's u range of {length_m:g} m is beyond {MAX_ROAD_LENGTH_M:g} m,"
            " the longest road read"
        )
    if length_m / increment_m + 1 > MAX_SAMPLES:
        raise ProfileFileError(
            f"{path}: the header's u range of {length_m:g} m at REFERENCE_LINE_INCREMENT ="
            f" {increment_m:g} m is {length_m / increment_m + 1:.3g} cross sections, more than"
            f" the {MAX_SAMPLES} cross sections a road may have"
        )


def _header_cross_sections(header: pycrg.CrgHeader) -> int | None:
    """The number of cross sections the header's u range promises, when it gives one."""
    road = header.road
    start, end = road.get("reference_line_start_u", 0.0), road.get("reference_line_end_u")
    increment = road["reference_line_increment"]
    if not isinstance(end, float):
        return None
    steps = (end - start) / increment
    return round(steps) + 1 if abs(steps - round(steps)) <= 1e-6 * max(1.0, steps) else None


def _data_channels(header: pycrg.CrgHeader) -> int:
    """Stored channels per cross section: every D: channel (the U: channel is virtual)."""
    return sum(1 for channel in header.channels if channel.kind == "D")


def _check_binary_data(path: Path, header: pycrg.CrgHeader, encoding: str, offset: int) -> None:
    """A binary data section must be whole 80-byte records, as many as the header promises,
    padded with NaN. A line-end conversion (which the upstream crg-bin/belgian_block.crg went
    through) or a cut file breaks this, and the C loader then reads the shifted bytes as heights
    of up to 1e38 m."""
    size = path.stat().st_size - offset
    if size % RECORD_BYTES:
        raise ProfileFileError(
            f"{path}: its {encoding} data section is {size} bytes, not whole {RECORD_BYTES}-byte"
            " records: the binary data is damaged (for example by a line-end conversion that"
            " took it for text) or cut short"
        )
    sections = _header_cross_sections(header)
    if sections is None:
        return
    value_bytes = BINARY_VALUE_BYTES[encoding]
    values = sections * _data_channels(header)
    needed = -(-values * value_bytes // RECORD_BYTES) * RECORD_BYTES
    if size != needed:
        raise ProfileFileError(
            f"{path}: its {encoding} data section is {size} bytes where the header's"
            f" {sections} cross sections of {_data_channels(header)} channels need {needed}:"
            " the file is cut short or damaged"
        )
    _check_padding(path, offset + values * value_bytes, needed - values * value_bytes, encoding)


def _check_padding(path: Path, start: int, length: int, encoding: str) -> None:
    """The bytes after the last value must be NaN (spec 3.4.7)."""
    if not length:
        return
    with path.open("rb") as handle:
        handle.seek(start)
        tail = np.frombuffer(handle.read(length), dtype=">f4" if encoding == "KRBI" else ">f8")
    if not np.all(np.isnan(tail)):
        raise ProfileFileError(
            f"{path}: the last {encoding} record is not padded with NaN after the last value:"
            " the binary data is damaged"
        )


# ----- the library ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _StoredGrid:
    """The grid as the file stores it, before the modifiers fill its NaN: where it has no
    height, and where its height is no road's, per (cross section, long section)."""

    u_m: np.ndarray
    missing: np.ndarray
    absurd: np.ndarray


@contextlib.contextmanager
def _library_messages() -> Iterator[list[str]]:
    """The OpenCRG library's messages while it works, collected: pycrg hands them to the logging
    module, which printed its warnings on stderr, 7-196 lines a run. read_crg keeps them in the
    road's metadata; a failure's own are in pycrg's exception, and so in the one error line."""
    messages: list[str] = []

    def collect(level: int, text: str) -> None:
        if level <= pycrg.MSG_LEVEL_WARN and text.strip():
            messages.append(" ".join(text.split()))

    pycrg.set_message_callback(collect)
    try:
        yield messages
    finally:
        pycrg.clear_message_callback()


@contextlib.contextmanager
def _loaded(path: Path) -> Iterator[tuple[pycrg.DataSet, _StoredGrid, list[str]]]:
    """The data set with the file's modifiers applied (or OpenCRG's defaults), the stored
    grid's holes (they must be seen where they are, before OpenCRG fills them) and the
    library's messages."""
    with _library_messages() as messages:
        try:
            dataset = pycrg.DataSet.open(path, apply_modifiers=False)
        except pycrg.OpenCRGError as error:
            raise ProfileFileError(f"{path}: OpenCRG cannot load it: {_one_line(error)}") from None
        except OSError as error:
            raise ProfileFileError(f"{path}: cannot read ({error.strerror or error})") from error
        try:
            stored = _stored_grid(path, dataset.grid())
            try:
                dataset.modifiers_apply()
            except pycrg.OpenCRGError as error:
                raise ProfileFileError(
                    f"{path}: its modifiers cannot be applied: {_one_line(error)}"
                ) from None
            yield dataset, stored, messages
        finally:
            dataset.close()


def _one_line(error: Exception) -> str:
    """A library message on one line: OpenCRG's run over several."""
    return " ".join(str(error).split())


def _stored_grid(path: Path, raw: pycrg.CrgGrid) -> _StoredGrid:
    """Where the stored grid has no height and an absurd one; an infinite height anywhere is
    refused: CRG marks a missing height with NaN, and OpenCRG's interpolation carries an
    infinite one into the heights beside it as NaN."""
    infinite = np.isinf(raw.z)
    if infinite.any():
        row, column = (int(k) for k in np.argwhere(infinite)[0])
        raise ProfileFileError(
            f"{path}: the grid height at u = {raw.u[row]:g} m, v = {raw.v[column]:g} m is"
            f" infinite ({raw.z[row, column]}), {int(infinite.sum())} such value(s): not a road"
            " height (CRG marks a missing one with NaN); a damaged file?"
        )
    return _StoredGrid(
        np.asarray(raw.u, dtype=float), np.isnan(raw.z), np.abs(raw.z) > MAX_ROAD_HEIGHT_M
    )


def _reference_line(
    path: Path, header: pycrg.CrgHeader, dataset: pycrg.DataSet, grid: pycrg.CrgGrid
) -> ReferenceLine:
    """The reference line after the modifiers, checked against the header's u range."""
    du = float(dataset.increments()[0])
    if not (math.isfinite(du) and du > 0) or grid.u.size < 2:
        raise ProfileFileError(f"{path}: the data gives no u increment > 0 (got {du})")
    _check_u_range(path, header, grid)
    for name, values in (("heading", grid.phi), ("elevation", grid.ref_z), ("banking", grid.bank)):
        if not np.all(np.isfinite(values)):
            k = int(np.argmax(~np.isfinite(values)))
            raise ProfileFileError(
                f"{path}: the reference line's {name} is {values[k]} at u = {grid.u[k]:g} m"
            )
    segments = np.asarray(grid.phi[1:], dtype=float)
    return ReferenceLine(
        u_m=np.asarray(grid.u, dtype=float),
        increment_m=du,
        heading_rad=np.unwrap(np.concatenate([segments, segments[-1:]])),
        curvature_1_m=vertex_curvature(segments, du),
        elevation_m=np.asarray(grid.ref_z, dtype=float),
        banking=np.asarray(grid.bank, dtype=float),
        has_banking=_has_banking(header),
    )


def _check_u_range(path: Path, header: pycrg.CrgHeader, grid: pycrg.CrgGrid) -> None:
    """A text data section with rows missing or extra is read as a shorter or longer road
    without a word; the header's u range says how long it is."""
    sections = _header_cross_sections(header)
    if sections is not None and sections != grid.u.size:
        end = header.road["reference_line_end_u"]
        raise ProfileFileError(
            f"{path}: its data section holds {grid.u.size} cross sections where the header's u"
            f" range (to REFERENCE_LINE_END_U = {end:g} m) needs {sections}: rows are missing or"
            " extra"
        )
    if header.long_section_count != grid.v.size:
        raise ProfileFileError(
            f"{path}: {grid.v.size} long sections read where $KD_DEFINITION defines"
            f" {header.long_section_count}"
        )


def _has_banking(header: pycrg.CrgHeader) -> bool:
    """Whether the file defines a banking: a banking channel, or a non-zero banking in the
    header. A zero start/end banking alone is what crg_write puts into every file."""
    channel = any("banking" in c.name.lower() for c in header.channels if c.kind == "D")
    values = (header.road.get(f"reference_line_{end}_b", 0.0) for end in ("start", "end"))
    return channel or any(isinstance(b, float) and b != 0.0 for b in values)


def _wheel_paths(
    path: Path, v: np.ndarray, lane_offset_m: float, track_m: float
) -> tuple[float, float]:
    """(v_right, v_left) [m], refused if either leaves the surface."""
    v_min, v_max = float(v[0]), float(v[-1])
    right, left = lane_offset_m - track_m / 2, lane_offset_m + track_m / 2
    if right < v_min - _V_TOLERANCE_M or left > v_max + _V_TOLERANCE_M:
        raise ProfileFileError(
            f"{path}: the wheel paths at v = {right:g} and {left:g} m (lane offset"
            f" {lane_offset_m:g} m, track {track_m:g} m) leave the surface, which spans"
            f" v = {v_min:g} to {v_max:g} m (+ = left)"
        )
    return right, left


def _band_columns(v: np.ndarray, wheel_v: tuple[float, float]) -> slice:
    """The long sections the heights between the wheel paths are interpolated from."""
    first = int(np.searchsorted(v, wheel_v[0] + _V_TOLERANCE_M, side="right")) - 1
    last = int(np.searchsorted(v, wheel_v[1] - _V_TOLERANCE_M, side="left"))
    return slice(max(first, 0), min(last, v.size - 1) + 1)


def _check_band(
    path: Path, stored: _StoredGrid, v: np.ndarray, wheel_v: tuple[float, float]
) -> None:
    """No NaN and no absurd height in the grid as stored, where the wheel paths and the cross
    slope samples run: OpenCRG fills NaN with a neighbour's height, which no road has."""
    columns = _band_columns(v, wheel_v)
    where = f"where the wheel paths run (v = {wheel_v[0]:g} to {wheel_v[1]:g} m)"
    holes = stored.missing[:, columns]
    if holes.any():
        row, column = (int(k) for k in np.argwhere(holes)[0])
        raise ProfileFileError(
            f"{path}: the grid has no height (NaN) at u = {stored.u_m[row]:g} m, v ="
            f" {v[columns][column]:g} m, {where}; {int(holes.sum())} such value(s). CRG allows"
            " NaN, but OpenCRG would fill them with a neighbour's height: choose a lane offset"
            " clear of them"
        )
    absurd = stored.absurd[:, columns]
    if absurd.any():
        row, column = (int(k) for k in np.argwhere(absurd)[0])
        raise ProfileFileError(
            f"{path}: a grid height at u = {stored.u_m[row]:g} m, v = {v[columns][column]:g} m"
            f" is beyond +-{MAX_ROAD_HEIGHT_M:g} m, {where}: not a road height in metres (a"
            " damaged file?)"
        )


def _stations(path: Path, line: ReferenceLine, spacing_m: float | None) -> np.ndarray:
    """x of the stations [m] from the start of the surface: every spacing_m, by default at the
    file's cross sections."""
    length = float(line.u_m[-1] - line.u_m[0])
    if spacing_m is None:
        return line.increment_m * np.arange(line.u_m.size)
    spacing = float(spacing_m)
    if not (math.isfinite(spacing) and 0 < spacing <= length):
        raise ProfileFileError(
            f"{path}: spacing must be > 0 m and at most the surface's length, {length:g} m;"
            f" got {spacing_m}"
        )
    steps = math.floor(length / spacing + 1e-9)
    if steps + 1 > MAX_SAMPLES:
        raise ProfileFileError(
            f"{path}: {steps + 1} stations at {spacing:g} m are more than the {MAX_SAMPLES}"
            " a road may have"
        )
    return spacing * np.arange(steps + 1)


def _crossfall_source(requested: str, line: ReferenceLine) -> str:
    if requested != "auto":
        return requested
    return "banking" if line.has_banking else "surface"


@dataclass(frozen=True)
class _Surface:
    left: np.ndarray
    right: np.ndarray
    slope: np.ndarray  # the crossfall plane's dz/dv [1]
    samples: int  # lateral samples of the surface fit (0: the file's banking)


def _surface(
    path: Path,
    dataset: pycrg.DataSet,
    line: ReferenceLine,
    u: np.ndarray,
    v: np.ndarray,
    wheel_v: tuple[float, float],
    source: str,
    window_m: float,
) -> _Surface:
    """Heights of the wheel paths above the crossfall plane, and the plane's lateral slope."""
    contact = dataset.create_contact_point()
    try:
        right_z = contact.uv_to_z_many(u, wheel_v[0])
        left_z = contact.uv_to_z_many(u, wheel_v[1])
        samples = 0
        if source == "banking":
            slope = np.interp(u, line.u_m, line.banking)
        else:
            samples = _surface_samples(v, wheel_v)
            slope = _surface_slope(contact, u, np.linspace(*wheel_v, samples))
            slope = _moving_average(slope, _step(u), window_m)
    finally:
        contact.close()
    elevation = np.interp(u, line.u_m, line.elevation_m)
    left = left_z - elevation - slope * wheel_v[1]
    right = right_z - elevation - slope * wheel_v[0]
    _check_heights(path, u, left, right)
    return _Surface(left + 0.0, right + 0.0, slope, samples)


def _step(u: np.ndarray) -> float:
    return float(u[1] - u[0]) if u.size > 1 else 1.0


def _surface_samples(v: np.ndarray, wheel_v: tuple[float, float]) -> int:
    """Lateral samples for the fit: the grid's own v spacing, within 9..41."""
    spacing = float(np.min(np.diff(v)))
    count = round((wheel_v[1] - wheel_v[0]) / spacing) + 1
    return int(min(max(count, SURFACE_SAMPLES_MIN), SURFACE_SAMPLES_MAX))


def _surface_slope(contact: pycrg.ContactPoint, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Least-squares dz/dv of the surface (banking included) across v at each u, a chunk of
    stations at a time to bound the memory."""
    centred = v - v.mean()
    weights = centred / np.sum(centred**2)
    slope = np.empty(u.size)
    for start in range(0, u.size, STATIONS_PER_CHUNK):
        part = u[start : start + STATIONS_PER_CHUNK]
        z = contact.uv_to_z_many(part[:, None], v[None, :])
        slope[start : start + part.size] = (z - z.mean(axis=1, keepdims=True)) @ weights
    return slope


def _moving_average(values: np.ndarray, spacing_m: float, window_m: float) -> np.ndarray:
    """Centred moving average over window_m [m] (an odd number of stations), shorter at the
    ends; window 0 leaves the values as they are."""
    half = int(round(window_m / spacing_m / 2))
    if half < 1:
        return values
    summed = np.concatenate([[0.0], np.cumsum(values)])
    k = np.arange(values.size)
    low, high = np.maximum(k - half, 0), np.minimum(k + half + 1, values.size)
    return (summed[high] - summed[low]) / (high - low)


def _check_heights(path: Path, u: np.ndarray, left: np.ndarray, right: np.ndarray) -> None:
    for name, track in (("left", left), ("right", right)):
        bad = ~(np.abs(track) <= MAX_ROAD_HEIGHT_M)
        if bad.any():
            k = int(np.argmax(bad))
            raise ProfileFileError(
                f"{path}: the {name} wheel path's height is {track[k]:.6g} m at u = {u[k]:g} m:"
                f" not a finite road height within +-{MAX_ROAD_HEIGHT_M:g} m"
            )


def _path_curvature(
    path: Path, line: ReferenceLine, u: np.ndarray, lane_offset_m: float
) -> tuple[np.ndarray, float]:
    """The path's curvature at the stations, kappa / (1 - v kappa), and the largest |v kappa|
    (how much longer the path is than u there)."""
    kappa = np.interp(u, line.u_m, line.curvature_1_m)
    shrink = 1.0 - lane_offset_m * kappa
    if np.any(shrink <= 0):
        k = int(np.argmax(shrink <= 0))
        raise GeometryError(
            f"{path}: the lane offset {lane_offset_m:g} m puts the path at or beyond the"
            f" reference line's centre of curvature (radius {1 / kappa[k]:.4g} m) at"
            f" u = {u[k]:g} m"
        )
    return kappa / shrink + 0.0, float(np.max(np.abs(lane_offset_m * kappa)))


def _check_limits(
    path: Path, u: np.ndarray, u_start: float, crossfall: np.ndarray, curvature: np.ndarray
) -> None:
    """Crossfall and curvature the vehicle models are made for (geometry.py), refused naming
    the station in the file's u and in x."""
    limits = (
        ("crossfall", crossfall, MAX_ABS_CROSSFALL, "", "15 %, the models' small-angle range"),
        ("path curvature", curvature, MAX_ABS_CURVATURE_1_M, " 1/m", "1/10 m, a 10 m radius"),
    )
    for name, values, limit, unit, meaning in limits:
        over = np.abs(values) > limit
        if over.any():
            k = int(np.argmax(over))
            raise GeometryError(
                f"{path}: {name} {values[k]:.4g}{unit} at u = {u[k]:g} m (x = {u[k] - u_start:g}"
                f" m) is beyond +-{limit:g} ({meaning}); {int(over.sum())} station(s) beyond"
            )


def _grade(x: np.ndarray, height: np.ndarray) -> float:
    """Least-squares slope of a height along x [1]: a grade left in the grid."""
    return float(np.polyfit(x, height, 1)[0]) if x.size > 1 else 0.0


def _metadata(
    path: Path,
    header: pycrg.CrgHeader,
    encoding: str,
    line: ReferenceLine,
    u_range: tuple[float, float],
    v_range: tuple[float, float],
    track_m: float,
    lane_offset_m: float,
    x: np.ndarray,
    source: str,
) -> dict:
    """What was read, JSON-ready."""
    road = header.road
    written = {k: road[k] for k in sorted(road) if isinstance(road[k], float)}
    return {
        "source": "opencrg",
        "file": str(path),
        "encoding": encoding,
        "binary": encoding in BINARY_VALUE_BYTES,
        "u_range_m": list(u_range),
        "v_range_m": list(v_range),
        "u_increment_m": line.increment_m,
        "track_m": track_m,
        "lane_offset_m": lane_offset_m,
        "spacing_m": float(x[1] - x[0]),
        "crossfall_from": source,
        "reference_line": {
            "heading_start_rad": float(line.heading_rad[0]),
            "heading_change_rad": float(line.heading_rad[-1] - line.heading_rad[0]),
            "max_abs_curvature_1_m": float(np.max(np.abs(line.curvature_1_m))),
            "elevation_change_m": float(line.elevation_m[-1] - line.elevation_m[0]),
            "banking_range": [float(line.banking.min()), float(line.banking.max())],
            "has_banking": line.has_banking,
        },
        "header": written,
        "comment": header.comment.strip().splitlines()[:3],
    }


def _profile_metadata(path: Path, metadata: dict, x: np.ndarray) -> dict:
    return {
        "source": "opencrg",
        "file": str(path),
        "length_m": float(x[-1]),
        "spacing_m": metadata["spacing_m"],
        "track_spacing_m": metadata["track_m"],
        "lane_offset_m": metadata["lane_offset_m"],
        "crossfall_from": metadata["crossfall_from"],
        "opencrg": metadata,
    }


# ----- writing -----------------------------------------------------------------------------------
def write_crg(
    path: str | Path,
    profile: RoadProfile,
    geometry: RoadGeometry,
    track_m: float = 2.0,
    *,
    width_m: float | None = None,
    encoding: str = "KDBI",
    comment: Sequence[str] = (),
) -> Path:
    """Write a profile on its plan as an OpenCRG surface that read_crg reads back.

    One cross section per profile station, u = x. The reference line's heading is the integral
    of the geometry's curvature (starting at 0 rad), its banking -crossfall (a banking channel,
    so that read_crg takes the crossfall from it), no slope. Long sections at v = -width/2,
    -track/2, 0, +track/2, +width/2 (width default track + 1 m): the right and left heights at
    -+track/2, linear in v between them and constant beyond. KDBI (binary, double) keeps the
    heading and banking in double precision (OpenCRG holds the grid in single precision
    whatever the file has). The file has an empty modifier section, so readers keep it where
    it is. Written atomically; pycrg.write refuses what the OpenCRG check would.
    """
    path = Path(path)
    x, left, right = (np.asarray(a, dtype=float) for a in (profile.x, profile.left, profile.right))
    du = _uniform_spacing(path, x, left, right)
    crossfall, curvature = geometry.at(x)
    v = _columns(track_m, width_m)
    z = _grid_across(v, left, right, track_m)
    headings = _headings(curvature, du)
    lines = _comment_lines(profile, track_m, comment)

    def write(target: Path) -> None:
        with _library_messages():
            pycrg.write(
                target,
                z,
                du,
                v,
                headings,
                u0=float(x[0]),
                banking=-crossfall + 0.0,
                fmt=encoding,
                comment=lines,
                mods={},
            )

    _write_atomically(path, write)
    return path


def _uniform_spacing(path: Path, x: np.ndarray, left: np.ndarray, right: np.ndarray) -> float:
    """The profile's station spacing; a CRG surface has one u increment."""
    if x.size < 2 or not (x.size == left.size == right.size):
        raise ProfileFileError(f"{path}: a profile of at least 2 stations with 2 heights each")
    for name, values in (("x", x), ("left", left), ("right", right)):
        if not np.all(np.isfinite(values)):
            raise ProfileFileError(f"{path}: the profile's {name} is not finite everywhere")
    du = (x[-1] - x[0]) / (x.size - 1)
    if not du > 0 or np.max(np.abs(np.diff(x) - du)) > 1e-6 * du:
        raise ProfileFileError(
            f"{path}: a CRG surface needs uniformly spaced stations; the profile's steps range"
            f" from {np.min(np.diff(x)):g} to {np.max(np.diff(x)):g} m"
        )
    return float(du)


def _columns(track_m: float, width_m: float | None) -> np.ndarray:
    """v of the long sections [m]: the road's edges, the two wheel paths and the centre."""
    track = float(track_m)
    width = track + 1.0 if width_m is None else float(width_m)
    if not (math.isfinite(track) and track > 0 and math.isfinite(width) and width > track):
        raise ProfileFileError(
            f"track must be > 0 m and the width more than the track; got track {track_m} m,"
            f" width {width_m} m"
        )
    return np.array([-width / 2, -track / 2, 0.0, track / 2, width / 2])


def _grid_across(v: np.ndarray, left: np.ndarray, right: np.ndarray, track_m: float) -> np.ndarray:
    """Heights (nu, nv): linear in v between the tracks, the tracks' own beyond them."""
    weight = np.clip((v + track_m / 2) / track_m, 0.0, 1.0)
    return right[:, None] + (left - right)[:, None] * weight[None, :]


def _headings(curvature: np.ndarray, du_m: float) -> np.ndarray:
    """Segment headings [rad] whose vertex curvature (vertex_curvature) is the given one: the
    heading turns by kappa_i du at section i, from 0 on the first segment."""
    turns = np.concatenate([[0.0], curvature[1:-1] * du_m])
    return np.cumsum(turns)


def _comment_lines(profile: RoadProfile, track_m: float, extra: Sequence[str]) -> list[str]:
    """The $CT text: what the surface is, and the profile's metadata, in 72-byte lines."""
    lines = [
        "dual-track road profile written by harness.road.opencrg.write_crg",
        f"left wheel path at v = +{track_m / 2:g} m, right at v = -{track_m / 2:g} m",
        "heading = integral of the curvature; banking = -crossfall (+ = left lower)",
        *extra,
    ]
    for key in sorted(profile.metadata):
        value = profile.metadata[key]
        if isinstance(value, (str, int, float, bool)):
            lines.append(f"{key} = {value}")
    return [line.replace("$", "S")[:72] for line in lines]


def _write_atomically(path: Path, write: Callable[[Path], None]) -> None:
    """Write through a temporary file beside path, renamed into place: a reader sees the old
    file or the new one, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(temporary)
        os.replace(temporary, path)
    except ValueError as error:
        raise ProfileFileError(f"{path}: cannot write it as CRG: {error}") from error
    except OSError as error:
        raise ProfileFileError(f"{path}: cannot write ({error.strerror or error})") from error
    finally:
        temporary.unlink(missing_ok=True)


# ----- a demonstration road ------------------------------------------------------------------
#: The demo road's plan after a straight lead: (length [m], curvature at its end [1/m],
#: crossfall at its end [1]), each piece linear in x from the previous end (a clothoid where the
#: curvature changes), then a straight to the road's end. Crossfall + = left side lower: the
#: normal 2 % falls to the left (the outer lane's shoulder under left-hand traffic). Into the
#: right-hand curve (R 400 m) it is adverse, falling away from the curve's centre, and is turned
#: through 0 to 6 % falling to the right; into the left-hand curve (R 300 m) it grows to 6 %.
NORMAL_CROSSFALL, SUPERELEVATION = 0.02, 0.06
DEMO_PLAN = (
    (200.0, 0.0, NORMAL_CROSSFALL),
    (80.0, -1 / 400, -SUPERELEVATION),
    (250.0, -1 / 400, -SUPERELEVATION),
    (80.0, 0.0, NORMAL_CROSSFALL),
    (150.0, 0.0, NORMAL_CROSSFALL),
    (60.0, 1 / 300, SUPERELEVATION),
    (200.0, 1 / 300, SUPERELEVATION),
    (60.0, 0.0, NORMAL_CROSSFALL),
)
DEMO_PLAN_LENGTH_M = sum(piece[0] for piece in DEMO_PLAN)


def generated_curved_road(
    iri: float = 2.0, seed: int = 0, length_m: float = 1500.0, spacing_m: float = 0.01
) -> tuple[RoadProfile, RoadGeometry]:
    """An ISO 8608 dual-track road (harness.road.generator, its 50 m lead-in included) along
    DEMO_PLAN: straights, a right-hand and a left-hand curve with clothoid transitions, and the
    superelevation turning from the normal 2 % to 6 % into each. For write_crg."""
    if not length_m >= DEMO_PLAN_LENGTH_M:
        raise GeometryError(f"the demo plan is {DEMO_PLAN_LENGTH_M:g} m long, got {length_m} m")
    profile = generate(RoadSpec(iri=iri, seed=seed, length_m=length_m, spacing_m=spacing_m))
    x, curvature, crossfall = [float(profile.x[0]), 0.0], [0.0, 0.0], [NORMAL_CROSSFALL] * 2
    for length, kappa, fall in DEMO_PLAN:
        x.append(x[-1] + length)
        curvature.append(kappa)
        crossfall.append(fall)
    if length_m > x[-1]:
        x.append(length_m)
        curvature.append(0.0)
        crossfall.append(NORMAL_CROSSFALL)
    metadata = {"plan": [list(piece) for piece in DEMO_PLAN], "iri": iri, "seed": seed}
    geometry = RoadGeometry(
        np.array(x), np.array(crossfall), np.array(curvature), "generated curved road", metadata
    )
    return profile, geometry
