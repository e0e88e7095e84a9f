"""Road geometry from ASAM OpenDRIVE (.xodr): one lane of one road as a `RoadGeometry`.

What is read (docs/opendrive.md has the why and the sources of the sign conventions):

- the plan view's curvature along the reference line (line, arc, spiral, poly3, paramPoly3),
  moved to the centre of the chosen lane (laneOffset and the lane widths give its t):
  kappa_lane = kappa / (1 - t kappa);
- the crossfall under that lane from lateralProfile/superelevation (a roll angle about s,
  positive = the road falls to the right of s) and the older lateralProfile/crossfall (an angle,
  positive = falling away from the reference line on its side), as tan(roll);
- the direction of travel: right lanes (negative ids) go along s under right-hand traffic (the
  road's `rule`, RHT when missing), left lanes against it; left-hand traffic the other way round.
  Against s the stations run from the road's end, and curvature and crossfall change sign;
- the elevation profile, into the metadata only: the vehicle models have no grade input.

Library: none of the Python OpenDRIVE readers on PyPI does what is needed here. pyxodr (0.1.3,
2023) and its fork pyxodr-omega-prime (0.1.5) read the plan view and lanes but not the lateral
profile, and pull in matplotlib, shapely, rich and lxml; pyopendrive (0.2.0, alpha) needs Python
3.12 (the project supports 3.10) and parses records without evaluating curvature; the
commonroad-scenario-designer converts whole networks to lanelets. The few elements this module
needs are plain XML, read with xml.etree; the curvature formulas are a few lines each.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .geometry import GeometryError, RoadGeometry
from .limits import (
    MAX_OPENDRIVE_BYTES,
    MAX_OPENDRIVE_COEFFICIENT,
    MAX_OPENDRIVE_ELEMENTS,
    MAX_OPENDRIVE_RECORDS,
    MAX_OPENDRIVE_STATIONS,
    MAX_REFERENCE_CURVATURE_1_M,
    MAX_ROAD_LENGTH_M,
)

#: Gap or overlap between consecutive plan-view geometries that is taken for rounding [m].
JOIN_TOLERANCE_M = 1e-3
#: Longest integration step along s [m]; shorter where the stations are closer.
MAX_STEP_M = 0.5
#: Parameter intervals per metre of a poly3/paramPoly3's length for its arc-length table.
ARC_TABLE_PER_M = 10
#: Road ids named in an error message at most (a city network has thousands).
MAX_IDS_LISTED = 20
GEOMETRY_TYPES = ("line", "arc", "spiral", "poly3", "paramPoly3")
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)


# --- small helpers -------------------------------------------------------------------------


#: Bounds of _number (limits.py): positions and lengths, curvatures, cubic coefficients.
LENGTH = (MAX_ROAD_LENGTH_M, " m")
CURVATURE = (MAX_REFERENCE_CURVATURE_1_M, " 1/m")
COEFFICIENT = (MAX_OPENDRIVE_COEFFICIENT, "")
_MEANING = {
    LENGTH: "the longest road read",
    CURVATURE: "a reference line of 1 m radius, sharper than any road's",
    COEFFICIENT: "larger than any road's cubic in m and rad",
}


def _number(
    element: ET.Element,
    name: str,
    where: str,
    default: float | None = None,
    bound: tuple[float, str] = COEFFICIENT,
) -> float:
    """A finite float attribute within +-bound (the limit and its unit, limits.py); a missing,
    bad or implausible one is a one-line error naming the element."""
    text = element.get(name)
    if text is None:
        if default is not None:
            return default
        raise GeometryError(f"{where}: <{element.tag}> has no attribute '{name}'")
    try:
        value = float(text)
    except ValueError:
        raise GeometryError(
            f"{where}: <{element.tag}> attribute {name}={text!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise GeometryError(f"{where}: <{element.tag}> attribute {name}={text!r} is not finite")
    limit, unit = bound
    if abs(value) > limit:
        raise GeometryError(
            f"{where}: <{element.tag}> attribute {name}={text!r} is beyond +-{limit:g}{unit},"
            f" {_MEANING[bound]}"
        )
    return value


def _records(parent: ET.Element | None, path: str, where: str) -> list[ET.Element]:
    """The elements at path under parent, at most MAX_OPENDRIVE_RECORDS of them (limits.py)."""
    found = [] if parent is None else parent.findall(path)
    if len(found) > MAX_OPENDRIVE_RECORDS:
        raise GeometryError(
            f"{where}: {len(found)} <{path.rsplit('/', 1)[-1]}> records, more than the"
            f" {MAX_OPENDRIVE_RECORDS} one road may have here (one every 0.5 m of the longest)"
        )
    return found


def _ahead_index(starts: np.ndarray, s: np.ndarray, along_s: bool) -> np.ndarray:
    """Index of the piece that holds each s, taking at a joint the piece ahead in travel.

    -1 before the first piece. Going against s the piece ahead of a joint is the one ending
    there, so a step (a line meeting an arc) sits on the station where the vehicle meets it."""
    index = np.searchsorted(starts, s, side="right" if along_s else "left") - 1
    return np.where((index < 0) & (s >= starts[0]), 0, index)


@dataclass(frozen=True)
class Cubic:
    """A piecewise cubic a + b ds + c ds^2 + d ds^3 in ds = s - start, zero before the first
    start: the form of OpenDRIVE's elevation, superelevation, crossfall, laneOffset, width."""

    starts: np.ndarray
    coefficients: np.ndarray  # (n, 4): a, b, c, d

    @classmethod
    def read(cls, records: list[ET.Element], where: str, offset: float = 0.0, key: str = "s"):
        """Records sorted by start; `offset` + their `key` attribute is where each starts."""
        rows = sorted(
            (offset + _number(r, key, where, bound=LENGTH), *(_number(r, c, where) for c in "abcd"))
            for r in records
        )
        table = np.array(rows, dtype=float).reshape(-1, 5)
        return cls(table[:, 0], table[:, 1:])

    def __call__(self, s: np.ndarray, along_s: bool = True, derivative: bool = False):
        """Values (or d/ds) at s."""
        s = np.asarray(s, dtype=float)
        if not self.starts.size:
            return np.zeros(s.shape)
        index = _ahead_index(self.starts, s, along_s)
        a, b, c, d = self.coefficients[np.maximum(index, 0)].T
        ds = s - self.starts[np.maximum(index, 0)]
        value = b + 2 * c * ds + 3 * d * ds**2 if derivative else a + ds * (b + ds * (c + ds * d))
        return np.where(index < 0, 0.0, value)


