"""read_opendrive on roads written by scenariogeneration with known curvature and banking.

Every expectation is the road's design value (the curvature of an arc, the spiral's ramp, the
analytic curvature of a cubic, the superelevation polynomial), worked out here by hand or with
scipy's quadrature, never the reader's own output. Where scenariogeneration cannot write an
element (OpenDRIVE 1.4 crossfall, poly3, a lane border) the test adds it to the written XML.
"""

from __future__ import annotations

import math
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scenariogeneration import xodr
from scipy.integrate import quad
from scipy.optimize import brentq

from harness.road import opendrive
from harness.road.geometry import GeometryError
from harness.road.limits import MAX_OPENDRIVE_BYTES
from harness.road.opendrive import read_opendrive

WIDTH = 3.5
CENTRED = WIDTH / 2  # a laneOffset that puts lane -1's centre on the reference line (t = 0)


def write_road(
    path: Path,
    geometries: list,
    *,
    left: int = 1,
    right: int = 1,
    offset: tuple[float, float, float, float] | None = None,
    superelevation: list[tuple[float, float, float, float, float]] = (),
    elevation: list[tuple[float, float, float, float, float]] = (),
    rule: xodr.TrafficRule | None = None,
    more_roads: list[tuple[int, list]] = (),
) -> Path:
    """An .xodr with road 1 of these geometries (and any more roads), lanes WIDTH wide."""
    road = xodr.create_road(geometries, 1, left_lanes=left, right_lanes=right, lane_width=WIDTH)
    if offset is not None:
        road.lanes.add_laneoffset(xodr.LaneOffset(0, *offset))
    for record in superelevation:
        road.add_superelevation(*record)
    for record in elevation:
        road.add_elevation(*record)
    if rule is not None:
        road.rule = rule
    network = xodr.OpenDrive("test")
    network.add_road(road)
    previous = road
    for road_id, more in more_roads:  # linked end to start: scenariogeneration places them so
        following = xodr.create_road(more, road_id, lane_width=WIDTH)
        previous.add_successor(xodr.ElementType.road, road_id, xodr.ContactPoint.start)
        following.add_predecessor(xodr.ElementType.road, previous.id, xodr.ContactPoint.end)
        network.add_road(following)
        previous = following
    network.adjust_roads_and_lanes()
    network.write_xml(str(path))
    return path


def edit(path: Path, change) -> Path:
    """Rewrite the file after change(root) has edited its XML."""
    tree = ET.parse(path)
    change(tree.getroot())
    tree.write(path)
    return path


def inside(x: np.ndarray, start: float, end: float, margin: float = 1e-6) -> np.ndarray:
    """Stations strictly inside [start, end], clear of the joints' steps."""
    return (x > start + margin) & (x < end - margin)


# --- plan view -----------------------------------------------------------------------------


def test_curvature_per_segment_is_the_design_curvature(tmp_path):
    path = write_road(
        tmp_path / "road.xodr",
        [
            xodr.Line(20),
            xodr.Spiral(0.0, 0.02, length=30),
            xodr.Arc(0.02, length=40),
            xodr.Spiral(0.02, -0.01, length=30),
            xodr.Arc(-0.01, length=30),
        ],
        offset=(CENTRED, 0, 0, 0),
    )
    road = read_opendrive(path, spacing_m=0.5)
    x, kappa = road.x_m, road.curvature_1_m
    np.testing.assert_allclose(road.metadata["lane_t_m"], 0.0, atol=1e-12)
    assert x[-1] == pytest.approx(150.0, abs=1e-9)
    np.testing.assert_allclose(np.diff(x), 0.5, atol=1e-9)
    design = [
        (0, 20, lambda s: 0 * s),
        (20, 50, lambda s: 0.02 * (s - 20) / 30),
        (50, 90, lambda s: 0.02 + 0 * s),
        (90, 120, lambda s: 0.02 - 0.03 * (s - 90) / 30),
        (120, 150, lambda s: -0.01 + 0 * s),
    ]
    for start, end, curvature in design:
        here = inside(x, start, end)
        np.testing.assert_allclose(kappa[here], curvature(x[here]), atol=1e-12)
    # At a joint the station carries the geometry that starts there (the one ahead).
    assert kappa[x == 50.0][0] == pytest.approx(0.02, abs=1e-12)
    assert kappa[x == 120.0][0] == pytest.approx(-0.01, abs=1e-12)


