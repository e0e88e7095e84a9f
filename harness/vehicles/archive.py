"""Zip archives (FMUs, SSP packages and the archives inside them), checked before anything unpacks.

An archive's entry names are paths that its reader writes to. A hostile one names an entry
`../../x`, `/etc/x` or `a\\..\\x`, makes it a symlink, or a file and a folder of one name, or
two names that are one file where case does not count (Windows, macOS), so that a host that
unpacks it writes outside its folder (zip-slip), over another entry, or fails half-way; or it
declares sizes that unpack to far more than it holds (a zip bomb), or names too long or too
deep for a file system to take. libcosim, for one, unpacks an SSP without such checks. So
every archive the harness opens, and every package or FMU it hands on, passes `check_archive`
first: each entry is read through once, which also makes zipfile hold the local header's name
against the central directory's and the bytes against the declared size and CRC, and every
entry that is itself a zip (by its bytes, whatever its name: an FMU in a package, a zip among an
FMU's resources) is checked the same way, all of them within one budget. `checked_copy` and
`checked_bytes` write a fresh archive of the checked entries, so a host that parses zips in its
own way (from the first local header, say) sees just the entries the check saw. Of the archives
inside, only the ones a host unpacks are rewritten so: the FMUs (each entry whose name ends in
.fmu, in any case, and the ones the caller names, an SSD's components). Every other entry is
copied byte for byte: it is the model's own data (a .npz, a .jar, a script with a zip
appended), which no host unpacks and which a rebuilt zip would change (its stub, order,
compression and modes). The check is linear in the archive's size and its names.

An FMU's modelDescription.xml (by its name as a host finds it: no '.' or empty part, any case)
must be UTF-8 XML, as FMI 3.0 (section 2.4) requires: "It is required that the encoding scheme
is always UTF-8" (FMI 2.0's text was not at hand to quote; its schema files and every FMI 2.0
exporter we know write UTF-8). A reader that decodes another encoding its own way, or not at
all, would see other attributes than the check. Its modelIdentifier names the library every host
loads, so it is held to the standard here too, before any host sees the FMU.
"""

from __future__ import annotations

import io
import stat
import unicodedata
import zipfile
from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree
from xml.parsers.expat import ExpatError, ParserCreate

from ..atomic_file import write_atomically
from .fmu_archive import fixed_zip
from .fmu_identity import model_identifier_problem

#: What one archive may unpack to, the archives inside it included, and hold: far above any
#: vehicle or road FMU (a road of the harness's largest length, 10 million samples, is about
#: 0.5 GB of CSV).
MAX_UNPACKED_BYTES = 2**30
MAX_ENTRIES = 10_000
#: An entry's name: at most this many bytes (UTF-8) and parts, each part at most a file name's
#: 255 bytes (NAME_MAX), so that it unpacks under any folder without ENAMETOOLONG (PATH_MAX is
#: 4096 bytes) or a folder recursion too deep; far above any FMU's names.
MAX_NAME_BYTES = 1024
MAX_NAME_PARTS = 64
MAX_PART_BYTES = 255
#: How deep archives may nest in the one the user gives (a package, its FMU, a zip in that).
MAX_NESTING = 3
_CHUNK_BYTES = 1 << 20
#: How a zip starts: a local file header, an empty archive's end record, a spanned archive.
_ZIP_STARTS = (b"PK\x03\x04", b"PK\x05\x06", b"PK\x07\x08")
_END_RECORD = b"PK\x05\x06"
#: The end record with the longest comment: where zipfile looks for it, at a file's end.
_TAIL_BYTES = 22 + 0xFFFF
#: The name every host reads an FMU's description by, compared as normalised_name leaves it.
MODEL_DESCRIPTION = "modeldescription.xml"
#: How an FMI or SSP file starts if it is UTF-16 or UTF-32 (byte order marks).
_WIDE_MARKS = (b"\xfe\xff", b"\xff\xfe")


class ArchiveError(ValueError):
    """An archive that is not a zip, or whose entries could write outside its folder or unpack
    to more than the limits; reported in one line, exit code 2."""


