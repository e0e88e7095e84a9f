"""Hostile archives: no FMU or SSP package the harness reads or hands to a host writes outside
its folder, and each is refused in one line with exit code 2 (harness/vehicles/archive.py).

Each crafted archive aims at a watched file outside any folder the harness or a host unpacks
into; the tests hold that file's bytes and time stamp, and the folder it is in, unchanged.
"""

from __future__ import annotations

import io
import stat
import warnings
import zipfile
from pathlib import Path

import pytest
from helpers import one_line_refusal, run_harness, small_system

from harness.vehicles import archive
from harness.vehicles.archive import ArchiveError, check_archive, checked_copy

HOSTS = ("fmpy", "libcosim", "ecos")


class Victim:
    """A file a hostile archive tries to overwrite (or to create a sibling of)."""

    def __init__(self, folder: Path) -> None:
        folder.mkdir()
        self.path = folder / "victim.txt"
        self.path.write_text("original\n")
        self.before = self._state()

    def _state(self):
        listing = sorted(p.name for p in self.path.parent.iterdir())
        return listing, self.path.read_bytes(), self.path.stat().st_mtime_ns

    def untouched(self) -> bool:
        return self._state() == self.before

    def climbing_name(self) -> str:
        """An entry name that climbs from any folder to the victim: ../../../..(...)/victim."""
        return "../" * 40 + str(self.path).lstrip("/")