# --- plan view -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """One plan-view geometry: curvature [1/m] (+ = left of s) over ds in [0, length]."""

    s0: float
    length: float
    kind: str
    curvature_start: float = 0.0
    curvature_end: float = 0.0
    curve: ParametricCubic | None = None


@dataclass(frozen=True)
class ParametricCubic:
    """u(p), v(p) cubics in the geometry's local frame (u along the start heading, v to the
    left) for p in [0, p_end]; s along it is the true arc length, scaled so that p_end falls at
    the geometry's length (a file whose length and curve disagree is still read end to end)."""

    u: np.ndarray  # a, b, c, d
    v: np.ndarray
    p_end: float
    length: float
    arc_scale: float  # true arc length per metre of s
    p_table: np.ndarray
    arc_table: np.ndarray

    @classmethod
    def build(cls, u, v, p_end: float, length: float, where: str, scale_to_length: bool):
        """Tabulate the arc length (Gauss-Legendre per interval) for inverting s -> p."""
        u, v = np.asarray(u, float), np.asarray(v, float)
        intervals = max(64, math.ceil(ARC_TABLE_PER_M * max(length, p_end)))
        p = np.linspace(0.0, p_end, intervals + 1)
        pieces = _arc_between(u, v, p[:-1], p[1:])
        arc = np.concatenate([[0.0], np.cumsum(pieces)])
        if np.min(_speed(u, v, np.linspace(0.0, p_end, 4 * intervals + 1))) <= 0:
            raise GeometryError(f"{where}: the cubic has a cusp (its tangent vanishes)")
        scale = arc[-1] / length if scale_to_length and length > 0 else 1.0
        return cls(u, v, p_end, length, scale, p, arc)

    def p_at_arc(self, ds: np.ndarray) -> np.ndarray:
        """p at the arc lengths ds * arc_scale: table, then two Newton steps."""
        target = np.clip(np.asarray(ds, float) * self.arc_scale, 0.0, self.arc_table[-1])
        p = np.interp(target, self.arc_table, self.p_table)
        last = self.p_table.size - 2
        for _ in range(2):
            i = np.clip(np.searchsorted(self.p_table, p, side="right") - 1, 0, last)
            arc = self.arc_table[i] + _arc_between(self.u, self.v, self.p_table[i], p)
            p = np.clip(p - (arc - target) / _speed(self.u, self.v, p), 0.0, self.p_end)
        return p

    def curvature_at_arc(self, ds: np.ndarray) -> np.ndarray:
        """(u'v'' - v'u'') / (u'^2 + v'^2)^1.5 at the p of each ds."""
        p = self.p_at_arc(ds)
        du, dv = _derivative(self.u, p), _derivative(self.v, p)
        ddu, ddv = _second_derivative(self.u, p), _second_derivative(self.v, p)
        return (du * ddv - dv * ddu) / (du**2 + dv**2) ** 1.5