def entry_problem(info: zipfile.ZipInfo) -> str | None:
    """Why an entry must not be unpacked, or None. The name's size is checked first, so that a
    huge one costs no more than reading it."""
    name = info.filename
    if not name or "\x00" in name:
        return "has an empty name or a NUL byte in it"
    if (count := name.rstrip("/").count("/") + 1) > MAX_NAME_PARTS:
        return f"has {count} path parts, more than {MAX_NAME_PARTS}"
    if (size := len(name.encode("utf-8", "replace"))) > MAX_NAME_BYTES:
        return f"has a name of {size} bytes, more than {MAX_NAME_BYTES}"
    if "\\" in name:
        return "contains a backslash (a Windows path separator)"
    if name.startswith("/"):
        return "is an absolute path"
    parts = (name[:-1] if info.is_dir() else name).split("/")  # a folder's name ends in /
    if ":" in parts[0]:
        return "starts with a drive letter or device"
    if ".." in parts:
        return "contains '..' (it would unpack outside the folder)"
    if "." in parts or "" in parts:
        return "has an empty or '.' part (a reader that normalises it reads another entry's name)"
    if (longest := max(len(p.encode("utf-8", "replace")) for p in parts)) > MAX_PART_BYTES:
        return f"has a part of {longest} bytes, more than {MAX_PART_BYTES} (a file name's limit)"
    if info.flag_bits & 0x1:
        return "is encrypted"
    kind = stat.S_IFMT(info.external_attr >> 16)
    if kind == stat.S_IFLNK:
        return "is a symbolic link"
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        return "is not a file or a folder (a device, FIFO or socket)"
    return None


def check_archive(path: Path, what: str = "archive") -> list[zipfile.ZipInfo]:
    """The entries of the zip at path, each read through once and each archive inside checked;
    ArchiveError naming the first entry that is unsafe, damaged or beyond the limits."""
    entries, _ = _checked_tree(Path(path), _label(Path(path), what), _Budget(), 0, keep=False)
    return entries


def _label(path: Path, what: str) -> str:
    """How messages name the user's archive; ArchiveError when there is no file to check."""
    if path.is_dir():
        raise ArchiveError(f"{what} {path}: is a folder, not a zip archive")
    if not path.is_file():
        raise ArchiveError(f"{what} {path}: no such file")
    return f"{what} {path}"


@dataclass
class _Budget:
    """What an archive, the archives inside it included, may still unpack to and hold."""

    bytes_left: int = field(default_factory=lambda: MAX_UNPACKED_BYTES)
    entries_left: int = field(default_factory=lambda: MAX_ENTRIES)

    def spend(self, entries: list[zipfile.ZipInfo], label: str, depth: int) -> None:
        """Count one archive's entries and the sizes they declare; ArchiveError beyond."""
        self.entries_left -= len(entries)
        if self.entries_left < 0:
            whole = " with the archives it is in" if depth else ""
            raise ArchiveError(f"{label}: {len(entries)} entries, more than {MAX_ENTRIES}{whole}")
        for info in entries:
            self.bytes_left -= info.file_size
            if self.bytes_left < 0:
                raise ArchiveError(
                    f"{label}: unpacks to more than {MAX_UNPACKED_BYTES / 2**30:g} GiB"
                    f" (entry {info.filename!r} declares {info.file_size} bytes)"
                )


def _checked_tree(
    source: Path | io.BytesIO,
    label: str,
    budget: _Budget,
    depth: int,
    keep: bool,
    fmus: Collection[str] = (),
) -> tuple[list[zipfile.ZipInfo], dict[str, bytes]]:
    """(entries, files): the zip's entries, each read through and each archive among them
    checked the same way within budget; with keep, its files' bytes (archive name -> bytes),
    each FMU among them (is_fmu: by its name, or named in fmus) rewritten from its checked
    entries, every other file as it is. ArchiveError if unsafe."""
    try:
        archive = zipfile.ZipFile(source)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
        raise ArchiveError(f"{label}: not a zip archive ({error})") from None
    files: dict[str, bytes] = {}
    with archive:
        entries = archive.infolist()
        budget.spend(entries, label, depth)
        _check_names(entries, label)
        for info in (i for i in entries if not i.is_dir()):
            data = _read_through(archive, info, label, keep)
            if normalised_name(info.filename) == MODEL_DESCRIPTION:
                _check_model_description(data or archive.read(info), info.filename, label)
            if data is not None and _is_zip(data):
                inner = _inner_label(info.filename, label)
                if depth >= MAX_NESTING:
                    raise ArchiveError(f"{inner}: archives nested more than {MAX_NESTING} deep")
                rewrite = keep and (is_fmu(info.filename) or info.filename in fmus)
                _, nested = _checked_tree(io.BytesIO(data), inner, budget, depth + 1, rewrite)
                data = fixed_zip(nested) if rewrite else data
            if keep:
                files[info.filename] = data
    return entries, files


