"""OpenCRG surfaces in and out (harness/road/opencrg.py), against the files' own definitions.

The samples are ASAM's (tests/data/opencrg/README.md). What each should give is read from the
files themselves here, by a small reader of the text (LRFI) format that shares nothing with
pycrg, and from physics; pyopencrg, a pure-Python reader, cross-checks what pycrg evaluates.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pycrg
import pyopencrg
import pytest
from helpers import run_harness

from harness.road.generator import RoadProfile
from harness.road.geometry import GeometryError, RoadGeometry
from harness.road.limits import MAX_CRG_HEADER_BYTES
from harness.road.opencrg import (
    CURVATURE_CHORD_M,
    DEMO_PLAN,
    generated_curved_road,
    read_crg,
    reference_line,
    write_crg,
)
from harness.road.profile_io import ProfileFileError, write_profile

DATA = Path(__file__).parent / "data" / "opencrg"
TEXT_SAMPLES = (
    "handmade_straight",
    "handmade_banked",
    "handmade_sloped",
    "handmade_curved",
    "handmade_circle",
    "handmade_curved_banked_sloped",
)
READABLE = (*TEXT_SAMPLES, "belgian_block")  # handmade_arc curves beyond 1/10 m: refused
#: LRFI numbers have 7 decimals and OpenCRG holds the grid in single precision (2e-9 at 0.03 m).
GRID_TOLERANCE_M = 1e-8


def sample(name: str) -> Path:
    return DATA / f"{name}.crg"


# ----- the files' own definition, read without OpenCRG ---------------------------------------
def text_crg(name: str) -> tuple[dict[str, float], dict[str, np.ndarray]]:
    """($ROAD_CRG entries, D: channels by name) of an LRFI file: 10-character fields, up to 8
    to a line, a row of all channels wrapped over lines, '*' fields NaN."""
    lines = sample(name).read_text(encoding="latin-1").splitlines()
    road, names, section = {}, [], ""
    for number, line in enumerate(lines):
        if line.startswith("$$$$"):
            data = lines[number + 1 :]
            break
        if line.startswith("$"):
            section = line.split()[0].upper()
            continue
        body = line.split("!")[0].strip()
        if section == "$ROAD_CRG" and "=" in body and not body.startswith("*"):
            key, value = body.split("=")
            road[key.strip().upper()] = float(value)
        elif section.startswith("$KD_DEF") and body.startswith("D:"):
            names.append(body[2:].split(",")[0].strip())
    fields = [line[i : i + 10] for line in data for i in range(0, len(line.rstrip()), 10)]
    values = np.array([math.nan if "*" in f else float(f) for f in fields])
    table = values.reshape(-1, len(names))
    return road, {name: table[:, k] for k, name in enumerate(names)}


def long_section(name: str, v_m: float) -> np.ndarray:
    """The file's long section at v [m]: 'at v = X' channels, or numbered ones equally spaced
    from LONG_SECTION_V_RIGHT."""
    road, channels = text_crg(name)
    for channel, values in channels.items():
        if channel.startswith("long section at v") and float(channel.split("=")[1]) == v_m:
            return values
        if channel.startswith("long section ") and channel.split()[-1].isdigit():
            k = int(channel.split()[-1]) - 1
            if road["LONG_SECTION_V_RIGHT"] + k * road["LONG_SECTION_V_INCREMENT"] == v_m:
                return values
    raise KeyError(f"{name} has no long section at v = {v_m}")


def vertex_curvature_of(headings_row: np.ndarray, du_m: float) -> np.ndarray:
    """Curvature at the cross sections of the file's phi column (row i: the heading of the
    segment from section i - 1 to i, row 0 unused): the turn at each inner section over du,
    the end sections taking their neighbour's (at du >= 0.5 m, one segment is the chord)."""
    segments = np.unwrap(headings_row[1:])
    inner = np.diff(segments) / du_m
    return np.concatenate([inner[:1], inner, inner[-1:]])


# ----- what each sample gives ----------------------------------------------------------------
@pytest.mark.parametrize("name", TEXT_SAMPLES)
def test_stations_span_the_files_u_range(name):
    road, channels = text_crg(name)
    crg = read_crg(sample(name))
    du = road["REFERENCE_LINE_INCREMENT"]
    length = road["REFERENCE_LINE_END_U"] - road["REFERENCE_LINE_START_U"]
    assert crg.encoding == "LRFI" and not crg.metadata["binary"]
    assert crg.u_range_m == (road["REFERENCE_LINE_START_U"], road["REFERENCE_LINE_END_U"])
    assert crg.v_range_m == (road["LONG_SECTION_V_RIGHT"], road["LONG_SECTION_V_LEFT"])
    rows = next(iter(channels.values())).size
    np.testing.assert_allclose(crg.profile.x, du * np.arange(rows), atol=1e-12)
    assert crg.profile.x[-1] == pytest.approx(length)
    np.testing.assert_array_equal(crg.geometry.x_m, crg.profile.x)
    assert crg.profile.metadata["length_m"] == pytest.approx(length)


@pytest.mark.parametrize("name", ("handmade_curved", "handmade_curved_banked_sloped"))
def test_curvature_is_the_turn_of_the_files_headings(name):
    road, channels = text_crg(name)
    crg = read_crg(sample(name))
    expected = vertex_curvature_of(channels["reference line phi"], road["REFERENCE_LINE_INCREMENT"])
    np.testing.assert_allclose(crg.geometry.curvature_1_m, expected, atol=1e-9)
    # the headings rise by 0.011 rad a metre to u = 11 m, then fall back: left, then right
    assert crg.geometry.curvature_1_m[1:11] == pytest.approx(np.full(10, 0.011))
    assert crg.geometry.curvature_1_m[12:22] == pytest.approx(np.full(10, -0.011))
    assert crg.geometry.at(10.0)[1] == pytest.approx(0.0110, abs=5e-5)  # the samples' README