def with_entries(source: Path, target: Path, extra: list[tuple[zipfile.ZipInfo | str, bytes]]):
    """A copy of the zip at source with extra entries appended (the original ones first)."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for info in original.infolist():
            copy.writestr(info, original.read(info))
        for name, data in extra:
            copy.writestr(name, data)
    return target


def symlink_entry(name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name)
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    info.create_system = 3  # Unix: the mode bits are meant as such
    return info


def zip_bomb_entries(target: Path, source: Path) -> Path:
    """source plus one entry of zeros that unpacks beyond archive.MAX_UNPACKED_BYTES (about
    5 MB on disk)."""
    with_entries(source, target, [])
    with (
        zipfile.ZipFile(target, "a", zipfile.ZIP_DEFLATED, compresslevel=1) as bomb,
        bomb.open("resources/zeros.bin", "w", force_zip64=True) as stream,
    ):
        chunk = bytes(1 << 22)
        for _ in range(archive.MAX_UNPACKED_BYTES // len(chunk) + 8):
            stream.write(chunk)
    return target


@pytest.fixture(scope="module")
def good_system(tmp_path_factory, road_fmu, native_fmu) -> Path:
    return small_system(tmp_path_factory.mktemp("good"), road_fmu, native_fmu)


def _inner_fmu_with(system: Path, target: Path, extra) -> Path:
    """system with its vehicle FMU (resources/Truck9DoFNative.fmu) carrying extra entries."""
    with zipfile.ZipFile(system) as package:
        entries = {i.filename: package.read(i) for i in package.infolist()}
    vehicle = "resources/Truck9DoFNative.fmu"
    fmu = target.with_suffix(".inner.fmu")
    fmu.write_bytes(entries[vehicle])
    entries[vehicle] = with_entries(fmu, target.with_suffix(".evil.fmu"), extra).read_bytes()
    with zipfile.ZipFile(target, "w") as copy:
        for name, data in entries.items():
            copy.writestr(name, data)
    return target


CRAFTED = {
    "outer ../ entry": lambda s, t, v: with_entries(s, t, [(v.climbing_name(), b"pwned\n")]),
    "../ entry in the vehicle FMU": lambda s, t, v: _inner_fmu_with(
        s, t, [(v.climbing_name(), b"pwned\n")]
    ),
    "absolute entry": lambda s, t, v: with_entries(s, t, [(str(v.path), b"pwned\n")]),
    "symlink entry": lambda s, t, v: with_entries(
        s,
        t,
        [
            (symlink_entry("resources/link"), str(v.path.parent).encode()),
            ("resources/link/victim.txt", b"pwned\n"),
        ],
    ),
    "backslash entry": lambda s, t, v: with_entries(
        s, t, [("resources\\..\\..\\victim.txt", b"pwned\n")]
    ),
}

WHY = {
    "outer ../ entry": "contains '..'",
    "../ entry in the vehicle FMU": "contains '..'",
    "absolute entry": "is an absolute path",
    "symlink entry": "is a symbolic link",
    "backslash entry": "contains a backslash",
}


@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.parametrize("case", list(CRAFTED))
def test_ssp_check_refuses_a_hostile_package_before_any_host_sees_it(
    good_system, tmp_path, case, host
):
    victim = Victim(tmp_path / "outside")
    evil = CRAFTED[case](good_system, tmp_path / "evil.ssp", victim)
    done = run_harness("ssp-check", evil, "--host", host, timeout=300)
    one_line_refusal(done, WHY[case])
    assert victim.untouched()


def test_ssp_check_refuses_a_zip_bomb_in_every_host(good_system, tmp_path):
    victim = Victim(tmp_path / "outside")
    bomb = zip_bomb_entries(tmp_path / "bomb.ssp", good_system)
    done = run_harness("ssp-check", bomb, *(f"--host={h}" for h in HOSTS), timeout=300)
    one_line_refusal(done, "unpacks to more than 1 GiB")
    assert victim.untouched()


@pytest.mark.parametrize("case", ["outer ../ entry", "absolute entry", "symlink entry"])
def test_every_command_refuses_a_hostile_vehicle_fmu(native_fmu, tmp_path, case):
    """The FMU paths (drive, sweep, validate, ssp, compare) unpack with the same check."""
    victim = Victim(tmp_path / "outside")
    evil = CRAFTED[case](native_fmu, tmp_path / "evil.fmu", victim)
    road = tmp_path / "road.csv"
    assert run_harness("profile", "--iri", "2", "--length", "30", "--out", road).returncode == 0
    commands = {
        "drive": ("drive", "--road", road, "--fmu", evil),
        "sweep": ("sweep", "--fmu", evil, "--out", tmp_path / "sweep", "--length", "20"),
        "validate": ("validate", "--fmu", evil, "--out", tmp_path / "validation"),
        "ssp": ("ssp", "--road", road, "--fmu", evil, "--out", tmp_path / "x.ssp"),
        "compare": ("compare", "--fmu", evil, "--fmu", native_fmu, "--out", tmp_path / "c"),
    }
    for name, command in commands.items():
        done = run_harness(*command, timeout=300)
        one_line_refusal(done, WHY[case])
        assert victim.untouched(), name
    assert not [p for p in ("x.ssp", "c", "sweep", "validation") if (tmp_path / p).exists()]


def test_a_package_whose_vehicle_is_not_a_zip_is_refused_naming_the_user_s_file(
    good_system, tmp_path
):
    with zipfile.ZipFile(good_system) as package:
        entries = {i.filename: package.read(i) for i in package.infolist()}
    entries["resources/Truck9DoFNative.fmu"] = b"not a zip at all"
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(broken, "w") as copy:
        for name, data in entries.items():
            copy.writestr(name, data)
    done = run_harness("ssp-check", broken, "--host", "fmpy", timeout=120)
    one_line_refusal(done, "not a zip archive")
    assert str(broken) in done.stderr and "/tmp/ssp-check-" not in done.stderr


def test_a_package_without_its_vehicle_fmu_is_refused_naming_the_user_s_file(good_system, tmp_path):
    lacking = tmp_path / "lacking.ssp"
    with zipfile.ZipFile(good_system) as package, zipfile.ZipFile(lacking, "w") as copy:
        for info in package.infolist():
            if info.filename != "resources/Truck9DoFNative.fmu":
                copy.writestr(info, package.read(info))
    done = run_harness("ssp-check", lacking, "--host", "fmpy", timeout=120)
    one_line_refusal(done, "not an FMU in the package")
    assert str(lacking) in done.stderr and "ssp-check-" not in done.stderr


# ----- the check itself, in process ------------------------------------------------------------
def _zip(entries: list[tuple[zipfile.ZipInfo | str, bytes]]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries:
            target.writestr(name, data)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("../x", "contains '..'"),
        ("a/../../x", "contains '..'"),
        ("/etc/x", "is an absolute path"),
        ("C:/x", "drive letter"),
        ("a\\x", "backslash"),
    ],
)
def test_unsafe_names_are_refused(tmp_path, name, why):
    path = tmp_path / "a.zip"
    path.write_bytes(_zip([("modelDescription.xml", b"<x/>"), (name, b"x")]))
    with pytest.raises(ArchiveError, match=why):
        check_archive(path)


def test_a_device_entry_and_a_repeated_name_are_refused(tmp_path):
    fifo = zipfile.ZipInfo("resources/pipe")
    fifo.external_attr = (stat.S_IFIFO | 0o644) << 16
    path = tmp_path / "fifo.zip"
    path.write_bytes(_zip([(fifo, b"")]))
    with pytest.raises(ArchiveError, match="not a file or a folder"):
        check_archive(path)
    with warnings.catch_warnings():  # zipfile warns of what the test makes on purpose
        warnings.simplefilter("ignore", UserWarning)
        path.write_bytes(_zip([("a.txt", b"1"), ("a.txt", b"2")]))
    with pytest.raises(ArchiveError, match="appears twice"):
        check_archive(path)


def test_a_bomb_is_refused_by_what_it_unpacks_to(tmp_path, monkeypatch):
    monkeypatch.setattr(archive, "MAX_UNPACKED_BYTES", 1000)
    path = tmp_path / "bomb.zip"
    path.write_bytes(_zip([("zeros", bytes(1001))]))
    assert path.stat().st_size < 200  # it is small on disk
    with pytest.raises(ArchiveError, match="unpacks to more than"):
        check_archive(path)


def test_an_entry_whose_declared_size_lies_is_refused_as_damaged(tmp_path):
    """zipfile reads no more than the declared size and then checks the CRC: a bomb that
    declares a small size cannot unpack to more."""
    data = bytearray(_zip([("zeros", bytes(100_000))]))
    size = (100_000).to_bytes(4, "little")
    for offset in [i for i in range(len(data) - 3) if data[i : i + 4] == size]:
        data[offset : offset + 4] = (10).to_bytes(4, "little")  # local and central headers
    path = tmp_path / "liar.zip"
    path.write_bytes(bytes(data))
    with pytest.raises(ArchiveError, match="damaged"):
        check_archive(path)


def test_a_checked_copy_holds_the_same_files_and_rewrites_inner_fmus(good_system, tmp_path):
    copy = checked_copy(good_system, tmp_path / "copy.ssp")
    with zipfile.ZipFile(good_system) as a, zipfile.ZipFile(copy) as b:
        assert sorted(a.namelist()) == sorted(b.namelist())
        for name in a.namelist():
            if not name.endswith(".fmu"):
                assert a.read(name) == b.read(name)
            else:
                inner_a = zipfile.ZipFile(io.BytesIO(a.read(name)))
                inner_b = zipfile.ZipFile(io.BytesIO(b.read(name)))
                assert {n: inner_a.read(n) for n in inner_a.namelist()} == {
                    n: inner_b.read(n) for n in inner_b.namelist()
                }


# ----- found by an outside review ----------------------------------------------------------------
def _encrypted_flag(path: Path) -> Path:
    """Set the 'encrypted' bit of the last entry in its local header and central directory."""
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        last = archive.infolist()[-1]
    data[last.header_offset + 6] |= 1  # local file header: general purpose flags
    central = data.rindex(b"PK\x01\x02")  # the last central directory record
    data[central + 8] |= 1
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize(
    ("extra", "why"),
    [
        ([(".", b"")], "has an empty or '.' part"),
        ([("./", b"")], "has an empty or '.' part"),
        ([("resources/a", b"x"), ("resources/a/b", b"y")], "is both a file and a folder"),
        ([("binaries/linux64", b"x")], "is both a file and a folder"),
        ([("resources/x.txt", b"secret")], "is encrypted"),
    ],
)
def test_more_entries_no_fmu_may_have_are_refused_in_one_line(native_fmu, tmp_path, extra, why):
    evil = with_entries(native_fmu, tmp_path / "evil.fmu", extra)
    if why == "is encrypted":
        _encrypted_flag(evil)
    road = tmp_path / "road.csv"
    assert run_harness("profile", "--iri", "2", "--length", "30", "--out", road).returncode == 0
    one_line_refusal(run_harness("drive", "--road", road, "--fmu", evil), why)


def test_ssp_ships_a_checked_copy_of_the_vehicle_not_its_bytes(native_fmu, road_fmu, tmp_path):
    """A hostile zip in front of a good one: Python reads the good one (the last directory),
    a reader that starts at the first local header the hostile one."""
    victim = Victim(tmp_path / "outside")
    hostile = io.BytesIO()
    with zipfile.ZipFile(hostile, "w") as front:
        front.writestr(victim.climbing_name(), b"pwned\n")
    disguised = tmp_path / "Vehicle.fmu"
    disguised.write_bytes(hostile.getvalue() + native_fmu.read_bytes())
    out = tmp_path / "x.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--fmu", disguised, "--road-fmu", road_fmu,
        "--out", out,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(out) as package:
        shipped = package.read("resources/Vehicle.fmu")
    assert not shipped.startswith(hostile.getvalue())
    assert b"pwned" not in shipped and shipped.startswith(b"PK\x03\x04")
    with zipfile.ZipFile(io.BytesIO(shipped)) as vehicle, zipfile.ZipFile(native_fmu) as good:
        assert {i.filename for i in vehicle.infolist()} <= {i.filename for i in good.infolist()}
    assert victim.untouched()


def test_a_vehicle_named_like_the_road_is_refused(native_fmu, road_fmu, tmp_path):
    clash = tmp_path / "RoadProfile.fmu"
    clash.write_bytes(native_fmu.read_bytes())
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--fmu", clash, "--road-fmu", road_fmu,
        "--out", tmp_path / "x.ssp",
    )  # fmt: skip
    one_line_refusal(done, "would replace the road's")
    assert not (tmp_path / "x.ssp").exists()


def _with_ssd(system: Path, target: Path, old: bytes, new: bytes) -> Path:
    with zipfile.ZipFile(system) as package, zipfile.ZipFile(target, "w") as copy:
        for info in package.infolist():
            data = package.read(info)
            if info.filename == "SystemStructure.ssd":
                assert old in data
                data = data.replace(old, new)
            copy.writestr(info, data)
    return target


@pytest.mark.parametrize(
    ("old", "new", "why"),
    [
        (b'source="resources/Truck9DoFNative.fmu"', b'source="resources/"', "not an FMU in"),
        (b'source="resources/RoadProfile.fmu"', b'source="resources/road.bin"', "components"),
    ],
    ids=["vehicle source a folder", "road source not the road FMU"],
)
def test_a_package_whose_components_are_not_ssp_s_is_refused(good_system, tmp_path, old, new, why):
    package = _with_ssd(good_system, tmp_path / "odd.ssp", old, new)
    one_line_refusal(run_harness("ssp-check", package, "--host", "fmpy", timeout=120), why)


def test_the_fmus_inside_a_package_share_its_budget(tmp_path, monkeypatch):
    """Each inner FMU below the limit, all of them together above it: refused (four FMUs of
    1000 MiB each were accepted, in 44 s and 2.2 GB of memory)."""
    monkeypatch.setattr(archive, "MAX_UNPACKED_BYTES", 10_000)
    inner = _zip([("resources/zeros.bin", bytes(4_000))])
    for count, fits in ((2, True), (3, False)):
        package = tmp_path / f"{count}.ssp"
        package.write_bytes(_zip([(f"resources/{n}.fmu", inner) for n in range(count)]))
        if fits:
            checked_copy(package, tmp_path / f"{count}-copy.ssp")
        else:
            with pytest.raises(ArchiveError, match="unpacks to more than"):
                checked_copy(package, tmp_path / f"{count}-copy.ssp")