@pytest.mark.parametrize("lane, offset, arc", [(-1, CENTRED, 0.02), (1, -CENTRED, -0.02)])
def test_a_joint_carries_the_geometry_ahead_in_travel(tmp_path, lane, offset, arc):
    """Straight, arc, straight; the lane's centre on the reference line so x = distance."""
    path = write_road(
        tmp_path / "joints.xodr",
        [xodr.Line(30), xodr.Arc(0.02, length=40), xodr.Line(30)],
        offset=(offset, 0, 0, 0),
    )
    road = read_opendrive(path, lane_id=lane, spacing_m=1.0)
    kappa = dict(zip(np.round(road.x_m, 9), road.curvature_1_m))
    assert kappa[30.0] == pytest.approx(arc, abs=1e-12)  # entering the arc
    assert kappa[70.0] == pytest.approx(0.0, abs=1e-12)  # leaving it


def test_spiral_curvature_is_a_linear_ramp(tmp_path):
    path = write_road(
        tmp_path / "spiral.xodr",
        [xodr.Line(5), xodr.Spiral(-0.01, 0.03, length=40)],
        offset=(CENTRED, 0, 0, 0),
    )
    road = read_opendrive(path, spacing_m=0.25)
    here = inside(road.x_m, 5, 45)
    slope, intercept = np.polyfit(road.x_m[here] - 5, road.curvature_1_m[here], 1)
    assert slope == pytest.approx(0.04 / 40, rel=1e-10)
    assert intercept == pytest.approx(-0.01, abs=1e-12)
    assert road.curvature_1_m[-1] == pytest.approx(0.03, abs=1e-12)
    residual = road.curvature_1_m[here] - (intercept + slope * (road.x_m[here] - 5))
    assert np.max(np.abs(residual)) < 1e-12


# A cubic curve over q in [0, 40] m: u(q), v(q) in the geometry's local frame.
U = (0.0, 1.0, 0.004, -0.00005)
V = (0.0, 0.0, 0.01, -0.0002)
Q_END = 40.0


def _d(c, q):
    return c[1] + 2 * c[2] * q + 3 * c[3] * q**2


def _dd(c, q):
    return 2 * c[2] + 6 * c[3] * q


def cubic_arc(q: float) -> float:
    return quad(lambda r: math.hypot(_d(U, r), _d(V, r)), 0, q, epsabs=1e-13, epsrel=1e-13)[0]


def cubic_curvature(q: float) -> float:
    du, dv = _d(U, q), _d(V, q)
    return (du * _dd(V, q) - dv * _dd(U, q)) / (du**2 + dv**2) ** 1.5


@pytest.mark.parametrize("p_range", ["normalized", "arcLength"])
def test_param_poly3_curvature_is_the_analytic_curvature(tmp_path, p_range):
    length = cubic_arc(Q_END)
    p_end = 1.0 if p_range == "normalized" else length
    k = Q_END / p_end  # q = k p: the same curve in the other parameter
    u = [U[0], U[1] * k, U[2] * k**2, U[3] * k**3]
    v = [V[0], V[1] * k, V[2] * k**2, V[3] * k**3]
    curve = xodr.ParamPoly3(*u, *v, prange=p_range, length=length)
    path = write_road(tmp_path / "poly.xodr", [xodr.Line(10), curve], offset=(CENTRED, 0, 0, 0))
    road = read_opendrive(path, spacing_m=0.5)
    assert road.x_m[-1] == pytest.approx(10 + length, abs=1e-9)
    here = inside(road.x_m, 10, 10 + length)
    q = [brentq(lambda r, a=arc: cubic_arc(r) - a, 0, Q_END) for arc in road.x_m[here] - 10]
    expected = [cubic_curvature(r) for r in q]
    np.testing.assert_allclose(road.curvature_1_m[here], expected, rtol=0, atol=1e-10)
    assert np.ptp(expected) > 0.02  # the curve's curvature does change along it