def test_plus_v_is_left_and_positive_curvature_turns_left():
    """Against the C library's own placement of the surface in x/y: v = +1 m lies to the left
    of the direction of travel, and where the curvature read is > 0 the line turns left."""
    crg = read_crg(sample("handmade_curved"))
    u = crg.reference_line.u_m
    with pycrg.RoadSurface.open(sample("handmade_curved")) as surface:
        x, y = surface.uv_to_xy_many(u, np.zeros(u.size))
        x_left, y_left = surface.uv_to_xy_many(u, np.ones(u.size))
    ahead = np.column_stack([np.diff(x), np.diff(y)])
    side = np.column_stack([x_left - x, y_left - y])[:-1]
    assert np.all(ahead[:, 0] * side[:, 1] - ahead[:, 1] * side[:, 0] > 0)  # left of travel
    chord_heading = np.unwrap(np.arctan2(ahead[:, 1], ahead[:, 0]))
    turns = np.diff(chord_heading)  # at the inner sections
    kappa = crg.geometry.curvature_1_m[1:-1]
    turning = np.abs(kappa) > 1e-6
    assert np.all(np.sign(turns[turning]) == np.sign(kappa[turning]))


def test_circle_curvature_and_total_turn():
    """handmade_circle: headings 0.25 rad apart every 10 m (0.025 1/m, radius 40 m), once
    3.0 -> -3.0 rad (a turn of 2 pi - 6 rad); in all the turn from START_PHI to END_PHI."""
    road, channels = text_crg("handmade_circle")
    crg = read_crg(sample("handmade_circle"))
    du = road["REFERENCE_LINE_INCREMENT"]
    kappa = crg.geometry.curvature_1_m
    jump = int(np.argmax(kappa))
    assert crg.profile.x[jump] == 120.0
    assert kappa[jump] == pytest.approx((2 * math.pi - 6.0) / du, abs=1e-9)
    assert np.delete(kappa, jump) == pytest.approx(np.full(kappa.size - 1, 0.025), abs=1e-9)
    total = (road["REFERENCE_LINE_END_PHI"] - road["REFERENCE_LINE_START_PHI"]) % (2 * math.pi)
    assert np.sum(kappa[1:-1]) * du == pytest.approx(total, abs=1e-9)
    assert crg.metadata["reference_line"]["heading_change_rad"] == pytest.approx(total)
    np.testing.assert_allclose(
        kappa, vertex_curvature_of(channels["reference line phi"], du), atol=1e-9
    )


def test_path_curvature_is_moved_to_the_lane():
    """A path 0.5 m left of the circle's reference line runs on a smaller radius:
    kappa / (1 - v kappa); the C library's own lateral curvature (uv_to_pk, the sine of the
    turn over the chord instead of the turn) agrees within (kappa du)^2 / 6."""
    crg = read_crg(sample("handmade_circle"), lane_offset_m=0.5)
    on_line = read_crg(sample("handmade_circle")).geometry.curvature_1_m
    np.testing.assert_allclose(crg.geometry.curvature_1_m, on_line / (1 - 0.5 * on_line))
    u = crg.reference_line.u_m[1:-1]
    with pycrg.RoadSurface.open(sample("handmade_circle")) as surface:
        _, library = surface.uv_to_pk_many(u + 2.5, np.full(u.size, 0.5))  # inside the cell
    ours = crg.geometry.curvature_1_m[1:-1]
    turn = on_line[1:-1] * 10.0
    assert np.all(np.abs(library - ours) <= ours * turn**2 / 6 * 1.1 + 1e-12)


def test_arc_turns_beyond_a_10_m_radius_and_is_refused():
    """handmade_arc: 0.125 rad every 4 m (radius 32 m), but its heading jumps from 1.0 to
    2.125 rad at u = 36 m: a turn of 1.125 rad within 4 m, a radius of 3.6 m."""
    road, channels = text_crg("handmade_arc")
    du = road["REFERENCE_LINE_INCREMENT"]
    line = reference_line(sample("handmade_arc"))
    kappa = line.curvature_1_m
    np.testing.assert_allclose(kappa, vertex_curvature_of(channels["reference line phi"], du))
    kink = int(np.argmax(kappa))
    assert line.u_m[kink] == 36.0 and kappa[kink] == pytest.approx(1.125 / 4)
    assert np.delete(kappa[:18], kink) == pytest.approx(np.full(17, 0.125 / 4))
    assert kappa[18:] == pytest.approx(np.zeros(5))  # straight from u = 72 m
    total = road["REFERENCE_LINE_END_PHI"] - road["REFERENCE_LINE_START_PHI"]
    assert np.sum(kappa[1:-1]) * du == pytest.approx(total)
    with pytest.raises(
        GeometryError, match=r"handmade_arc\.crg: path curvature 0\.2812 1/m at u = 36 m"
    ):
        read_crg(sample("handmade_arc"))