def _read_through(
    archive: zipfile.ZipFile, info: zipfile.ZipInfo, label: str, keep: bool
) -> bytes | None:
    """Read an entry to its end (zipfile reads no more than the declared size, so a bomb stops
    there, and checks the CRC); its bytes if kept or if they may be a zip, else None."""
    head = tail = b""
    try:
        with archive.open(info) as stream:
            if keep:
                return stream.read()
            while chunk := stream.read(_CHUNK_BYTES):
                head = head or chunk[:4]
                tail = (tail + chunk)[-_TAIL_BYTES:]
        if head.startswith(_ZIP_STARTS) or _END_RECORD in tail:
            return archive.read(info)
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError) as error:
        raise ArchiveError(f"{label}: entry {info.filename!r} is damaged ({error})") from None
    except NotImplementedError as error:  # a compression method zipfile lacks
        raise ArchiveError(f"{label}: entry {info.filename!r}: {error}") from None
    return None


def _is_zip(data: bytes) -> bool:
    """Whether some reader takes these bytes for a zip: they start as one (whatever reads
    them from the first local header), or zipfile opens them (from the end record)."""
    if data.startswith(_ZIP_STARTS):
        return True
    if data.rfind(_END_RECORD, max(0, len(data) - _TAIL_BYTES)) < 0:
        return False
    try:
        with zipfile.ZipFile(io.BytesIO(data)):
            return True
    except (zipfile.BadZipFile, OSError, ValueError, EOFError):
        return False


def normalised_name(name: str) -> str:
    """An entry's name as a file system where case does not count (Windows, macOS) takes it:
    two names alike here are one file there."""
    return unicodedata.normalize("NFC", name).casefold()


def is_fmu(name: str) -> bool:
    """Whether a host takes the entry of that name for an FMU (by its extension, in any case)."""
    return name.lower().endswith(".fmu")


class _OtherEncodingError(Exception):
    """A document's XML declaration names an encoding other than UTF-8."""


def _utf8_declared(_version: str, encoding: str | None, _standalone: int) -> None:
    if encoding is not None and encoding.casefold() != "utf-8":
        raise _OtherEncodingError(encoding)


def utf8_xml_problem(xml: bytes, rule: str, **handlers: Callable) -> str | None:
    """Why xml is no UTF-8 XML document (rule: the standard that requires it, said), or
    None. handlers (expat's, StartDoctypeDeclHandler=...) see it parsed; what they raise
    goes to the caller. Read as UTF-8 whatever it declares, so that a declaration of
    another encoding is named as such (xml.etree: 'multi-byte encodings are not supported')."""
    why = f"({rule})"
    if xml.startswith(_WIDE_MARKS) or b"\x00" in xml:
        return f"is not UTF-8 XML: UTF-16 or UTF-32 (a byte order mark or NUL bytes) {why}"
    try:
        xml.decode("utf-8")
    except UnicodeDecodeError as error:
        return f"is not UTF-8 XML (byte {error.start}: {error.reason}) {why}"
    parser = ParserCreate("UTF-8")
    parser.XmlDeclHandler = _utf8_declared
    for name, handler in handlers.items():
        setattr(parser, name, handler)
    try:
        parser.Parse(xml, True)
    except _OtherEncodingError as error:
        return f"declares encoding {error.args[0]!r} {why}"
    except ExpatError as error:
        return f"is not XML ({error}) {why}"
    return None