def _derivative(c: np.ndarray, p):
    return c[1] + 2 * c[2] * p + 3 * c[3] * p**2


def _second_derivative(c: np.ndarray, p):
    return 2 * c[2] + 6 * c[3] * p


def _speed(u: np.ndarray, v: np.ndarray, p):
    return np.hypot(_derivative(u, p), _derivative(v, p))


def _arc_between(u: np.ndarray, v: np.ndarray, p0, p1) -> np.ndarray:
    """Arc length from p0 to p1 (arrays), five-point Gauss-Legendre: exact to ~1e-12 over
    intervals a tenth of a metre long."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    half, mid = (p1 - p0) / 2, (p1 + p0) / 2
    points = mid[..., None] + half[..., None] * _GAUSS_X
    return half * np.sum(_GAUSS_W * _speed(u, v, points), axis=-1)


def _segment(element: ET.Element, where: str) -> Segment:
    """One <geometry> with its one child of a known type."""
    s0 = _number(element, "s", where, bound=LENGTH)
    length = _number(element, "length", where, bound=LENGTH)
    where = f"{where} (s = {s0:g} m)"
    if length < 0:
        raise GeometryError(f"{where}: negative length {length:g} m")
    shapes = [child for child in element if child.tag not in ("userData", "include")]
    if len(shapes) != 1:
        found = ", ".join(f"<{c.tag}>" for c in shapes) or "nothing"
        raise GeometryError(f"{where}: needs one of {', '.join(GEOMETRY_TYPES)}; found {found}")
    shape = shapes[0]
    kind = shape.tag
    if kind == "line":
        return Segment(s0, length, kind)
    if kind == "arc":
        return Segment(s0, length, kind, _number(shape, "curvature", where, bound=CURVATURE))
    if kind == "spiral":
        k0 = _number(shape, "curvStart", where, bound=CURVATURE)
        k1 = _number(shape, "curvEnd", where, bound=CURVATURE)
        return Segment(s0, length, kind, k0, k1)
    if kind == "poly3":  # v(u) with u = p: s runs along the curve, no rescaling
        v = [_number(shape, c, where) for c in "abcd"]
        curve = ParametricCubic.build([0, 1, 0, 0], v, length, length, where, False)
        return Segment(s0, length, kind, curve=curve)
    if kind == "paramPoly3":
        u = [_number(shape, f"{c}U", where) for c in "abcd"]
        v = [_number(shape, f"{c}V", where) for c in "abcd"]
        p_range = shape.get("pRange", "normalized")  # 1.4's default, as libOpenDRIVE reads it
        if p_range not in ("arcLength", "normalized"):
            raise GeometryError(f"{where}: pRange {p_range!r} is neither arcLength nor normalized")
        p_end = length if p_range == "arcLength" else 1.0
        curve = ParametricCubic.build(u, v, p_end, length, where, True)
        return Segment(s0, length, kind, curve=curve)
    raise GeometryError(
        f"{where}: unknown geometry type <{kind}> (known: {', '.join(GEOMETRY_TYPES)})"
    )


def _plan_view(road: ET.Element, where: str) -> list[Segment]:
    """The reference line's geometries in order of s, joined end to start."""
    plan = road.find("planView")
    if plan is None:
        raise GeometryError(f"{where}: no <planView> (the reference line)")
    elements = _records(plan, "geometry", where)
    if not elements:
        raise GeometryError(f"{where}: <planView> has no <geometry>")
    segments = sorted(
        (_segment(e, f"{where}: planView geometry {i + 1}") for i, e in enumerate(elements)),
        key=lambda g: g.s0,
    )
    for before, after in zip(segments, segments[1:]):
        end = before.s0 + before.length
        if abs(after.s0 - end) > JOIN_TOLERANCE_M:
            raise GeometryError(
                f"{where}: planView geometry at s = {after.s0:g} m does not join the one"
                f" before it, which ends at s = {end:g} m"
            )
    return [g for g in segments if g.length > 0]