@pytest.mark.parametrize("name", ("handmade_banked", "handmade_curved_banked_sloped"))
def test_banked_crossfall_is_minus_the_files_banking(name):
    """Banking is dz/dv, + = left side higher (OpenCRG's crgEvalz: z += banking v); the
    vehicle models' crossfall is + = left side lower: crossfall = -banking. The heights are
    the file's grid at the wheel paths, the banking's tilt taken out."""
    _, channels = text_crg(name)
    crg = read_crg(sample(name))
    assert crg.crossfall_from == "banking"
    np.testing.assert_allclose(crg.geometry.crossfall, -channels["reference line banking"])
    assert crg.geometry.at(10.0)[0] == pytest.approx(-0.099)  # right side lower
    with pycrg.RoadSurface.open(sample(name)) as surface:  # the samples' README: 0.297 m
        rise = surface.uv_to_z(10.0, 1.5) - surface.uv_to_z(10.0, -1.5)
    assert rise == pytest.approx(0.297, abs=1e-6)
    np.testing.assert_allclose(crg.profile.left, long_section(name, 1.0), atol=GRID_TOLERANCE_M)
    np.testing.assert_allclose(crg.profile.right, long_section(name, -1.0), atol=GRID_TOLERANCE_M)


@pytest.mark.parametrize("name", ("handmade_sloped", "handmade_curved_banked_sloped"))
def test_grade_is_removed(name):
    """The reference line climbs 1.21 m (the integral of its slope channel) and the surface
    with it; the vehicle models have no grade, so the heights are the grid's, without it (the
    crossfall from the banking, so that no cross-slope fit changes the heights here)."""
    road, channels = text_crg(name)
    crg = read_crg(sample(name), crossfall_from="banking")
    climb = np.nansum(channels["reference line slope"][1:]) * road["REFERENCE_LINE_INCREMENT"]
    assert climb == pytest.approx(1.21)
    assert crg.metadata["reference_line"]["elevation_change_m"] == pytest.approx(climb)
    with pycrg.RoadSurface.open(sample(name)) as surface:
        absolute = surface.uv_to_z_many(crg.reference_line.u_m, 1.0)
    assert absolute[-1] - absolute[0] == pytest.approx(climb, abs=1e-6)
    np.testing.assert_allclose(crg.profile.left, long_section(name, 1.0), atol=GRID_TOLERANCE_M)
    np.testing.assert_allclose(crg.profile.right, long_section(name, -1.0), atol=GRID_TOLERANCE_M)
    assert np.max(np.abs(crg.profile.left)) < 0.05


@pytest.mark.parametrize("name", ("handmade_straight", "handmade_sloped", "handmade_curved"))
def test_without_banking_the_plane_is_fitted_through_the_reference_line(name):
    """No banking in these files: the cross slope is fitted to the surface. The plane passes
    through the reference line (v = 0), so whatever slope it has, the mean of the two heights
    is the mean of the file's grid at the wheel paths."""
    crg = read_crg(sample(name))
    assert crg.crossfall_from == "surface" and crg.metadata["crossfall_samples"] >= 9
    mean = (long_section(name, 1.0) + long_section(name, -1.0)) / 2
    np.testing.assert_allclose(
        (crg.profile.left + crg.profile.right) / 2, mean, atol=GRID_TOLERANCE_M
    )
    # a tilt between the tracks goes into the crossfall: left - right = grid difference + 2 b
    difference = long_section(name, 1.0) - long_section(name, -1.0)
    np.testing.assert_allclose(
        crg.profile.left - crg.profile.right,
        difference + 2.0 * crg.geometry.crossfall,
        atol=2 * GRID_TOLERANCE_M,
    )


def test_surface_fit_finds_the_tilt_of_a_tilted_plane(tmp_path):
    """A surface tilted by 4 % to the right (no banking channel) with the same roughness on
    every long section: the fit's crossfall is the tilt, the heights are the roughness."""
    du, v = 0.5, np.linspace(-1.5, 1.5, 7)
    u = du * np.arange(81)
    roughness = 0.01 * np.sin(2 * np.pi * u / 7.3)
    pycrg.write(tmp_path / "tilted.crg", roughness[:, None] - 0.04 * v[None, :], du, v, fmt="LDFI")
    crg = read_crg(tmp_path / "tilted.crg")
    assert crg.crossfall_from == "surface"
    np.testing.assert_allclose(crg.geometry.crossfall, 0.04, atol=1e-7)
    np.testing.assert_allclose(crg.profile.left, roughness, atol=1e-7)
    np.testing.assert_allclose(crg.profile.right, roughness, atol=1e-7)
    forced = read_crg(tmp_path / "tilted.crg", crossfall_from="banking")  # banking 0: the tilt
    np.testing.assert_allclose(forced.geometry.crossfall, 0.0)  # stays in the heights
    np.testing.assert_allclose(forced.profile.left - forced.profile.right, -0.08, atol=1e-7)


def test_spacing_interpolates_along_u():
    """At 0.25 m on a 1 m grid: the banking and the grid are linear between cross sections."""
    _, channels = text_crg("handmade_banked")
    crg = read_crg(sample("handmade_banked"), spacing_m=0.25)
    x = crg.profile.x
    assert x.size == 89 and x[-1] == 22.0 and crg.profile.spacing_m == 0.25
    u = np.arange(23.0)
    np.testing.assert_allclose(
        crg.geometry.crossfall, -np.interp(x, u, channels["reference line banking"])
    )
    np.testing.assert_allclose(
        crg.profile.left, np.interp(x, u, long_section("handmade_banked", 1.0)), atol=1e-8
    )