def _check_model_description(xml: bytes, name: str, label: str) -> None:
    """Refuse an FMU whose modelDescription.xml is no UTF-8 XML (FMI 2.0 and 3.0), or whose
    modelIdentifier (FMI 1.0: on the root; 2.0 and 3.0: on each interface) is no C
    identifier: every host loads binaries/<platform>/<it>.so, and `../../tmp/x` would load a
    library from outside the FMU."""
    if problem := utf8_xml_problem(xml, "FMI 2.0 and 3.0 require UTF-8"):
        raise ArchiveError(f"{label}: {name} {problem}")
    root = ElementTree.fromstring(xml)
    for element in (root, *root):
        identifier = element.get("modelIdentifier")
        if identifier is not None and (problem := model_identifier_problem(identifier)):
            raise ArchiveError(f"{label}: modelIdentifier {identifier!r} {problem}")


def _inner_label(name: str, label: str) -> str:
    """How messages name an archive inside the one label names."""
    suffix = PurePosixPath(name).suffix.lower()
    kind = {".fmu": "FMU", ".ssp": "SSP package"}.get(suffix, "archive")
    return f"{kind} {name!r} in {label}"


@dataclass(slots=True)
class _Node:
    """A file or folder of an archive's tree: as the entry that first named it spelled it."""

    spelling: str
    entry: str
    listed: bool = False  # an entry of its own, not only a folder that entries are in
    file: bool = False
    children: dict[str, _Node] = field(default_factory=dict)


def _check_names(entries: list[zipfile.ZipInfo], label: str) -> None:
    """Refuse an unsafe name, a name twice, a file that is also a folder, and two names that
    are one file where case does not count (Windows, macOS): one walk down a tree of the
    names' parts, linear in the names' length."""
    root = _Node("", "")
    for info in entries:
        if problem := entry_problem(info):
            raise ArchiveError(f"{label}: entry {_shown(info.filename)} {problem}")
        *folders, last = PurePosixPath(info.filename).parts
        node = root
        for part in folders:
            node = _child(node, part, info.filename, label)
            if node.file:
                raise ArchiveError(f"{label}: entry {node.entry!r} is both a file and a folder")
        node = _child(node, last, info.filename, label)
        if node.listed:
            raise ArchiveError(f"{label}: entry {info.filename!r} appears twice")
        if node.children and not info.is_dir():
            raise ArchiveError(f"{label}: entry {info.filename!r} is both a file and a folder")
        node.listed, node.file = True, not info.is_dir()


def _child(node: _Node, part: str, entry: str, label: str) -> _Node:
    """node's child of that name, made if new; ArchiveError if it is spelled otherwise."""
    key = normalised_name(part)
    child = node.children.get(key)
    if child is None:
        child = node.children[key] = _Node(part, entry)
    elif child.spelling != part:  # escaped: NFC and NFD spellings print alike
        raise ArchiveError(
            f"{label}: entries {ascii(child.entry)} and {ascii(entry)} differ only in case or"
            " Unicode normalisation: one file on Windows and macOS"
        )
    return child


def _shown(name: str) -> str:
    """An entry's name for a message: in full, or its start and size if it is huge."""
    return repr(name) if len(name) <= 200 else f"{name[:80]!r}... ({len(name)} characters)"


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
    _checked_tree(io.BytesIO(data), label, _Budget(), 0, keep=False)


def checked_bytes(path: Path, what: str = "FMU", fmus: Collection[str] = ()) -> bytes:
    """A fresh archive of the checked files of path, each archive inside it checked, each FMU
    inside (by its name, or named in fmus: an SSD's components) rewritten the same way and
    every other file copied as it is; all of it unpacks to at most MAX_UNPACKED_BYTES."""
    path = Path(path)
    _, files = _checked_tree(path, _label(path, what), _Budget(), 0, keep=True, fmus=fmus)
    return fixed_zip(files)


def checked_copy(
    path: Path, target: Path, what: str = "SSP package", fmus: Collection[str] = ()
) -> Path:
    """checked_bytes of path written to target; returns target."""
    return write_atomically(Path(target), checked_bytes(path, what, fmus))