@dataclass(frozen=True)
class PlanView:
    """The reference line's geometries, joined and of length > 0, as arrays: curvature at any
    number of stations in one pass over them (a pass per geometry made 100 000 geometries take
    minutes, growing 3.5 times per doubling)."""

    segments: list[Segment]
    starts: np.ndarray
    lengths: np.ndarray
    curvature_start: np.ndarray
    rate: np.ndarray  # d kappa / ds [1/m^2]: a spiral's, 0 for lines and arcs
    has_curve: np.ndarray  # a poly3 or paramPoly3, evaluated from its cubic

    @classmethod
    def of(cls, segments: list[Segment]) -> PlanView:
        lengths = np.array([g.length for g in segments])
        k0 = np.array([g.curvature_start for g in segments])
        k1 = np.array([g.curvature_end for g in segments])
        spiral = np.array([g.kind == "spiral" for g in segments])
        return cls(
            segments,
            np.array([g.s0 for g in segments]),
            lengths,
            k0,
            np.where(spiral, (k1 - k0) / lengths, 0.0),
            np.array([g.curve is not None for g in segments]),
        )

    @property
    def start(self) -> float:
        return float(self.starts[0])

    @property
    def end(self) -> float:
        return float(self.starts[-1] + self.lengths[-1])

    def curvature(self, s: np.ndarray, along_s: bool) -> np.ndarray:
        """Reference-line curvature at s, from the geometry ahead in travel at a joint: line 0,
        arc constant, spiral linear in ds (a clothoid), cubics from their shape."""
        index = np.clip(_ahead_index(self.starts, s, along_s), 0, self.starts.size - 1)
        ds = np.clip(s - self.starts[index], 0.0, self.lengths[index])
        kappa = self.curvature_start[index] + self.rate[index] * ds
        on_curve = np.flatnonzero(self.has_curve[index])
        for piece, where in _grouped(index[on_curve]):
            at = on_curve[where]
            kappa[at] = self.segments[piece].curve.curvature_at_arc(ds[at])
        return kappa


def _grouped(index: np.ndarray):
    """(piece, positions in index) for each piece index holds, in one sort: a loop over the
    pieces that masks the whole array each time is quadratic."""
    if not index.size:
        return
    if index.min() == index.max():  # one piece: the usual lane section, no sort needed
        yield int(index[0]), np.arange(index.size)
        return
    order = np.argsort(index, kind="stable")
    pieces, first = np.unique(index[order], return_index=True)
    bounds = np.append(first, index.size)
    for k, piece in enumerate(pieces):
        yield int(piece), order[bounds[k] : bounds[k + 1]]