# ----- pycrg against pyopencrg ---------------------------------------------------------------
@pytest.mark.parametrize("name", READABLE)
def test_pycrg_and_pyopencrg_agree_at_the_wheel_paths(name):
    """The heights above the crossfall plane, evaluated by pyopencrg's own interpolation of
    the same file, with the plane's slope found the same way (the file's banking, or the
    least-squares slope over the samples the metadata names)."""
    crg = read_crg(sample(name))
    road = pyopencrg.read(sample(name))  # its own checks pass; no modifiers applied
    u = crg.u_range_m[0] + crg.profile.x
    v_right, v_left = (
        crg.metadata["lane_offset_m"] + np.array([-1, 1]) * crg.metadata["track_m"] / 2
    )
    if crg.crossfall_from == "banking":
        slope = np.interp(u, road.u, road.banking)
    else:
        v = np.linspace(v_right, v_left, crg.metadata["crossfall_samples"])
        surface = road.uv_to_z(u[:, None], v[None, :])
        slope = np.polyfit(v, surface.T, 1)[0]
    elevation = np.interp(u, road.u, road.zr)
    left = road.uv_to_z(u, v_left) - elevation - slope * v_left
    right = road.uv_to_z(u, v_right) - elevation - slope * v_right
    tolerance = 4 * np.spacing(np.float32(np.max(np.abs(left))))  # pycrg holds float32
    np.testing.assert_allclose(crg.profile.left, left, atol=tolerance)
    np.testing.assert_allclose(crg.profile.right, right, atol=tolerance)
    np.testing.assert_allclose(crg.geometry.crossfall, -slope, atol=1e-6)
    # pyopencrg's curvature: the cross product of its integrated points (the sine of the turn)
    if crg.reference_line.increment_m >= 2 * CURVATURE_CHORD_M:
        turn = crg.reference_line.curvature_1_m[1:-1] * crg.reference_line.increment_m
        np.testing.assert_allclose(
            road.curvature, np.sin(turn) / crg.reference_line.increment_m, atol=1e-7
        )


# ----- the binary, measured sample -----------------------------------------------------------
def test_belgian_block_binary_measured_surface():
    """10 m of measured belgian block at 1 cm, binary (KRBI), on a reference line curving to
    the right (its heading falls from START_PHI 2.653 to END_PHI 2.305 rad)."""
    header = pycrg.read_header(sample("belgian_block")).road
    crg = read_crg(sample("belgian_block"))
    assert crg.encoding == "KRBI" and crg.metadata["binary"]
    assert crg.u_range_m == (730.0, 740.0) and crg.v_range_m == (-1.7, 1.7)
    assert crg.profile.x.size == 1001 and crg.profile.spacing_m == pytest.approx(0.01)
    kappa = crg.geometry.curvature_1_m
    assert np.all(kappa < 0) and np.all((-kappa > 1 / 40) & (-kappa < 1 / 25))  # R 25-40 m
    turn = header["reference_line_end_phi"] - header["reference_line_start_phi"]
    assert np.trapezoid(kappa, crg.profile.x) == pytest.approx(turn, rel=0.01)
    assert crg.crossfall_from == "surface"  # its header banking is 0 (crg_write's default)
    assert np.all(np.abs(crg.geometry.crossfall) < 0.06)
    for track in (crg.profile.left, crg.profile.right):  # cobbles: cm, not mm or dm
        detrended = track - np.polyval(np.polyfit(crg.profile.x, track, 1), crg.profile.x)
        assert 0.005 < np.std(detrended) < 0.03
        assert np.ptp(detrended) < 0.15
    assert np.corrcoef(crg.profile.left, crg.profile.right)[0, 1] < 0.9  # two tracks, not one
    assert abs(crg.metadata["grid_grade"]) < 0.01


def test_belgian_block_holes_at_its_right_edge():
    """Its grid has no data (NaN) right of v = -1.37 m in places: a lane offset that puts the
    right wheel path there is refused, one that keeps it clear is read."""
    read_crg(sample("belgian_block"), lane_offset_m=-0.3)  # right wheel path at v = -1.3 m
    with pytest.raises(ProfileFileError, match=r"no height \(NaN\) at u = [\d.]+ m, v = -1\.4 m"):
        read_crg(sample("belgian_block"), lane_offset_m=-0.4)


def test_crossfall_window_keeps_the_short_waves_in_the_heights():
    per_station = read_crg(sample("belgian_block"))
    smoothed = read_crg(sample("belgian_block"), crossfall_window_m=1.0)
    assert np.std(smoothed.geometry.crossfall) < 0.8 * np.std(per_station.geometry.crossfall)
    assert np.mean(smoothed.geometry.crossfall) == pytest.approx(
        np.mean(per_station.geometry.crossfall), abs=1e-3
    )
    difference = smoothed.profile.left - smoothed.profile.right
    assert np.std(difference) > np.std(per_station.profile.left - per_station.profile.right)
    np.testing.assert_allclose(  # the plane passes through the reference line either way
        smoothed.profile.left + smoothed.profile.right,
        per_station.profile.left + per_station.profile.right,
        atol=1e-9,
    )


def line_end_converted(data: bytes) -> bytes:
    """A CRG file's binary data as the upstream crg-bin/belgian_block.crg has it: its CR LF
    byte pairs turned into LF and a newline appended, as a text conversion does."""
    start = data.index(b"\n", data.index(b"$$$$")) + 1
    return data[:start] + data[start:].replace(b"\r\n", b"\n") + b"\n"


def test_line_end_damaged_binary_is_refused(tmp_path):
    damaged = tmp_path / "belgian_block.crg"
    damaged.write_bytes(line_end_converted(sample("belgian_block").read_bytes()))
    try:  # the C loader alone either refuses it or reads the shifted bytes as heights
        with pycrg.DataSet.open(damaged) as dataset:
            assert np.nanmax(np.abs(dataset.grid().z)) > 1e3
    except pycrg.OpenCRGLoadError:
        pass
    with pytest.raises(ProfileFileError, match=r"1369435 bytes, not whole 80-byte records"):
        read_crg(damaged)