def test_poly3_curvature_is_the_analytic_curvature(tmp_path):
    """poly3 (deprecated since 1.6, still in files) v(u): curvature v'' / (1 + v'^2)^1.5."""
    a, b, c, d = 0.0, 0.0, 0.01, -0.0002

    def arc(u):
        return quad(lambda r: math.hypot(1, b + 2 * c * r + 3 * d * r**2), 0, u, epsabs=1e-13)[0]

    length = arc(30.0)
    path = write_road(tmp_path / "poly3.xodr", [xodr.Line(length)], offset=(CENTRED, 0, 0, 0))

    def to_poly3(root):
        geometry = root.find("road/planView/geometry")
        geometry.remove(geometry.find("line"))
        ET.SubElement(geometry, "poly3", a=str(a), b=str(b), c=str(c), d=str(d))

    road = read_opendrive(edit(path, to_poly3), spacing_m=0.5)
    here = inside(road.x_m, 0, length)
    u = np.array([brentq(lambda r, s=s: arc(r) - s, 0, 30.0) for s in road.x_m[here]])
    slope, bend = b + 2 * c * u + 3 * d * u**2, 2 * c + 6 * d * u
    np.testing.assert_allclose(road.curvature_1_m[here], bend / (1 + slope**2) ** 1.5, atol=1e-10)


# --- lanes ---------------------------------------------------------------------------------


def test_lane_offset_correction_on_arcs(tmp_path):
    """Lane -2 of two right lanes with laneOffset 0.5 m: centre t = 0.5 - 3.5 - 1.75 m."""
    path = write_road(
        tmp_path / "offset.xodr",
        [xodr.Arc(0.02, length=100), xodr.Arc(-0.025, length=40)],
        right=2,
        offset=(0.5, 0, 0, 0),
    )
    road = read_opendrive(path, lane_id=-2, spacing_m=0.5)
    t = 0.5 - WIDTH - WIDTH / 2
    np.testing.assert_allclose(road.metadata["lane_t_m"], t, atol=1e-12)
    first, second = 100 * (1 - t * 0.02), 40 * (1 + t * 0.025)  # the lane's own lengths
    assert road.x_m[-1] == pytest.approx(first + second, abs=1e-9)
    x, kappa = road.x_m, road.curvature_1_m
    # Outside of the left bend the lane is longer and bends less; inside the right bend shorter
    # and sharper.
    np.testing.assert_allclose(kappa[inside(x, 0, first)], 0.02 / (1 - t * 0.02), atol=1e-12)
    right_bend = -0.025 / (1 + t * 0.025)
    np.testing.assert_allclose(kappa[inside(x, first, first + second)], right_bend, atol=1e-12)
    assert abs(right_bend) > 0.025 and 0.02 / (1 - t * 0.02) < 0.02


def test_a_varying_lane_offset_moves_the_lane_centre(tmp_path):
    """laneOffset t0 + b s on an arc: t(s) = -1.75 + 0.01 s; x(s) = (1 - k t0) s - k b s^2/2."""
    kappa0, b = 0.02, 0.01
    path = write_road(tmp_path / "drift.xodr", [xodr.Arc(kappa0, length=100)], offset=(0, b, 0, 0))
    road = read_opendrive(path, spacing_m=1.0)
    t0 = -WIDTH / 2
    x_of_s = lambda s: (1 - kappa0 * t0) * s - kappa0 * b * s**2 / 2  # noqa: E731
    assert road.x_m[-1] == pytest.approx(x_of_s(100.0), abs=1e-9)
    s = np.array([brentq(lambda r, x=x: x_of_s(r) - x, 0, 100) for x in road.x_m])
    np.testing.assert_allclose(road.metadata["s_m"], s, atol=1e-8)
    np.testing.assert_allclose(road.metadata["lane_t_m"], t0 + b * s, atol=1e-8)
    expected = kappa0 / (1 - (t0 + b * s) * kappa0)
    np.testing.assert_allclose(road.curvature_1_m, expected, atol=1e-11)


