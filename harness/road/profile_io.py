"""Read and write dual-track profiles: plain CSV (x,left,right in m) and the ERD format.

ERD is the text format of UMTRI's RoadRuf that ProVAL and inertial profilers exchange:
line 1 `ERDFILEV2.00`; line 2 the storage line `NCHAN, NSCAN, NSKIP, TYPE, NKEY, DX, X0`;
keyword lines (TITLE, SHORTNAM, UNITSNAM, XUNITS, ...); `END`; then NSCAN rows of NCHAN numbers.
Only the text form is read (binary ERD keeps its data in a separate .bin file).
"""

from __future__ import annotations

import contextlib
import functools
import io
import itertools
import json
import math
import re
import stat
from array import array
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..vehicles.contract import MAX_ROAD_HEIGHT_M
from .generator import RoadProfile
from .limits import (
    FIRST_BLOCK_BYTES,
    MAX_LINE_BYTES,
    MAX_PROFILE_BYTES,
    MAX_SAMPLE_LINE_BYTES,
    MAX_SAMPLES,
)

#: Data rows of a CSV converted to numbers at a time: the text of a whole file as Python strings
#: would take ten times the file's size.
CSV_CHUNK_ROWS = 100_000
#: File types that are no profile, by what stat says of them.
_SPECIAL_FILES = (
    (stat.S_ISFIFO, "FIFO"),
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
    (stat.S_ISSOCK, "socket"),
)
UNIT_SCALE = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254, "ft": 0.3048, "mils": 2.54e-5}


class ProfileFileError(ValueError):
    """A profile file that cannot be used; the message names the file and the problem."""


def read_profile(path: str | Path) -> RoadProfile:
    """Read a .csv or .erd dual-track profile; heights and stations come back in metres."""
    path = Path(path)
    if problem := _file_problem(path):
        raise ProfileFileError(f"{path}: {problem}")
    with TextFile(path) as head:
        head.read(FIRST_BLOCK_BYTES)  # a binary file is refused before it is parsed
    if path.suffix.lower() == ".erd":
        return _read_erd(path)
    return _read_csv(path)


def _file_problem(path: Path) -> str | None:
    """Why path cannot be a profile, judged from its file system entry alone, before it is
    opened (a FIFO would block the open, a device or a huge file would be read without end)."""
    try:
        info = path.stat()
    except (OSError, ValueError):
        return "no such file"
    if stat.S_ISDIR(info.st_mode):
        return "is a folder, not a profile file"
    if not stat.S_ISREG(info.st_mode):
        kind = next((k for test, k in _SPECIAL_FILES if test(info.st_mode)), "special file")
        return f"is a {kind}, not a regular file; a profile is a CSV or ERD file"
    if info.st_size > MAX_PROFILE_BYTES:
        return (
            f"{info.st_size} bytes is more than a profile file may have, {MAX_PROFILE_BYTES}"
            f" bytes ({MAX_SAMPLES // 1_000_000} million samples, the longest road the harness"
            f" makes, at up to {MAX_SAMPLE_LINE_BYTES} bytes a line); split the road"
        )
    return None


class TextFile(io.RawIOBase):
    """The bytes of a text file, checked as they are read: the first NUL byte or line longer
    than max_line_bytes is refused there, before a parser takes a binary file whole. `what` is
    what the file should be, for the message (a profile's words are RoadProfile.fmu's too)."""

    def __init__(
        self,
        path: Path,
        max_line_bytes: int = MAX_LINE_BYTES,
        what: str = "profile",
        formats: str = "a CSV or ERD text profile",
        error: type[ValueError] = ProfileFileError,
    ):
        self.path, self._file = path, path.open("rb", buffering=0)
        self._max_line, self._what, self._formats, self._error = (
            max_line_bytes,
            what,
            formats,
            error,
        )
        self._offset = 0  # of the next byte read
        self._line, self._line_start = 1, 0  # the line that byte is in, and its first byte

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        # a block no longer than the limit: only the line it begins in can exceed it there
        with memoryview(buffer) as view:
            size = self._file.readinto(view[: self._max_line])
            block = bytes(view[:size])
        nul, newline = block.find(b"\0"), block.find(b"\n")
        too_long = self._line_start + self._max_line - self._offset  # the first byte too many
        if too_long >= size or 0 <= newline <= too_long:
            too_long = -1
        if nul >= 0 and (too_long < 0 or nul <= too_long):
            raise self._error(
                f"{self.path}: byte {self._offset + nul} is a NUL byte: a binary file, not"
                f" {self._formats}"
            )
        if too_long >= 0:
            raise self._error(
                f"{self.path}: line {self._line} is longer than {self._max_line} bytes, the"
                f" longest line a {self._what} may have; not {self._formats}"
            )
        if newline >= 0:
            self._line += block.count(b"\n")
            self._line_start = self._offset + block.rfind(b"\n") + 1
        self._offset += size
        return size

    def close(self) -> None:
        self._file.close()
        super().close()