# --- lanes ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class LanePath:
    """Where the chosen lane's centre is across the road (t [m], + = left of s)."""

    lane_id: int
    offset: Cubic
    section_starts: np.ndarray
    widths: list[list[Cubic]]  # per section: lanes from the centre out to the chosen one
    level: np.ndarray  # per section: the lane is kept level (no superelevation, crossfall)

    def t(self, s: np.ndarray, along_s: bool = True) -> np.ndarray:
        """laneOffset plus the inner lanes' widths plus half the lane's own."""
        side = 1.0 if self.lane_id > 0 else -1.0
        index = np.maximum(_ahead_index(self.section_starts, s, along_s), 0)
        inside = np.zeros(s.shape)
        for k, here in _grouped(index):
            w = [width(s[here], along_s) for width in self.widths[k]]
            inside[here] = sum(w[:-1], np.zeros(here.size)) + w[-1] / 2
        return self.offset(s, along_s) + side * inside

    def is_level(self, s: np.ndarray, along_s: bool = True) -> np.ndarray:
        return self.level[np.maximum(_ahead_index(self.section_starts, s, along_s), 0)]


def _lane_ids(section: ET.Element) -> dict[int, ET.Element]:
    lanes = {}
    for group in ("left", "center", "right"):
        for lane in section.findall(f"{group}/lane"):
            try:
                lanes[int(lane.get("id", ""))] = lane
            except ValueError:
                continue
    return lanes


def _lane_path(road: ET.Element, lane_id: int, where: str) -> LanePath:
    """The chosen lane in every lane section; it must run the whole road."""
    lanes = road.find("lanes")
    sections = _records(lanes, "laneSection", where)
    if not sections:
        raise GeometryError(f"{where}: no <lanes>/<laneSection>")
    section_s = [_number(sec, "s", f"{where}: laneSection", bound=LENGTH) for sec in sections]
    order = np.argsort(section_s, kind="stable")
    by_section = [(section_s[i], _lane_ids(sections[i])) for i in order]
    present = sorted({i for _, ids in by_section for i in ids if i != 0})
    if lane_id == 0 or lane_id not in present:
        why = f"no lane {lane_id}" if lane_id else "lane 0 is the centre line, no traffic lane"
        raise GeometryError(
            f"{where}: {why}; the road has lanes {', '.join(map(str, present)) or 'none'}"
        )
    side = 1 if lane_id > 0 else -1
    widths, level = [], []
    for s0, ids in by_section:
        missing = [side * k for k in range(1, abs(lane_id) + 1) if side * k not in ids]
        if missing:
            raise GeometryError(
                f"{where}: lane {missing[0]} is missing from the laneSection at s = {s0:g} m"
                f" (lanes there: {', '.join(map(str, sorted(i for i in ids if i)))}); lane"
                f" {lane_id} must run the whole road"
            )
        chain = [ids[side * k] for k in range(1, abs(lane_id) + 1)]
        widths.append([_width(lane, s0, f"{where}: lane {lane.get('id')}") for lane in chain])
        level.append(chain[-1].get("level", "false").strip().lower() in ("true", "1"))
    offset = Cubic.read(_records(lanes, "laneOffset", where), f"{where}: laneOffset")
    starts = np.array([s0 for s0, _ in by_section])
    return LanePath(lane_id, offset, starts, widths, np.array(level))


def _width(lane: ET.Element, section_s: float, where: str) -> Cubic:
    """A lane's width records (sOffset from its section's start)."""
    records = _records(lane, "width", where)
    if not records and lane.findall("border"):
        raise GeometryError(f"{where}: gives <border> instead of <width>, which is not read")
    return Cubic.read(records, where, offset=section_s, key="sOffset")