# ----- bad input: one clear error -------------------------------------------------------------
def edited(tmp_path: Path, name: str, old: str, new: str, count: int = 1) -> Path:
    text = sample(name).read_text(encoding="latin-1")
    assert text.count(old) >= count
    path = tmp_path / f"{name}_edited.crg"
    path.write_text(text.replace(old, new, count), encoding="latin-1")
    return path


STRAIGHT_ROW_5 = " 0.0111111 0.0000000 0.0000000 0.0111111 0.0000000 0.0000000 0.0111111"


def test_nan_hole_under_a_wheel_path(tmp_path):
    """handmade_straight's u = 5 m row with its v = -1 m value missing."""
    hole = STRAIGHT_ROW_5.replace(" 0.0000000", " *missing*", 1)
    path = edited(tmp_path, "handmade_straight", STRAIGHT_ROW_5, hole)
    with pycrg.DataSet.open(path):  # OpenCRG reads it, the hole filled silently
        pass
    with pytest.raises(
        ProfileFileError, match=r"_edited\.crg: the grid has no height \(NaN\) at u = 5 m, v = -1 m"
    ):
        read_crg(path)
    read_crg(path, lane_offset_m=0.5, track_m=1.0)  # wheel paths at v = 0 and 1 m: clear


def test_nan_hole_between_the_wheel_paths(tmp_path):
    """The cross-slope fit samples the surface between the tracks: a hole there counts too."""
    row = STRAIGHT_ROW_5[:30] + " *missing*" + STRAIGHT_ROW_5[40:]
    path = edited(tmp_path, "handmade_straight", STRAIGHT_ROW_5, row)
    with pytest.raises(ProfileFileError, match=r"at u = 5 m, v = 0 m"):
        read_crg(path)


def test_nan_at_the_files_own_border():
    """handmade_straight has no data at v = +-1.5 m at u = 7 and 8 m: a 3 m track runs there."""
    read_crg(sample("handmade_straight"))
    with pytest.raises(ProfileFileError, match=r"no height \(NaN\) at u = 7 m, v = -1\.5 m"):
        read_crg(sample("handmade_straight"), track_m=3.0)


def test_wheel_path_off_the_surface():
    with pytest.raises(
        ProfileFileError, match=r"leave the surface, which spans v = -1\.5 to 1\.5 m"
    ):
        read_crg(sample("handmade_straight"), lane_offset_m=1.0)


def test_curvature_beyond_a_10_m_radius(tmp_path):
    """A bend of radius 8 m from u = 10 m (headings turning 1/8 rad a metre after it)."""
    du, v = 1.0, np.linspace(-1.5, 1.5, 7)
    headings = np.concatenate([np.zeros(10), np.arange(1, 21) / 8.0])
    pycrg.write(tmp_path / "bend.crg", np.zeros((31, 7)), du, v, headings, fmt="LDFI")
    with pytest.raises(
        GeometryError, match=r"bend\.crg: path curvature 0\.125 1/m at u = 10 m \(x = 10 m\)"
    ):
        read_crg(tmp_path / "bend.crg")
    line = reference_line(tmp_path / "bend.crg")
    assert line.curvature_1_m[10] == pytest.approx(0.125) and line.curvature_1_m[5] == 0.0


def test_crossfall_beyond_15_percent(tmp_path):
    banking = np.where(np.arange(31) >= 5, 0.2, 0.0)  # left side 20 % higher from u = 5 m
    v = np.linspace(-1.5, 1.5, 7)
    pycrg.write(tmp_path / "steep.crg", np.zeros((31, 7)), 1.0, v, banking=banking, fmt="LDFI")
    with pytest.raises(GeometryError, match=r"steep\.crg: crossfall -0\.2 at u = 5 m"):
        read_crg(tmp_path / "steep.crg")


def test_not_a_crg_file(tmp_path):
    profile = RoadProfile(np.arange(3.0), np.zeros(3), np.zeros(3))
    csv = write_profile(profile, tmp_path / "road.csv")
    noise = tmp_path / "noise.crg"
    noise.write_bytes(np.random.default_rng(0).bytes(4096))
    empty = tmp_path / "empty.crg"
    empty.write_bytes(b"")
    for path in (csv, noise, empty):
        with pytest.raises(ProfileFileError, match=rf"{path.name}: not an OpenCRG file"):
            read_crg(path)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ProfileFileError, match=r"nothing\.crg: no such file"):
        read_crg(tmp_path / "nothing.crg")
    with pytest.raises(ProfileFileError, match="is a folder"):
        read_crg(tmp_path)


def test_text_data_with_rows_missing(tmp_path):
    """OpenCRG reads a cut text file as a shorter road; the header says how long it is."""
    text = sample("handmade_straight").read_text(encoding="latin-1").splitlines(keepends=True)
    path = tmp_path / "cut.crg"
    path.write_text("".join(text[:-5]), encoding="latin-1")
    with pytest.raises(
        ProfileFileError, match=r"cut\.crg: its data section holds 18 cross sections"
    ):
        read_crg(path)


def test_binary_data_cut_short(tmp_path):
    data = sample("belgian_block").read_bytes()
    start = data.index(b"\n", data.index(b"$$$$")) + 1
    path = tmp_path / "cut.crg"
    path.write_bytes(data[: start + 80 * 1000])  # whole records, too few
    with pytest.raises(ProfileFileError, match=r"80000 bytes where the header's 1001 cross"):
        read_crg(path)


def test_zero_increment_in_the_header(tmp_path):
    """OpenCRG evaluates such a file to heights of inf."""
    path = edited(
        tmp_path,
        "handmade_straight",
        "REFERENCE_LINE_INCREMENT = 1.0",
        "REFERENCE_LINE_INCREMENT = 0",
    )
    with pytest.raises(ProfileFileError, match=r"REFERENCE_LINE_INCREMENT = 0\.0 must be"):
        read_crg(path)


