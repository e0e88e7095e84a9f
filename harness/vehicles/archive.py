"""Zip archives (FMUs, SSP packages and the FMUs inside them), checked before anything unpacks.

An archive's entry names are paths that its reader writes to. A hostile one names an entry
`../../x`, `/etc/x` or `a\\..\\x`, makes it a symlink, or a file and a folder of one name, so
that a host that unpacks it writes outside its folder (zip-slip) or fails half-way; or it
declares sizes that unpack to far more than it holds (a zip bomb). libcosim, for one, unpacks
an SSP without such checks. So every archive the harness opens, and every package or FMU it
hands on, passes `check_archive` first: each entry is read through once, which also makes
zipfile hold the local header's name against the central directory's and the bytes against
the declared size and CRC. `checked_copy` and `checked_bytes` write a fresh archive of the
checked entries (the FMUs inside checked and rewritten the same way, within one budget), so a
host that parses zips in its own way (from the first local header, say) sees just the entries
the check saw.
"""

from __future__ import annotations

import io
import stat
import zipfile
from pathlib import Path, PurePosixPath

from ..atomic_file import write_atomically
from .fmu_archive import fixed_zip

#: What one archive may unpack to, the FMUs inside a package included, and hold: far above any
#: vehicle or road FMU (a road of the harness's largest length, 10 million samples, is about
#: 0.5 GB of CSV).
MAX_UNPACKED_BYTES = 2**30
MAX_ENTRIES = 10_000
_CHUNK_BYTES = 1 << 20


class ArchiveError(ValueError):
    """An archive that is not a zip, or whose entries could write outside its folder or unpack
    to more than the limits; reported in one line, exit code 2."""


def entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why an entry must not be unpacked, or None."""
    name = info.filename
    parts = PurePosixPath(name).parts
    if not name or "\x00" in name:
        return "has an empty name or a NUL byte in it"
    if "\\" in name:
        return "contains a backslash (a Windows path separator)"
    if name.startswith("/"):
        return "is an absolute path"
    if not parts:
        return "names the archive's own folder"
    if ":" in parts[0]:
        return "starts with a drive letter or device"
    if ".." in parts:
        return "contains '..' (it would unpack outside the folder)"
    if info.flag_bits & 0x1:
        return "is encrypted"
    kind = stat.S_IFMT(info.external_attr >> 16)
    if kind == stat.S_IFLNK:
        return "is a symbolic link"
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "is not a file or a folder (a device, FIFO or socket)"
    return None


def check_archive(path: Path, what: str = "archive") -> list[zipfile.ZipInfo]:
    """The entries of the zip at path, each read through once; ArchiveError naming the first
    entry that is unsafe, damaged or beyond the limits."""
    path = Path(path)
    if path.is_dir():
        raise ArchiveError(f"{what} {path}: is a folder, not a zip archive")
    if not path.is_file():
        raise ArchiveError(f"{what} {path}: no such file")
    entries, _ = _checked_entries(path, f"{what} {path}", MAX_UNPACKED_BYTES)
    return entries


def _checked_entries(
    source: Path | io.BytesIO, label: str, budget: int
) -> tuple[list[zipfile.ZipInfo], int]:
    """(entries, bytes they unpack to); ArchiveError if they are unsafe or pass budget."""
    try:
        archive = zipfile.ZipFile(source)
    except (zipfile.BadZipFile, OSError, ValueError) as error:
        raise ArchiveError(f"{label}: not a zip archive ({error})") from None
    with archive:
        entries = archive.infolist()
        if len(entries) > MAX_ENTRIES:
            raise ArchiveError(f"{label}: {len(entries)} entries, more than {MAX_ENTRIES}")
        seen: set[str] = set()
        files: set[str] = set()
        folders: set[str] = set()
        declared = 0
        for info in entries:
            if problem := entry_problem(info):
                raise ArchiveError(f"{label}: entry {info.filename!r} {problem}")
            path = PurePosixPath(info.filename)
            name = str(path)
            if name in seen:
                raise ArchiveError(f"{label}: entry {info.filename!r} appears twice")
            seen.add(name)
            (folders if info.is_dir() else files).add(name)
            folders.update(str(parent) for parent in path.parents if str(parent) != ".")
            declared += info.file_size
            if declared > budget:
                raise ArchiveError(
                    f"{label}: unpacks to more than {MAX_UNPACKED_BYTES / 2**30:g} GiB"
                    f" (entry {info.filename!r} declares {info.file_size} bytes)"
                )
        if clash := sorted(files & folders):
            raise ArchiveError(f"{label}: entry {clash[0]!r} is both a file and a folder")
        for info in entries:  # zipfile reads no more than the declared size: a bomb stops there
            try:
                with archive.open(info) as stream:
                    while stream.read(_CHUNK_BYTES):
                        pass
            except (zipfile.BadZipFile, OSError, EOFError, RuntimeError) as error:
                raise ArchiveError(
                    f"{label}: entry {info.filename!r} is damaged ({error})"
                ) from None
            except NotImplementedError as error:  # a compression method zipfile lacks
                raise ArchiveError(f"{label}: entry {info.filename!r}: {error}") from None
    return entries, declared


def extract_checked(path: Path, folder: Path, what: str = "FMU") -> Path:
    """Unpack a checked archive into folder and return folder."""
    entries = check_archive(path, what)
    with zipfile.ZipFile(path) as archive:
        for info in entries:
            archive.extract(info, folder)
    return Path(folder)


def check_nested(data: bytes, label: str) -> None:
    """Refuse an archive held in memory (an FMU inside a package) as check_archive does a file,
    label naming it for the user (ArchiveError)."""
    _checked_entries(io.BytesIO(data), label, MAX_UNPACKED_BYTES)


def checked_bytes(path: Path, what: str = "FMU") -> bytes:
    """A fresh archive of the checked entries of path, each FMU inside it checked and rewritten
    the same way; all of it unpacks to at most MAX_UNPACKED_BYTES."""
    entries = check_archive(path, what)
    budget = MAX_UNPACKED_BYTES
    copied: dict[str, bytes] = {}
    with zipfile.ZipFile(path) as archive:
        for info in (i for i in entries if not i.is_dir()):
            data = archive.read(info)
            budget -= len(data)
            if info.filename.lower().endswith(".fmu"):
                label = f"FMU {info.filename!r} in {what} {path}"
                data, unpacked = _rewritten(data, label, budget)
                budget -= unpacked
            copied[info.filename] = data
    return fixed_zip(copied)


def checked_copy(path: Path, target: Path, what: str = "SSP package") -> Path:
    """checked_bytes of path written to target; returns target."""
    return write_atomically(Path(target), checked_bytes(path, what))


def _rewritten(fmu: bytes, label: str, budget: int) -> tuple[bytes, int]:
    entries, unpacked = _checked_entries(io.BytesIO(fmu), label, budget)
    with zipfile.ZipFile(io.BytesIO(fmu)) as archive:
        files = {i.filename: archive.read(i) for i in entries if not i.is_dir()}
    return fixed_zip(files), unpacked