def write_profile(profile: RoadProfile, path: str | Path) -> Path:
    """Write by extension: .erd, otherwise CSV x,left,right [m] with a .json metadata sidecar."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        raise ProfileFileError(f"{path}: write a profile as .csv or .erd (.json is the sidecar)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".erd":
            _write_erd(profile, path)
        else:
            _write_csv(profile, path)
    except OSError as error:
        raise ProfileFileError(f"{path}: cannot write ({error.strerror or error})") from error
    return path


def sidecar(path: Path) -> Path:
    """The metadata file of a CSV profile: road.csv -> road.json."""
    return path.with_suffix(".json")


# ----- CSV ---------------------------------------------------------------------------------------
def _write_csv(profile: RoadProfile, path: Path) -> None:
    """Plain CSV (pandas and spreadsheets read it as is); the metadata go to the sidecar."""
    table = pd.DataFrame({"x": profile.x, "left": profile.left, "right": profile.right})
    write_atomically(path, table.to_csv(index=False, float_format="%.9g", lineterminator="\n"))
    if profile.metadata:
        write_atomically(sidecar(path), json.dumps(profile.metadata, sort_keys=True, indent=1))
    else:
        sidecar(path).unlink(missing_ok=True)


def _read_csv(path: Path) -> RoadProfile:
    """Plain CSV with the metadata in the sidecar, or the older form with a '# {json}' line."""
    with path.open(encoding="utf-8", errors="replace") as handle:
        first = handle.readline(MAX_LINE_BYTES)  # a metadata line, not a file without newlines
    metadata = {}
    header_lines = 1
    if first.startswith("#"):
        header_lines = 2
        with contextlib.suppress(json.JSONDecodeError):
            metadata = json.loads(first[1:]) if first[1:].strip().startswith("{") else {}
    elif sidecar(path).is_file():
        try:
            metadata = json.loads(sidecar(path).read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise ProfileFileError(
                f"{sidecar(path)} (the metadata of {path.name}) is not valid JSON: {error}"
            ) from error
        if not isinstance(metadata, dict):
            raise ProfileFileError(f"{sidecar(path)}: the metadata must be a JSON object")
    line_of = functools.partial(_file_line, path, header_lines)  # read only for a message
    parts: dict[str, list[np.ndarray]] = {"x": [], "left": [], "right": []}
    try:
        with (
            TextFile(path) as text,
            pd.read_csv(
                text,
                skiprows=header_lines - 1,
                dtype=str,
                keep_default_na=False,
                skip_blank_lines=True,
                chunksize=CSV_CHUNK_ROWS,
            ) as chunks,
        ):
            offset = 0
            for table in chunks:
                table.columns = [str(c).strip().lower() for c in table.columns]
                missing = [c for c in parts if c not in table.columns]
                if missing:
                    raise ProfileFileError(
                        f"{path}: needs columns x,left,right; missing {', '.join(missing)}"
                    )
                for name, values in parts.items():
                    values.append(_numbers(table[name], name, offset, path, line_of))
                offset += len(table)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as error:
        raise ProfileFileError(f"{path}: not a readable CSV ({error})") from error
    columns = {name: np.concatenate(values) for name, values in parts.items()}
    metadata.setdefault("source", str(path))
    return _checked(columns["x"], columns["left"], columns["right"], metadata, path, line_of)


def _numbers(
    column: pd.Series, name: str, offset: int, path: Path, line_of: Callable[[int], int]
) -> np.ndarray:
    """One column of a chunk of data rows, the first of them row `offset` (from 0), as
    numbers; a missing or non-numeric value is refused naming its row and line."""
    text = column.fillna("").str.strip()
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    missing_value = (text == "").to_numpy()
    non_numeric = np.isnan(values) & ~text.str.lower().isin(["", "nan"]).to_numpy()
    for problem, bad in (("missing value", missing_value), ("non-numeric value", non_numeric)):
        if bad.any():
            row = int(np.argmax(bad))
            shown = f" {text.iloc[row]!r}" if problem == "non-numeric value" else ""
            raise ProfileFileError(
                f"{path}: {problem}{shown} in column '{name}' at data row {offset + row + 1}"
                f" (line {line_of(offset + row)})"
            )
    return values


def _file_line(path: Path, header_lines: int, row: int) -> int:
    """The file line (from 1) of data row `row` (from 0): pandas skips blank lines, the messages
    do not."""
    with path.open(encoding="utf-8", errors="replace") as handle:
        filled = (n for n, line in enumerate(handle, 1) if n >= header_lines and line.strip())
        return next(itertools.islice(filled, row + 1, None))  # the first is the header


# ----- ERD ---------------------------------------------------------------------------------------
def _write_erd(profile: RoadProfile, path: Path) -> None:
    lines = [
        "ERDFILEV2.00",
        f"{2:5d},{profile.x.size:9d},{1:7d},{-1:7d},{-1:7d},{profile.spacing_m:12.6f},"
        f"{profile.x[0]:12.4f}",
        f"TITLE   {profile.metadata.get('title', 'dual-track road profile')}",
        "SHORTNAMLeft    Right",
        "LONGNAMELeft wheel path elevation  Right wheel path elevation",
        "UNITSNAMm       m",
        "GENNAME Distance",
        "XUNITS  m",
        "COMMENT " + json.dumps(profile.metadata, sort_keys=True),
        "END",
    ]
    body = "\n".join(f"{a: .9e} {b: .9e}" for a, b in zip(profile.left, profile.right))
    write_atomically(path, "\n".join(lines) + "\n" + body + "\n")


def _read_erd(path: Path) -> RoadProfile:
    """The header line by line, then the data streamed into one array: reading costs the
    samples' memory, not the file's."""
    try:
        with io.TextIOWrapper(
            io.BufferedReader(TextFile(path), FIRST_BLOCK_BYTES), encoding="ascii"
        ) as handle:
            head = list(itertools.islice(handle, 3))
            if len(head) < 3 or not head[0].strip().upper().startswith("ERDFILEV"):
                raise ProfileFileError(f"{path}: first line must be 'ERDFILEV2.00'")
            try:
                storage = [float(v) for v in re.split(r"[,\s]+", head[1].strip()) if v]
                n_channels, n_scans, spacing = int(storage[0]), int(storage[1]), storage[5]
                start = storage[6] if len(storage) > 6 else 0.0
            except (ValueError, IndexError) as error:
                raise ProfileFileError(
                    f"{path}: line 2 must be 'NCHAN, NSCAN, NSKIP, TYPE, NKEY, DX, X0'"
                ) from error
            keywords = {}
            line = head[2]
            while line.strip().upper() != "END":
                if line.strip():
                    keywords[line[:8].strip().upper()] = line[8:].rstrip("\n")
                line = next(handle, None)
                if line is None:
                    raise ProfileFileError(f"{path}: no END line closes the header")
            if n_channels < 2:
                raise ProfileFileError(
                    f"{path}: {n_channels} channel(s); a dual-track profile needs 2"
                )
            if not (math.isfinite(spacing) and spacing > 0):
                raise ProfileFileError(f"{path}: sample interval DX must be > 0, got {spacing}")
            values = array("d")
            for line in handle:
                tokens = line.replace(",", " ").split()
                try:
                    values.extend(map(float, tokens))
                except ValueError:
                    bad = next(t for t in tokens if not _is_number(t))
                    raise ProfileFileError(
                        f"{path}: non-numeric value '{bad}' in the data"
                    ) from None
    except UnicodeDecodeError as error:
        raise ProfileFileError(f"{path}: not a text ERD file ({error})") from error
    if len(values) != n_channels * n_scans:
        raise ProfileFileError(
            f"{path}: unequal or truncated tracks: {len(values)} numbers where the header"
            f" promises {n_scans} samples x {n_channels} channels"
        )
    data = np.frombuffer(values, dtype=float).reshape(n_scans, n_channels)
    names = keywords.get("SHORTNAM", "").split()
    left_col, right_col = _track_columns(names)
    units = keywords.get("UNITSNAM", "").split()
    scale = [_unit_scale(units[i] if i < len(units) else "m", path) for i in range(n_channels)]
    x_scale = _unit_scale(
        keywords.get("XUNITS", "m").split()[0] if keywords.get("XUNITS") else "m", path
    )
    x = (start + spacing * np.arange(n_scans)) * x_scale
    metadata = {"source": str(path), "title": keywords.get("TITLE", "").strip()}
    return _checked(
        x,
        data[:, left_col] * scale[left_col],
        data[:, right_col] * scale[right_col],
        metadata,
        path,
    )


def _is_number(text: str) -> bool:
    """Whether float() reads text: finds the token to name once a line has failed."""
    try:
        float(text)
    except ValueError:
        return False
    return True


def _track_columns(names: list[str]) -> tuple[int, int]:
    lowered = [n.lower() for n in names]
    left = next((i for i, n in enumerate(lowered) if n.startswith("l")), 0)
    right = next((i for i, n in enumerate(lowered) if n.startswith("r")), 1)
    return left, right


def _unit_scale(unit: str, path: Path) -> float:
    try:
        return UNIT_SCALE[unit.strip().lower()]
    except KeyError as error:
        raise ProfileFileError(
            f"{path}: unknown unit {unit!r}; known: {', '.join(UNIT_SCALE)}"
        ) from error


# ----- shared checks -------------------------------------------------------------------------
def _checked(
    x, left, right, metadata, path, line_of: Callable[[int], int] | None = None
) -> RoadProfile:
    """Refuse what no road can be; rows are data rows from 1 (and, for CSV, their file lines)."""

    def where(index: int) -> str:
        if line_of is None:
            return f"at sample {index + 1}"
        return f"at data row {index + 1} (line {line_of(index)})"

    if x.size < 2:
        raise ProfileFileError(f"{path}: a profile needs at least 2 samples, got {x.size}")
    for name, track in (("x", x), ("left", left), ("right", right)):
        if not np.all(np.isfinite(track)):
            index = int(np.argmax(~np.isfinite(track)))
            raise ProfileFileError(f"{path}: non-finite {name} {track[index]} {where(index)}")
    for name, track in (("left", left), ("right", right)):
        absurd = np.abs(track) > MAX_ROAD_HEIGHT_M
        if absurd.any():
            index = int(np.argmax(absurd))
            raise ProfileFileError(
                f"{path}: {name} height {track[index]:.6g} m {where(index)} is beyond"
                f" +-{MAX_ROAD_HEIGHT_M:g} m: not a road height in metres (check the units)"
            )
    steps = np.diff(x)
    spacing = float(np.median(steps))
    if spacing <= 0:
        raise ProfileFileError(f"{path}: stations must increase")
    worst = int(np.argmax(np.abs(steps - spacing)))
    if abs(steps[worst] - spacing) > 1e-3 * spacing:
        raise ProfileFileError(
            f"{path}: non-uniform spacing: step {steps[worst]:.6g} m at x = {x[worst]:.6g} m"
            f" where the rest are {spacing:.6g} m"
        )
    metadata = dict(metadata, spacing_m=spacing)
    return RoadProfile(
        x=np.asarray(x, float),
        left=np.asarray(left, float),
        right=np.asarray(right, float),
        metadata=metadata,
    )