# ----- one header reading, and the library's noise (issue 25, items 9 and 16) ---------------------
INCREMENT = "REFERENCE_LINE_INCREMENT = 1.0\n"


def with_header_line(tmp_path: Path, line: str, name: str = "split.crg") -> tuple[Path, int]:
    """handmade_straight (u increment 1.0) with one more header line after its increment;
    (the file, that line's number)."""
    text = sample("handmade_straight").read_text(encoding="latin-1")
    number = text[: text.index(INCREMENT)].count("\n") + 2
    path = tmp_path / name
    path.write_bytes(text.replace(INCREMENT, INCREMENT + line, 1).encode("latin-1"))
    return path, number


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("END_U     = 22.0", "END_U     = 1e400", "REFERENCE_LINE_END_U = inf is not a finite"),
        ("END_U     = 22.0", "END_U     = 1e300", "beyond 100000 m"),
        ("INCREMENT = 1.0", "INCREMENT = 1e-9", "more than the 10000000 cross sections"),
    ],
)
def test_an_implausible_u_range_is_refused(tmp_path, old, new, message):
    """An end of 1e400 (inf) or an increment that makes the range uncountable was an internal
    error (OverflowError); 1e300 m printed a 300-digit number of cross sections."""
    path = edited(tmp_path, "handmade_straight", old, new)
    with pytest.raises(ProfileFileError) as error:
        read_crg(path)
    assert "\n" not in str(error.value) and len(str(error.value)) < 400, str(error.value)
    assert message in str(error.value)


