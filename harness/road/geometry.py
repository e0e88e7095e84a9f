"""Road geometry along the path: crossfall and plan-view curvature per station.

The vehicle FMUs take both as inputs under the first axle (`road_crossfall` [1], + = left side
lower, added to the parameter `crossfall`; `road_curvature` [1/m], + = curving left) and delay
them to every axle, as they do the road heights. A `RoadGeometry` is what every source of road
geometry (a geometry CSV, an OpenCRG surface, an OpenDRIVE road) is turned into, so that the
runs, the road FMU and the studies take one thing.
"""

from __future__ import annotations

import math
import stat
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..vehicles.contract import MAX_ABS_CROSSFALL
from .limits import MAX_GEOMETRY_BYTES, MAX_GEOMETRY_LINE_BYTES, MAX_SAMPLES
from .profile_io import CSV_CHUNK_ROWS, TextFile

#: Sharpest path the models are meant for: a 10 m radius (a hairpin); beyond it the vehicle's
#: own length and steering geometry, which the models do not have, decide the loads.
MAX_ABS_CURVATURE_1_M = 0.1
COLUMNS = ("x", "crossfall", "curvature")


class GeometryError(ValueError):
    """Road geometry that cannot be used; the message names the source and the problem."""


@dataclass(frozen=True)
class RoadGeometry:
    """Crossfall [1] (+ = left side lower) and path curvature [1/m] (+ = curving left) at
    strictly increasing stations x [m], linear between stations."""

    x_m: np.ndarray
    crossfall: np.ndarray
    curvature_1_m: np.ndarray
    source: str = "geometry"
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("x_m", "crossfall", "curvature_1_m"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        check_geometry(self)

    @classmethod
    def constant(
        cls, crossfall: float = 0.0, curvature_1_m: float = 0.0, source: str = "constant"
    ) -> RoadGeometry:
        """A road with one crossfall and one curvature everywhere."""
        x = np.array([-math.inf, math.inf])
        return cls(x, np.full(2, crossfall), np.full(2, curvature_1_m), source)

    def at(self, x_m) -> tuple[np.ndarray, np.ndarray]:
        """(crossfall, curvature) at stations x_m, linear between the geometry's stations.

        A geometry that starts at the test section (x <= 0) holds its first values over a
        road's lead-in (x < 0: the generator's 50 m of road before the section, which an
        OpenDRIVE or CRG geometry, starting at 0, does not have). Any other station outside
        the geometry is refused: a road longer than it would otherwise be continued silently."""
        x = np.asarray(x_m, dtype=float)
        if np.isfinite(self.x_m[0]) and x.size:
            low, high = float(np.min(x)), float(np.max(x))
            tolerance = 1e-9 * max(1.0, abs(low), abs(high))
            if self.x_m[0] <= tolerance:  # the lead-in, x < 0, takes the first values
                low = max(low, min(0.0, float(self.x_m[0])))
            if low < self.x_m[0] - tolerance or high > self.x_m[-1] + tolerance:
                raise GeometryError(
                    f"{self.source}: the geometry covers x = {self.x_m[0]:g} to"
                    f" {self.x_m[-1]:g} m, the run needs {low:g} to {high:g} m"
                )
        if not np.isfinite(self.x_m[0]):  # constant
            return np.full(x.shape, self.crossfall[0]), np.full(x.shape, self.curvature_1_m[0])
        # np.interp holds the first values below the first station: only the lead-in gets there
        return (
            np.interp(x, self.x_m, self.crossfall),
            np.interp(x, self.x_m, self.curvature_1_m),
        )

    @property
    def is_straight_and_constant(self) -> bool:
        """True where every run over it equals one with the crossfall parameter alone."""
        return bool(np.all(self.crossfall == self.crossfall[0]) and np.all(self.curvature_1_m == 0))


def check_geometry(geometry: RoadGeometry) -> None:
    """Refuse geometry the vehicle models cannot take, naming the first bad station."""
    x, crossfall, curvature = geometry.x_m, geometry.crossfall, geometry.curvature_1_m
    where = geometry.source
    if not (x.ndim == crossfall.ndim == curvature.ndim == 1):
        raise GeometryError(f"{where}: x, crossfall and curvature must be 1-D")
    if not (x.size == crossfall.size == curvature.size) or x.size < 2:
        raise GeometryError(
            f"{where}: needs at least two stations with one crossfall and one curvature each,"
            f" got {x.size}, {crossfall.size} and {curvature.size} values"
        )
    constant = x.size == 2 and bool(np.all(np.isinf(x))) and x[0] < 0 < x[1]
    for name, values in (("x", x), ("crossfall", crossfall), ("curvature", curvature)):
        bad = ~np.isfinite(values) if not (name == "x" and constant) else np.zeros(x.size, bool)
        if bad.any():
            k = int(np.argmax(bad))
            at = "" if name == "x" else f" at x = {x[k]:g} m"
            raise GeometryError(
                f"{where}: {name} is {values[k]}{at} (row {k + 1}): not a finite number"
            )
    steps = np.diff(x)
    if np.any(~(steps > 0)):
        k = int(np.argmax(~(steps > 0)))
        raise GeometryError(
            f"{where}: x must increase strictly; x = {x[k + 1]:g} m follows {x[k]:g} m"
        )
    limits = (
        ("crossfall", crossfall, MAX_ABS_CROSSFALL, "15 %, the models' small-angle range"),
        ("curvature", curvature, MAX_ABS_CURVATURE_1_M, "1/10 m, a 10 m radius"),
    )
    for name, values, limit, meaning in limits:
        over = np.abs(values) > limit
        if over.any():
            k = int(np.argmax(over))
            raise GeometryError(
                f"{where}: {name} {values[k]:g} at x = {x[k]:g} m is beyond +-{limit:g} ({meaning})"
            )


def read_geometry_csv(path: str | Path) -> RoadGeometry:
    """A plain CSV with the columns x [m], crossfall [1], curvature [1/m].

    Bounded like a profile (limits.py): the file's size before it is opened, every line as it is
    read (a header line of 200 000 columns took pandas minutes), the rows a chunk at a time."""
    path = Path(path)
    if problem := _file_problem(path):
        raise GeometryError(f"{path}: {problem}")
    parts: dict[str, list[np.ndarray]] = {name: [] for name in COLUMNS}
    try:
        with (
            TextFile(path, MAX_GEOMETRY_LINE_BYTES, "geometry CSV", _FORMAT, GeometryError) as text,
            pd.read_csv(
                text,
                comment="#",
                skip_blank_lines=True,
                dtype=str,
                keep_default_na=False,
                chunksize=CSV_CHUNK_ROWS,
            ) as chunks,
        ):
            offset = 0
            for table in chunks:
                _add_chunk(path, table, offset, parts)
                offset += len(table)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise GeometryError(f"{path}: not a readable CSV ({error})") from error
    if not parts["x"]:
        raise GeometryError(f"{path}: the geometry CSV has a header but no data rows")
    columns = {name: np.concatenate(values) for name, values in parts.items()}
    return RoadGeometry(columns["x"], columns["crossfall"], columns["curvature"], str(path))


_FORMAT = "a geometry CSV (x,crossfall,curvature)"


def _file_problem(path: Path) -> str | None:
    """Why path cannot be a geometry CSV, from its file system entry alone (a FIFO would block
    the reader, a device or a huge file would be read without end)."""
    try:
        info = path.stat()
    except (OSError, ValueError):
        return "no such file"
    if stat.S_ISDIR(info.st_mode):
        return "is a folder, not a geometry CSV"
    if not stat.S_ISREG(info.st_mode):
        return "not a regular file (a FIFO or a device); give a CSV file"
    if info.st_size > MAX_GEOMETRY_BYTES:
        return (
            f"{info.st_size} bytes is more than a geometry CSV may have, {MAX_GEOMETRY_BYTES}"
            f" bytes (a station per 10 mm over the longest road, {MAX_SAMPLES} stations)"
        )
    return None


def _add_chunk(path: Path, table: pd.DataFrame, offset: int, parts: dict) -> None:
    """One chunk of data rows (the first of them row `offset`, from 0) as numbers; a missing or
    non-numeric value is refused naming its column and data row."""
    table.columns = [str(c).strip().lower() for c in table.columns]
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise GeometryError(
            f"{path}: a geometry CSV needs the columns x,crossfall,curvature; missing"
            f" {', '.join(missing)}"
        )
    for name in COLUMNS:
        text = table[name].str.strip()
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
        empty = (text == "").to_numpy()
        non_numeric = np.isnan(values) & ~text.str.lower().isin(["", "nan"]).to_numpy()
        for problem, bad in (("missing value", empty), ("non-numeric value", non_numeric)):
            if bad.any():
                row = int(np.argmax(bad))
                shown = f" {text.iloc[row]!r}" if problem == "non-numeric value" else ""
                raise GeometryError(
                    f"{path}: {problem}{shown} in column '{name}' at data row {offset + row + 1}"
                )
        parts[name].append(values)


def geometry_csv_text(geometry: RoadGeometry) -> str:
    """The geometry as plain CSV x,crossfall,curvature."""
    table = pd.DataFrame(
        {"x": geometry.x_m, "crossfall": geometry.crossfall, "curvature": geometry.curvature_1_m}
    )
    return table.to_csv(index=False, float_format="%.10g", lineterminator="\n")


def write_geometry_csv(geometry: RoadGeometry, path: str | Path) -> Path:
    """Write x,crossfall,curvature as plain CSV (atomically)."""
    return write_atomically(Path(path), geometry_csv_text(geometry))