def bend_road(tmp_path: Path, rule: xodr.TrafficRule | None = None) -> Path:
    """Straight 30 m, left arc 0.02 for 40 m, spiral back to straight over 30 m; banked 0.04 rad
    (falling to the right of s), rising 2 % along s."""
    return write_road(
        tmp_path / "bend.xodr",
        [xodr.Line(30), xodr.Arc(0.02, length=40), xodr.Spiral(0.02, 0.0, length=30)],
        superelevation=[(0, 0.04, 0, 0, 0)],
        elevation=[(0, 10.0, 0.02, 0, 0)],
        rule=rule,
    )


def test_a_left_lane_is_driven_against_s(tmp_path):
    """Lane 1 (t = +1.75 m) under right-hand traffic: from s = 100 back to 0, curving right."""
    road = read_opendrive(bend_road(tmp_path), lane_id=1, spacing_m=0.5)
    t = WIDTH / 2
    spiral = 30 - t * 0.02 * 30 / 2  # tau - t k' tau^2 / 2 over the spiral's 30 m
    arc = 40 * (1 - t * 0.02)
    assert road.x_m[-1] == pytest.approx(spiral + arc + 30, abs=1e-9)
    assert road.metadata["travel"] == "against s"
    assert road.metadata["s_m"][0] == pytest.approx(100) and road.metadata["s_m"][-1] == 0
    x, kappa = road.x_m, road.curvature_1_m
    # The spiral comes first, its curvature k(tau) = 0.02 tau / 30 with tau = 100 - s.
    first = inside(x, 0, spiral)
    tau = np.array([brentq(lambda r, a=a: r - t * 0.02 * r**2 / 60 - a, 0, 30) for a in x[first]])
    ramp = 0.02 * tau / 30
    np.testing.assert_allclose(kappa[first], -ramp / (1 - t * ramp), atol=1e-11)
    # The left bend of s is a right bend for this lane, on its inside (t k > 0: sharper).
    np.testing.assert_allclose(kappa[inside(x, spiral, spiral + arc)], -0.02 / 0.965, atol=1e-12)
    np.testing.assert_allclose(kappa[inside(x, spiral + arc, x[-1])], 0.0, atol=1e-15)
    # Superelevation 0.04 lowers the right of s, which is this lane's left: crossfall +.
    np.testing.assert_allclose(road.crossfall, math.tan(0.04), rtol=1e-12)
    # The road rises along s, so this lane goes downhill.
    grade = np.array(road.metadata["grade"])
    assert np.all(grade < 0)
    np.testing.assert_allclose(grade[x > spiral + arc + 1e-6], -0.02, rtol=1e-12)
    np.testing.assert_allclose(
        road.metadata["elevation_m"], 10 + 0.02 * np.array(road.metadata["s_m"]), rtol=1e-12
    )


def test_a_right_lane_is_driven_along_s(tmp_path):
    road = read_opendrive(bend_road(tmp_path), lane_id=-1, spacing_m=0.5)
    t = -WIDTH / 2
    x, kappa = road.x_m, road.curvature_1_m
    assert road.metadata["travel"] == "along s" and road.metadata["s_m"][0] == 0
    np.testing.assert_allclose(kappa[inside(x, 0, 30)], 0.0, atol=1e-15)
    arc_end = 30 + 40 * (1 - t * 0.02)
    np.testing.assert_allclose(kappa[inside(x, 30, arc_end)], 0.02 / 1.035, atol=1e-12)
    np.testing.assert_allclose(road.crossfall, -math.tan(0.04), rtol=1e-12)
    np.testing.assert_allclose(np.array(road.metadata["grade"])[x < 30], 0.02, rtol=1e-12)


def test_left_hand_traffic_drives_left_lanes_along_s(tmp_path):
    path = bend_road(tmp_path, rule=xodr.TrafficRule.LHT)
    left = read_opendrive(path, lane_id=1, spacing_m=0.5)
    right = read_opendrive(path, lane_id=-1, spacing_m=0.5)
    assert left.metadata["travel"] == "along s" and right.metadata["travel"] == "against s"
    arc = inside(left.x_m, 30, 30 + 40 * 0.965)
    np.testing.assert_allclose(left.curvature_1_m[arc], 0.02 / 0.965, atol=1e-12)
    np.testing.assert_allclose(left.crossfall, -math.tan(0.04), rtol=1e-12)
    np.testing.assert_allclose(right.crossfall, math.tan(0.04), rtol=1e-12)
    assert np.min(right.curvature_1_m) == pytest.approx(-0.02 / 1.035, abs=1e-12)