@dataclass(frozen=True)
class LaneLength:
    """Distance along the lane's centre from the road's start, x(s) = integral of (1 - t kappa)
    ds (the lane's own width changes do not lengthen it: the reading takes t, not t')."""

    plan: PlanView
    lane: LanePath
    nodes: np.ndarray
    along: np.ndarray  # x at the nodes

    @classmethod
    def build(cls, plan: PlanView, lane: LanePath, step: float, where: str):
        """Gauss-Legendre between nodes that hold every joint, so no step falls inside one."""
        breaks = [*lane.section_starts, *lane.offset.starts]
        breaks += [start for section in lane.widths for width in section for start in width.starts]
        nodes = _integration_nodes(plan, breaks, step)
        table = cls(plan, lane, nodes, np.zeros(nodes.size))
        half, mid = np.diff(nodes) / 2, (nodes[1:] + nodes[:-1]) / 2
        gauss = (mid[:, None] + half[:, None] * _GAUSS_X).ravel()
        stretch = table.stretch(gauss)
        if np.min(stretch) <= 0:
            k = int(np.argmin(stretch))
            raise GeometryError(
                f"{where}: the centre of lane {lane.lane_id} (t = {lane.t(gauss[k : k + 1])[0]:g}"
                f" m) is at or beyond the centre of curvature of the reference line at"
                f" s = {gauss[k]:.6g} m"
            )
        along = np.concatenate([[0.0], np.cumsum(half * (stretch.reshape(-1, 5) @ _GAUSS_W))])
        return cls(plan, lane, nodes, along)

    @property
    def total(self) -> float:
        return float(self.along[-1])

    def stretch(self, s: np.ndarray) -> np.ndarray:
        """dx/ds = 1 - t kappa: the lane's length per metre of reference line."""
        return 1.0 - self.lane.t(s) * self.plan.curvature(s, True)

    def x_at(self, s: np.ndarray) -> np.ndarray:
        """x(s): the table to the node below, Gauss-Legendre from there."""
        i = np.clip(np.searchsorted(self.nodes, s, side="right") - 1, 0, self.nodes.size - 2)
        half, mid = (s - self.nodes[i]) / 2, (s + self.nodes[i]) / 2
        points = mid[:, None] + half[:, None] * _GAUSS_X
        values = self.stretch(points.ravel()).reshape(points.shape)
        return self.along[i] + half * (values @ _GAUSS_W)

    def s_at(self, x: np.ndarray) -> np.ndarray:
        """s(x): the table, then two Newton steps (x(s) is curved wherever t kappa varies)."""
        s = np.interp(x, self.along, self.nodes)
        for _ in range(2):
            s = np.clip(s - (self.x_at(s) - x) / self.stretch(s), self.nodes[0], self.nodes[-1])
        return s


# --- lateral profile -----------------------------------------------------------------------


@dataclass(frozen=True)
class Roll:
    """The road surface's roll angle about s under the lane [rad], + = falling to the right of
    s: superelevation plus the lane side's crossfall."""

    superelevation: Cubic
    crossfall: Cubic  # already for the lane's side, in the superelevation's sign

    def __call__(self, s: np.ndarray, along_s: bool) -> np.ndarray:
        return self.superelevation(s, along_s) + self.crossfall(s, along_s)


def _roll(road: ET.Element, lane_id: int, where: str) -> Roll:
    """Superelevation (roll about s) and the OpenDRIVE 1.4 crossfall records of the lane's side.

    Crossfall falls away from the reference line: on the right side that is a roll to the
    right (+), on the left side a roll to the left (-). Each side has its own sequence of
    records (side="both" belongs to both), as files give left and right records at one s."""
    profile = road.find("lateralProfile")
    if profile is None:
        return Roll(Cubic.read([], where), Cubic.read([], where))
    superelevation = Cubic.read(
        _records(profile, "superelevation", where), f"{where}: superelevation"
    )
    records = _records(profile, "crossfall", where)
    for record in records:
        if record.get("side", "both") not in ("left", "right", "both"):
            raise GeometryError(
                f"{where}: crossfall side {record.get('side')!r} is not left, right or both"
            )
    side_name, sign = ("left", -1.0) if lane_id > 0 else ("right", 1.0)
    mine = [r for r in records if r.get("side", "both") in (side_name, "both")]
    crossfall = Cubic.read(mine, f"{where}: crossfall")
    return Roll(superelevation, Cubic(crossfall.starts, sign * crossfall.coefficients))


# --- the road, sampled ---------------------------------------------------------------------