def test_a_header_line_the_loader_would_split_is_refused(tmp_path):
    """The C loader reads header lines in pieces of 1023 bytes: a '*' comment padded to 1023
    characters and an increment of 0.5 on the same line were a comment to the checks and an
    increment to the loader (drive exited 0 with dlc_fl 0.297 against 0.118)."""
    padded = "*" + "-" * 1022
    path, number = with_header_line(tmp_path, padded + "REFERENCE_LINE_INCREMENT = 0.5\n")
    with pytest.raises(ProfileFileError) as error:
        read_crg(path)
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"{path}: line {number} "), message
    assert "1023" in message and "OpenCRG" in message, message
    done = run_harness("drive", "--road", str(path), "--out", str(tmp_path / "row.csv"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [f"error: {message}"], done.stderr
    assert not (tmp_path / "row.csv").exists()


def reordered_with_a_section_ended_by_dollars(tmp_path: Path, padded: str) -> Path:
    """handmade_straight with $KD_Definition first, then $ROAD_CRG closed by a '$$$$' line (which
    ends only that section for the C loader and pycrg alike), then a second $ROAD_CRG holding
    the line `padded`: the outside reviewer's file."""
    text = sample("handmade_straight").read_text(encoding="latin-1")
    kd = text[text.index("$KD_Definition") : text.index("$!****", text.index("$KD_Definition"))]
    road = text[text.index("$ROAD_CRG") : text.index("$!****", text.index("$ROAD_CRG"))]
    head, rest = text[: text.index("$ROAD_CRG")], text[text.index("$!****", text.index(kd)) :]
    path = tmp_path / "fake_separator.crg"
    second = f"$$$$\n$ROAD_CRG\n{padded}\n$\n"
    path.write_text(head + kd + "$\n" + road + second + rest, encoding="latin-1")
    return path


def line_number(path: Path, start: str) -> int:
    lines = path.read_text(encoding="latin-1").split("\n")
    return next(number for number, line in enumerate(lines, 1) if line.startswith(start))


def test_a_dollar_line_inside_a_section_is_not_the_end_of_the_header(tmp_path):
    """The checks stopped at the first '$$$$' line; the loader's data starts at the first one
    outside a section, so a padded increment after a '$$$$' that closed $ROAD_CRG read 1.0 m
    and 22 m to the checks and 0.5 m and 11 m to the loader (real-road exited 0)."""
    padded = "*" * 1023 + "REFERENCE_LINE_INCREMENT = 0.5"
    path = reordered_with_a_section_ended_by_dollars(tmp_path, padded)
    number = line_number(path, "$$$$")
    out = tmp_path / "rr"
    done = run_harness("real-road", "--road", str(path), "--out", str(out), "--speed", "30")
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: line {number} "), lines
    assert "$ROAD_CRG" in lines[0] and "'$$$$'" in lines[0], lines
    assert not (out / "traces.csv").exists()


def test_every_line_up_to_the_loaders_data_is_checked(tmp_path):
    """An indented '$$$$' inside $CT is comment text to the loader and pycrg (only a '$' in
    column 1 ends it there); the header goes on, and a padded line after it is refused."""
    padded = "*" * 1023 + "REFERENCE_LINE_INCREMENT = 0.5\n"
    path, number = with_header_line(tmp_path, padded)
    text = path.read_text(encoding="latin-1").replace("$CT", "$CT\n  $$$$ a remark", 1)
    path.write_text(text, encoding="latin-1")
    with pytest.raises(ProfileFileError) as error:
        read_crg(path)
    message = str(error.value)
    assert message.startswith(f"{path}: line {number + 1} "), message
    assert "1023" in message, message


def test_binary_data_is_read_from_where_the_loader_starts_it(tmp_path):
    """The loader takes every CR and LF after the '$$$$' line for its line end: a first data
    byte of 0x0A (a first height of 1.8e-32 m) made it read every record a byte late, and the
    checks, counting from one LF on, saw whole records."""
    data = sample("belgian_block").read_bytes()
    start = data.index(b"\n", data.index(b"$$$$")) + 1
    path = tmp_path / "shifted.crg"
    path.write_bytes(data[:start] + b"\n" + data[start + 1 :])
    with pytest.raises(ProfileFileError, match=r"shifted\.crg: its KRBI data section is 1369439"):
        read_crg(path)


def test_a_header_line_of_1023_bytes_is_read(tmp_path):
    """What the loader reads whole is read: the boundary, its line end not counted."""
    path, _ = with_header_line(tmp_path, "*" + "-" * 1022 + "\r\n")
    assert read_crg(path).reference_line.increment_m == 1.0


def test_a_carriage_return_inside_a_header_line_is_refused(tmp_path):
    """The loader ends a line at a CR too, pycrg's read_header does not."""
    path, number = with_header_line(tmp_path, "* a remark\rREFERENCE_LINE_INCREMENT = 0.5\n")
    with pytest.raises(ProfileFileError, match=rf"split\.crg: line {number} .*carriage return"):
        read_crg(path)


def test_a_header_beyond_the_limit_names_the_limit(tmp_path):
    """A valid file with a 23 MB $CT comment was "not an OpenCRG file"."""
    text = sample("handmade_straight").read_text(encoding="latin-1")
    comment = ("a comment line of the road's survey, " * 2 + "\n") * 310_000  # 23 MB
    path = tmp_path / "long_comment.crg"
    path.write_text(text.replace("$CT", "$CT\n" + comment, 1), encoding="latin-1")
    assert path.stat().st_size > 23_000_000
    with pytest.raises(ProfileFileError) as error:
        read_crg(path)
    message = str(error.value)
    assert "not an OpenCRG file" not in message, message
    assert f"longer than {MAX_CRG_HEADER_BYTES} bytes" in message, message


def test_an_infinite_grid_height_is_named_as_such(tmp_path):
    """An infinite height (KDBI) at the surface's left edge, clear of the wheel paths, reached
    them through the library's interpolation as "height is nan"."""
    v = np.linspace(-1.5, 1.5, 7)
    z = np.zeros((31, 7))
    z[5, 6] = 1234.5
    path = tmp_path / "infinite.crg"
    pycrg.write(path, z, 1.0, v, fmt="KDBI")  # pycrg refuses to write inf: patched in
    marker = struct.pack(">d", 1234.5)
    path.write_bytes(path.read_bytes().replace(marker, struct.pack(">d", math.inf)))
    with pytest.raises(ProfileFileError) as error:
        read_crg(path)
    message = str(error.value)
    assert "infinite" in message and "u = 5 m, v = 1.5 m" in message, message
    assert "height is nan" not in message, message


def test_the_librarys_messages_stay_off_stderr(tmp_path, capfd):
    """A header whose end point disagrees with its headings and an unknown entry: OpenCRG warns
    (7-196 lines a run went to stderr); the warnings go into the metadata."""
    path, _ = with_header_line(tmp_path, "NO_SUCH_ENTRY = 3\n", "noisy.crg")
    text = path.read_text(encoding="latin-1").replace(
        "REFERENCE_LINE_END_X     = 22.0", "REFERENCE_LINE_END_X     = 22.5"
    )
    path.write_text(text, encoding="latin-1")
    capfd.readouterr()
    road = read_crg(path)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == ""
    assert any("NO_SUCH_ENTRY" in m for m in road.metadata["opencrg_messages"])
    done = run_harness("drive", "--road", str(path), "--out", str(tmp_path / "row.csv"))
    assert done.returncode == 0 and done.stderr == "", done.stderr


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"track_m": 0.0}, "track must be"),
        ({"lane_offset_m": math.nan}, "lane offset must be"),
        ({"spacing_m": 0.0}, "spacing must be"),
        ({"spacing_m": 30.0}, "spacing must be"),
        ({"crossfall_from": "grid"}, "crossfall_from must be"),
        ({"crossfall_window_m": -1.0}, "crossfall window"),
    ],
)
def test_bad_arguments(arguments, message):
    with pytest.raises(ProfileFileError, match=message):
        read_crg(sample("handmade_straight"), **arguments)


# ----- writing ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def demo() -> tuple[RoadProfile, RoadGeometry]:
    return generated_curved_road()


def test_demo_road_plan(demo):
    """1.5 km of IRI 2 road after the generator's 50 m lead-in: a right-hand curve of 400 m
    radius and a left-hand one of 300 m, each reached by a clothoid, banked 6 % towards its
    centre, from the normal 2 % falling to the left (adverse before the right-hand curve)."""
    profile, geometry = demo
    assert profile.x[0] == -50.0 and profile.x[-1] == 1500.0
    assert profile.metadata["iri_design"] == 2.0 and profile.metadata["seed"] == 0
    crossfall, kappa = geometry.at(profile.x)
    assert np.min(kappa) == pytest.approx(-1 / 400) and np.max(kappa) == pytest.approx(1 / 300)
    assert np.max(np.abs(crossfall)) == pytest.approx(0.06)
    ends = np.cumsum([0.0] + [piece[0] for piece in DEMO_PLAN])
    arcs = [k for k in range(1, len(DEMO_PLAN)) if DEMO_PLAN[k][1] == DEMO_PLAN[k - 1][1] != 0]
    assert len(arcs) == 2
    for k in arcs:  # banked 6 % towards the centre: lower on the inside of the curve
        inside = (profile.x >= ends[k]) & (profile.x <= ends[k + 1])
        assert np.all(np.abs(kappa[inside]) >= 1 / 400 - 1e-15)
        assert np.all(crossfall[inside] * kappa[inside] > 0)
        np.testing.assert_allclose(crossfall[inside], 0.06 * np.sign(kappa[inside]))
    entering = (profile.x > ends[1]) & (profile.x < ends[1] + 10)  # into the right-hand curve
    assert np.all((kappa[entering] < 0) & (crossfall[entering] > 0))  # adverse: falls outward
    assert np.all(crossfall[(kappa == 0) & (profile.x < ends[1])] == 0.02)
    assert sum(piece[0] for piece in DEMO_PLAN) < 1500