# --- crossfall -----------------------------------------------------------------------------


def banked_left_bend(tmp_path: Path) -> tuple[Path, xodr.Road]:
    """A left arc banked into the bend: superelevation ramps 0 -> -0.05 rad over 50 m, holds,
    then a cubic from s = 80 m."""
    records = [(0, 0.0, -0.001, 0, 0), (50, -0.05, 0, 0, 0), (80, -0.05, 0, 2e-5, -4e-7)]
    path = write_road(
        tmp_path / "banked.xodr",
        [xodr.Arc(0.01, length=100)],
        offset=(CENTRED, 0, 0, 0),
        superelevation=records,
    )
    road = xodr.create_road([xodr.Arc(0.01, length=100)], 1)
    for record in records:
        road.add_superelevation(*record)
    return path, road


def superelevation_design(s: np.ndarray) -> np.ndarray:
    return np.select(
        [s < 50, s < 80],
        [-0.001 * s, np.full(s.shape, -0.05)],
        -0.05 + 2e-5 * (s - 80) ** 2 - 4e-7 * (s - 80) ** 3,
    )


def test_superelevation_sign_and_value(tmp_path):
    path, design_road = banked_left_bend(tmp_path)
    road = read_opendrive(path, spacing_m=0.5)
    x = road.x_m  # = s: the lane's centre is on the reference line
    np.testing.assert_allclose(road.crossfall, np.tan(-superelevation_design(x)), atol=1e-12)
    # Banked into a left bend: the left (inner) side is lower, so crossfall and curvature share
    # their sign.
    assert np.all(road.crossfall[x > 1] > 0) and np.all(road.curvature_1_m > 0)
    # Cross-check against scenariogeneration's own surface height h(t) = t sin(superelevation):
    # the right edge (t = -1) above the left edge (t = +1) is our + crossfall.
    lateral = design_road.lateralprofile
    for s, crossfall in zip(x[1::25], road.crossfall[1::25]):
        drop = lateral.eval_t_superelevation_at_s(s, -1.0) - lateral.eval_t_superelevation_at_s(
            s, 1.0
        )
        assert crossfall == pytest.approx(drop / 2, rel=2e-3)


def add_crossfall(path: Path, *records: dict[str, str]) -> Path:
    """OpenDRIVE 1.4 <crossfall> records in the lateral profile (scenariogeneration has none)."""

    def change(root):
        profile = root.find("road/lateralProfile")
        for record in records:
            ET.SubElement(profile, "crossfall", {"s": "0", "b": "0", "c": "0", "d": "0", **record})

    return edit(path, change)


def test_crossfall_falls_away_from_the_reference_line(tmp_path):
    """side="both" 0.03 rad: each lane falls to its traveller's right (the road's edge)."""
    path = add_crossfall(
        write_road(tmp_path / "crown.xodr", [xodr.Line(50)]), {"side": "both", "a": "0.03"}
    )
    for lane in (-1, 1):
        road = read_opendrive(path, lane_id=lane)
        np.testing.assert_allclose(road.crossfall, -math.tan(0.03), rtol=1e-12)


def test_crossfall_of_one_side_and_superelevation_add_up(tmp_path):
    path = write_road(tmp_path / "mixed.xodr", [xodr.Line(50)], superelevation=[(0, 0.02, 0, 0, 0)])
    add_crossfall(path, {"side": "left", "a": "0.03"})
    # Right lane: superelevation only, right side lower.
    np.testing.assert_allclose(read_opendrive(path, lane_id=-1).crossfall, -math.tan(0.02))
    # Left lane, against s: superelevation lowers its left by 0.02, crossfall its right by 0.03.
    np.testing.assert_allclose(read_opendrive(path, lane_id=1).crossfall, -math.tan(0.01))