def _load(path: Path) -> ET.Element:
    """The <OpenDRIVE> root, namespace prefixes dropped (1.8 files may carry one); the file's
    size and its number of elements bounded (limits.py) before the tree outgrows the memory."""
    if not path.is_file():
        raise GeometryError(f"{path}: no such file")
    size = path.stat().st_size
    if size > MAX_OPENDRIVE_BYTES:
        raise GeometryError(
            f"{path}: {size} bytes is more than an OpenDRIVE file may have here,"
            f" {MAX_OPENDRIVE_BYTES} bytes (the tree takes about ten times that); cut the network"
        )
    root = None
    try:
        for count, (_, element) in enumerate(ET.iterparse(path, events=("start",)), 1):
            if count > MAX_OPENDRIVE_ELEMENTS:
                raise GeometryError(
                    f"{path}: more than {MAX_OPENDRIVE_ELEMENTS} XML elements, the most an"
                    " OpenDRIVE file may have here; cut the network"
                )
            if isinstance(element.tag, str) and "}" in element.tag:
                element.tag = element.tag.split("}", 1)[1]
            root = element if root is None else root
    except ET.ParseError as error:
        raise GeometryError(f"{path}: not an OpenDRIVE file (not XML: {error})") from None
    except OSError as error:
        raise GeometryError(f"{path}: cannot be read ({error.strerror or error})") from None
    if root.tag != "OpenDRIVE":
        raise GeometryError(f"{path}: not an OpenDRIVE file (its root is <{root.tag}>)")
    return root


def _listed(ids: list[str]) -> str:
    shown = ", ".join(repr(i) for i in ids[:MAX_IDS_LISTED])
    return shown + (f", ... ({len(ids)} in all)" if len(ids) > MAX_IDS_LISTED else "")


def _select_road(root: ET.Element, road_id: str | None, path: Path) -> ET.Element:
    """The one road, or the one asked for by id."""
    roads = root.findall("road")
    ids = [str(r.get("id")) for r in roads]
    if not roads:
        raise GeometryError(f"{path}: the file has no <road>")
    if road_id is None:
        if len(roads) == 1:
            return roads[0]
        raise GeometryError(
            f"{path}: the file has {len(roads)} roads, name one (--road-id): ids {_listed(ids)}"
        )
    if str(road_id) not in ids:
        raise GeometryError(
            f"{path}: no road with id {str(road_id)!r}; the file has road ids {_listed(ids)}"
        )
    return roads[ids.index(str(road_id))]


def _travels_along_s(road: ET.Element, lane_id: int, where: str) -> bool:
    """Right lanes go along s under right-hand traffic, left lanes under left-hand traffic."""
    rule = (road.get("rule") or "RHT").strip().upper()
    if rule not in ("RHT", "LHT"):
        raise GeometryError(f"{where}: traffic rule {road.get('rule')!r} is neither RHT nor LHT")
    return (lane_id < 0) if rule == "RHT" else (lane_id > 0)


def _integration_nodes(plan: PlanView, breaks: list[float], step: float) -> np.ndarray:
    """s nodes from the road's start to its end with every joint and record start among them, so
    that Gauss points never straddle a step in curvature or width; at most `step` apart."""
    start, end = plan.start, plan.end
    inner = np.array([b for b in breaks if start < b < end], dtype=float)
    joints = np.unique(np.concatenate([plan.starts, [end], inner]))
    widths = np.diff(joints)
    counts = np.maximum(1, np.ceil(widths / step)).astype(int)
    piece = np.repeat(np.arange(widths.size), counts)
    within = np.arange(piece.size) - np.repeat(np.cumsum(counts) - counts, counts)
    nodes = joints[piece] + within * (widths[piece] / counts[piece])  # as np.linspace
    return np.append(nodes, end)


def _check_stations(length_m: float, spacing_m: float, where: str, what: str) -> None:
    """Refuse more stations than MAX_OPENDRIVE_STATIONS before any is made: along the reference
    line (the integration nodes, at half the spacing) and along the lane (its stations)."""
    stations = length_m / spacing_m
    if stations > MAX_OPENDRIVE_STATIONS:
        raise GeometryError(
            f"{where}: {what} of {length_m:g} m at {spacing_m:g} m is {stations:.3g} stations,"
            f" more than the {MAX_OPENDRIVE_STATIONS} read from one lane; take a larger spacing"
        )


def _stations(length: float, spacing: float) -> np.ndarray:
    """0, spacing, 2 spacing, ... and the end itself."""
    x = np.arange(math.floor(length / spacing + 1e-9) + 1) * spacing
    if length - x[-1] > 1e-9 * max(1.0, length):
        x = np.append(x, length)
    x[-1] = length
    return x