def test_round_trip(demo, tmp_path):
    """write_crg then read_crg gives the profile and geometry back. Heights: OpenCRG holds the
    grid in single precision: one rounding (half a unit in the last place of the largest
    height), and room for its subtraction of each long section's mean: one unit. Crossfall:
    the banking channel in double precision (KDBI). Curvature: read over OpenCRG's 0.5 m chords
    either side, exact where the curvature is linear over +-0.5 m, and off by at most
    (0.5 m / 6) times the jump of dkappa/dx where a clothoid starts or ends."""
    profile, geometry = demo
    write_crg(tmp_path / "demo.crg", profile, geometry)
    crg = read_crg(tmp_path / "demo.crg")
    assert crg.encoding == "KDBI" and crg.crossfall_from == "banking"
    np.testing.assert_allclose(crg.profile.x, profile.x - profile.x[0], atol=1e-9)
    ulp = np.spacing(np.float32(np.max(np.abs([profile.left, profile.right]))))
    np.testing.assert_allclose(crg.profile.left, profile.left, rtol=0, atol=ulp)
    np.testing.assert_allclose(crg.profile.right, profile.right, rtol=0, atol=ulp)
    crossfall, kappa = geometry.at(profile.x)
    np.testing.assert_allclose(crg.geometry.crossfall, crossfall, rtol=0, atol=1e-12)
    slopes = np.diff(geometry.curvature_1_m) / np.diff(geometry.x_m)
    bound = CURVATURE_CHORD_M / 6 * np.max(np.abs(np.diff(slopes)))
    error = np.abs(crg.geometry.curvature_1_m - kappa)
    assert np.max(error) <= bound + 1e-10
    breaks = geometry.x_m  # where the plan's pieces meet
    far = np.min(np.abs(profile.x[:, None] - breaks[None, :]), axis=1) > CURVATURE_CHORD_M + 1e-6
    assert np.max(error[far]) <= 1e-10


def test_written_file_reads_in_pyopencrg(demo, tmp_path):
    """An independent reader: the file passes pyopencrg's checks, its banking is -crossfall,
    its grid at v = +-1 m are the tracks, and its reference line turns right, then left."""
    profile, geometry = demo
    write_crg(tmp_path / "demo.crg", profile, geometry, encoding="LDFI")
    road = pyopencrg.read(tmp_path / "demo.crg")
    crossfall, kappa = geometry.at(profile.x)
    np.testing.assert_allclose(road.banking, -crossfall, atol=1e-15)
    np.testing.assert_allclose(road.uv_to_z(road.u, 1.0, grid_only=True), profile.left, atol=1e-15)
    np.testing.assert_allclose(
        road.uv_to_z(road.u, -1.0, grid_only=True), profile.right, atol=1e-15
    )
    heading_change = np.unwrap(road.phi)[-1] - road.phi[0]
    assert heading_change == pytest.approx(np.trapezoid(kappa, profile.x), abs=1e-3)
    right_curve = road.u_to_curvature(np.array([400.0, 900.0]))
    assert right_curve[0] < 0 < right_curve[1]


def test_round_trip_is_exact_at_coarse_spacing(tmp_path):
    """At du >= 0.5 m the chord is one segment: written headings are read back exactly,
    whatever the curvature does; text (LDFI) as well as binary."""
    rng = np.random.default_rng(5)
    x = 0.5 * np.arange(401)
    profile = RoadProfile(x, rng.normal(0, 0.01, x.size), rng.normal(0, 0.01, x.size))
    geometry = RoadGeometry(x, rng.uniform(-0.1, 0.1, x.size), rng.uniform(-0.05, 0.05, x.size))
    for encoding in ("LDFI", "KDBI"):
        path = write_crg(tmp_path / f"coarse_{encoding}.crg", profile, geometry, encoding=encoding)
        crg = read_crg(path)
        np.testing.assert_allclose(crg.geometry.crossfall, geometry.crossfall, atol=1e-12)
        inner = slice(1, -1)  # the end sections take their neighbour's curvature
        np.testing.assert_allclose(
            crg.geometry.curvature_1_m[inner], geometry.curvature_1_m[inner], atol=1e-12
        )
        np.testing.assert_allclose(crg.profile.left, profile.left, atol=1e-9)


def test_writer_refuses_what_it_cannot_write(tmp_path):
    profile = RoadProfile(np.arange(11.0), np.zeros(11), np.zeros(11))
    short = RoadGeometry(np.array([0.0, 5.0]), np.zeros(2), np.zeros(2), "short plan")
    with pytest.raises(GeometryError, match="short plan: the geometry covers x = 0 to 5 m"):
        write_crg(tmp_path / "a.crg", profile, short)
    uneven = RoadProfile(np.array([0.0, 1.0, 3.0]), np.zeros(3), np.zeros(3))
    with pytest.raises(ProfileFileError, match="uniformly spaced"):
        write_crg(tmp_path / "b.crg", uneven, RoadGeometry.constant())
    with pytest.raises(ProfileFileError, match="width more than the track"):
        write_crg(tmp_path / "c.crg", profile, RoadGeometry.constant(), width_m=1.0)
    assert not any(tmp_path.iterdir())  # nothing half-written left behind