def test_a_level_lane_has_no_crossfall(tmp_path):
    path = write_road(tmp_path / "level.xodr", [xodr.Line(50)], superelevation=[(0, 0.04, 0, 0, 0)])

    def level(root):
        root.find("road/lanes/laneSection/right/lane").set("level", "true")

    road = read_opendrive(edit(path, level), lane_id=-1)
    np.testing.assert_array_equal(road.crossfall, 0.0)


# --- stations, elevation, road choice -------------------------------------------------------


def test_stations_every_spacing_and_at_the_end(tmp_path):
    path = write_road(tmp_path / "short.xodr", [xodr.Line(10.25)], offset=(CENTRED, 0, 0, 0))
    road = read_opendrive(path, spacing_m=2.0)
    np.testing.assert_allclose(road.x_m, [0, 2, 4, 6, 8, 10, 10.25], atol=1e-12)
    assert road.is_straight_and_constant and road.crossfall[0] == 0


def test_elevation_is_recorded_not_used(tmp_path):
    path = write_road(tmp_path / "hill.xodr", [xodr.Line(40)], elevation=[(0, 5.0, 0.0, 1e-4, 0)])
    road = read_opendrive(path, spacing_m=10.0)
    s = np.array(road.metadata["s_m"])
    np.testing.assert_allclose(road.metadata["elevation_m"], 5 + 1e-4 * s**2, rtol=1e-12)
    np.testing.assert_allclose(road.metadata["grade"], 2e-4 * s, atol=1e-15)
    assert any("no grade" in note for note in road.metadata["not_used"])
    np.testing.assert_array_equal(road.curvature_1_m, 0.0)


def test_a_road_is_chosen_by_id(tmp_path):
    path = write_road(
        tmp_path / "two.xodr", [xodr.Line(30)], more_roads=[(2, [xodr.Arc(0.01, length=30)])]
    )
    second = read_opendrive(path, road_id="2")
    assert second.metadata["road_id"] == "2"
    np.testing.assert_allclose(second.curvature_1_m, 0.01 / (1 + WIDTH / 2 * 0.01), atol=1e-12)
    np.testing.assert_array_equal(read_opendrive(path, road_id="1").curvature_1_m, 0.0)


# --- bad input: one line naming the file, never a traceback ---------------------------------


def assert_one_line(error: pytest.ExceptionInfo, path: Path, *parts: str) -> None:
    message = str(error.value)
    assert "\n" not in message and str(path) in message, message
    for part in parts:
        assert part in message, message


def test_several_roads_without_an_id_are_listed(tmp_path):
    path = write_road(tmp_path / "two.xodr", [xodr.Line(30)], more_roads=[(2, [xodr.Line(10)])])
    with pytest.raises(GeometryError) as error:
        read_opendrive(path)
    assert_one_line(error, path, "2 roads", "'1'", "'2'")


def test_an_unknown_road_id_names_the_ids_present(tmp_path):
    path = write_road(tmp_path / "two.xodr", [xodr.Line(30)], more_roads=[(2, [xodr.Line(10)])])
    with pytest.raises(GeometryError) as error:
        read_opendrive(path, road_id="7")
    assert_one_line(error, path, "'7'", "'1', '2'")


@pytest.mark.parametrize("lane", [-3, 2, 0])
def test_an_unknown_lane_names_the_lanes_present(tmp_path, lane):
    path = write_road(tmp_path / "lanes.xodr", [xodr.Line(30)], right=2)
    with pytest.raises(GeometryError) as error:
        read_opendrive(path, lane_id=lane)
    assert_one_line(error, path, f"lane {lane}" if lane else "lane 0", "-2, -1, 1")


def test_a_lane_that_does_not_run_the_whole_road(tmp_path):
    path = write_road(tmp_path / "drop.xodr", [xodr.Line(60)], right=2)

    def drop_lane(root):
        lanes = root.find("road/lanes")
        second = ET.fromstring(ET.tostring(lanes.find("laneSection")))
        second.set("s", "30")
        right = second.find("right")
        right.remove([lane for lane in right if lane.get("id") == "-2"][0])
        lanes.append(second)

    edit(path, drop_lane)
    assert read_opendrive(path, lane_id=-1).x_m[-1] > 59
    with pytest.raises(GeometryError) as error:
        read_opendrive(path, lane_id=-2)
    assert_one_line(error, path, "lane -2", "s = 30 m")