def read_opendrive(
    path: str | Path, road_id: str | None = None, lane_id: int = -1, spacing_m: float = 1.0
) -> RoadGeometry:
    """Crossfall and curvature along one lane of one OpenDRIVE road, as the vehicle meets them.

    x [m] is the distance along the lane's centre from where travel starts (the road's end for
    a lane that runs against s), every spacing_m and at the end. Bad input of any kind is one
    GeometryError line naming the file."""
    path = Path(path)
    if not (isinstance(spacing_m, int | float) and math.isfinite(spacing_m) and spacing_m > 0):
        raise GeometryError(f"{path}: spacing_m must be a positive number of metres")
    spacing_m = float(spacing_m)  # an int would make the stations integers
    if isinstance(lane_id, bool) or not isinstance(lane_id, int | np.integer):
        raise GeometryError(f"{path}: lane_id must be an integer, got {lane_id!r}")
    root = _load(path)
    road = _select_road(root, road_id, path)
    where = f"{path}: road {road.get('id')!r}"
    segments = _plan_view(road, where)
    if not segments:
        raise GeometryError(f"{where}: the reference line has zero length")
    plan = PlanView.of(segments)
    _check_stations(plan.end - plan.start, spacing_m, where, "a reference line")
    lane = _lane_path(road, int(lane_id), where)
    roll = _roll(road, int(lane_id), where)
    elevation_records = _records(road, "elevationProfile/elevation", where)
    elevation = Cubic.read(elevation_records, f"{where}: elevation")
    along_s = _travels_along_s(road, int(lane_id), where)

    lane_length = LaneLength.build(plan, lane, min(MAX_STEP_M, spacing_m / 2), where)
    length = lane_length.total
    _check_stations(length, spacing_m, where, f"lane {lane_id}")
    x = _stations(length, spacing_m)
    s = lane_length.s_at(x if along_s else length - x)
    t = lane.t(s, along_s)
    kappa = plan.curvature(s, along_s)
    kappa_lane = kappa / (1.0 - t * kappa)
    angle = np.where(lane.is_level(s, along_s), 0.0, roll(s, along_s))
    direction = 1.0 if along_s else -1.0
    # Along s, a roll to the right (+) lowers the right side: crossfall (+ = left lower) is
    # -tan(roll); against s the traveller's left is the right of s, so both signs flip.
    crossfall = -direction * np.tan(angle)
    grade = direction * elevation(s, along_s, derivative=True) / (1.0 - t * kappa)
    metadata = {
        "format": "ASAM OpenDRIVE",
        "file": str(path),
        "opendrive_version": _version(root),
        "road_id": str(road.get("id")),
        "lane_id": int(lane_id),
        "rule": (road.get("rule") or "RHT").upper(),
        "travel": "along s" if along_s else "against s",
        "spacing_m": float(spacing_m),
        "reference_length_m": float(lane_length.nodes[-1] - lane_length.nodes[0]),
        "path_length_m": length,
        "s_m": s.tolist(),
        "lane_t_m": t.tolist(),
        "elevation_m": elevation(s, along_s).tolist(),
        "grade": grade.tolist(),
        "not_used": _not_used(road, bool(elevation_records)),
    }
    source = f"{path} road {road.get('id')} lane {lane_id}"
    return RoadGeometry(x, crossfall, direction * kappa_lane, source, metadata)


def _version(root: ET.Element) -> str:
    header = root.find("header")
    if header is None:
        return "unknown"
    return f"{header.get('revMajor', '?')}.{header.get('revMinor', '?')}"


def _not_used(road: ET.Element, has_elevation: bool) -> list[str]:
    """What the file describes that the vehicle models do not take, for the record."""
    found = []
    if has_elevation:
        found.append("elevation (grade): in elevation_m and grade only; the models have no grade")
    if road.find("lateralProfile/shape") is not None:
        found.append("lateralProfile/shape (a cross-section shape beyond one slope)")
    if road.find("lanes/laneSection//lane/height") is not None:
        found.append("lane height offsets")
    if road.find("surface/CRG") is not None:
        found.append("surface/CRG (read OpenCRG files on their own)")
    return found