def _malformed(path: Path, how: str) -> None:
    """Break a written road in one way."""
    if how == "not XML":
        path.write_text("this is not XML <road>")
        return
    tree = ET.parse(path)
    root = tree.getroot()
    geometries = root.findall("road/planView/geometry")
    if how == "its root is <roads>":
        root.tag = "roads"
    elif how == "no <planView>":
        root.find("road").remove(root.find("road/planView"))
    elif how == "unknown geometry type <clothoid>":
        geometries[0].find("line").tag = "clothoid"
    elif how == "negative length":
        geometries[0].set("length", "-5")
    elif how == "has no attribute 'curvature'":
        del geometries[1].find("arc").attrib["curvature"]
    elif how == "is not a number":
        geometries[1].set("length", "forty")
    elif how == "does not join":
        geometries[1].set("s", "25")
    elif how == "<border> instead of <width>":
        lane = root.find("road/lanes/laneSection/right/lane")
        width = lane.find("width")
        width.tag = "border"
    tree.write(path)


@pytest.mark.parametrize(
    "how",
    [
        "not XML",
        "its root is <roads>",
        "no <planView>",
        "unknown geometry type <clothoid>",
        "negative length",
        "has no attribute 'curvature'",
        "is not a number",
        "does not join",
        "<border> instead of <width>",
    ],
)
def test_a_malformed_file_is_one_line(tmp_path, how):
    path = write_road(tmp_path / "bad.xodr", [xodr.Line(20), xodr.Arc(0.01, length=40)])
    _malformed(path, how)
    with pytest.raises(GeometryError) as error:
        read_opendrive(path)
    assert_one_line(error, path, how)


def test_a_missing_file_and_a_bad_spacing(tmp_path):
    missing = tmp_path / "none.xodr"
    with pytest.raises(GeometryError) as error:
        read_opendrive(missing)
    assert_one_line(error, missing, "no such file")
    path = write_road(tmp_path / "road.xodr", [xodr.Line(20)])
    for spacing in (0.0, -1.0, math.nan):
        with pytest.raises(GeometryError) as error:
            read_opendrive(path, spacing_m=spacing)
        assert_one_line(error, path, "spacing_m")


def test_a_bend_too_sharp_for_the_models_is_refused(tmp_path):
    path = write_road(tmp_path / "hairpin.xodr", [xodr.Arc(0.2, length=10)])
    with pytest.raises(GeometryError) as error:
        read_opendrive(path)
    assert_one_line(error, path, "curvature", "beyond")


# --- bounds (issue 25, items 8 and 14): refused in one line within seconds, or linear -------

_LANES = (
    '<lanes><laneSection s="0"><center><lane id="0" type="none"/></center><right>'
    '<lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>'
    "</right></laneSection></lanes>"
)


def raw_road(path: Path, geometries: list[str], extra: str = "") -> Path:
    """An .xodr written as text: road 1 of these <geometry> elements, one right lane."""
    path.write_text(
        '<?xml version="1.0"?>\n<OpenDRIVE><header revMajor="1" revMinor="6"/>'
        f'<road id="1" junction="-1" length="0"><planView>{"".join(geometries)}</planView>'
        f"{_LANES}{extra}</road></OpenDRIVE>\n"
    )
    return path


def geometry(shape: str, length: str = "10", s: str = "0") -> str:
    return f'<geometry s="{s}" x="0" y="0" hdg="0" length="{length}">{shape}</geometry>'


def refused_quickly(path: Path, *parts: str, seconds: float = 2.0, **options) -> None:
    started = time.monotonic()
    with pytest.raises(GeometryError) as error:
        read_opendrive(path, **options)
    assert time.monotonic() - started < seconds
    assert_one_line(error, path, *parts)


@pytest.mark.parametrize(
    "shape, length, parts",
    [
        ("<line/>", "1e12", ("length='1e12'", "beyond +-100000 m")),  # was MemoryError 14.6 TiB
        ("<line/>", "1e7", ("length='1e7'", "beyond +-100000 m")),  # allocated for 12 s
        ('<arc curvature="1e300"/>', "10", ("curvature='1e300'", "beyond +-1 1/m")),
        ('<spiral curvStart="0" curvEnd="1e308"/>', "10", ("curvEnd='1e308'", "1/m")),
        (
            '<paramPoly3 aU="0" bU="1e300" cU="0" dU="1e300" aV="0" bV="0" cV="1e300" dV="0"/>',
            "10",
            ("bU='1e300'", "beyond +-1e+06"),
        ),
        ('<poly3 a="0" b="0" c="1e200" d="0"/>', "10", ("c='1e200'", "beyond +-1e+06")),
        (
            '<paramPoly3 aU="0" bU="1" cU="0" dU="0" aV="0" bV="0" cV="0" dV="0"'
            ' pRange="arcLength"/>',
            "1e9",
            ("length='1e9'",),
        ),
    ],
)
def test_implausible_lengths_and_coefficients_are_refused(tmp_path, shape, length, parts):
    path = raw_road(tmp_path / "huge.xodr", [geometry(shape, length)])
    refused_quickly(path, *parts)


def test_implausible_lane_records_are_refused(tmp_path):
    """A lane width of 1e300 m and a superelevation cubic of 1e300 rad/m^3."""
    path = raw_road(tmp_path / "wide.xodr", [geometry("<line/>", "100")])
    path.write_text(path.read_text().replace('a="3.5"', 'a="1e300"'))
    refused_quickly(path, "a='1e300'", "beyond +-1e+06")
    record = '<lateralProfile><superelevation s="0" a="0" b="0" c="0" d="1e300"/></lateralProfile>'
    path = raw_road(tmp_path / "banked.xodr", [geometry("<line/>", "100")], record)
    refused_quickly(path, "d='1e300'")


def test_too_many_stations_are_refused_before_they_are_made(tmp_path):
    path = raw_road(tmp_path / "long.xodr", [geometry("<line/>", "100000")])
    refused_quickly(path, "1e+07 stations", "larger spacing", spacing_m=0.01)
    assert read_opendrive(path, spacing_m=1).x_m[-1] == pytest.approx(100_000.0)  # 1 m: read


def test_a_file_beyond_the_size_limit_is_refused_before_it_is_parsed(tmp_path):
    path = tmp_path / "huge.xodr"
    with path.open("wb") as handle:  # sparse: no disk used
        handle.truncate(MAX_OPENDRIVE_BYTES + 1)
    refused_quickly(path, f"{MAX_OPENDRIVE_BYTES + 1} bytes is more than an OpenDRIVE file")


def test_element_and_record_counts_are_bounded(tmp_path, monkeypatch):
    """The limits themselves (2 million elements, 200 000 records) take a large file to reach;
    the test lowers them to see what meets them."""
    path = raw_road(tmp_path / "many.xodr", [geometry("<line/>", "1", str(s)) for s in range(50)])
    monkeypatch.setattr(opendrive, "MAX_OPENDRIVE_RECORDS", 40)
    refused_quickly(path, "50 <geometry> records, more than the 40")
    monkeypatch.setattr(opendrive, "MAX_OPENDRIVE_ELEMENTS", 30)
    refused_quickly(path, "more than 30 XML elements")


def read_seconds(tmp_path: Path, count: int) -> float:
    """Seconds to read a road of `count` line elements of 1 m each."""
    lines = [geometry("<line/>", "1", str(s)) for s in range(count)]
    path = raw_road(tmp_path / f"lines_{count}.xodr", lines)
    started = time.monotonic()
    assert read_opendrive(path).x_m[-1] == pytest.approx(count)
    return time.monotonic() - started


def test_100_000_line_elements_are_read_in_linear_time(tmp_path):
    """Were 61.5 s, 3.5 times longer per doubling (a pass over all stations per element)."""
    small, large = read_seconds(tmp_path, 25_000), read_seconds(tmp_path, 100_000)
    assert large < 20.0 and large < 8 * small + 1.0, (small, large)
