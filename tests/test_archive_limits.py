"""Archives the checker must bound and see through (issue 25: items 3, 5, 6 and 14): entry names
too long or too deep to unpack, names that are one file where case does not count, archives
nested in archives whatever their name, and a modelIdentifier that is no plain file name.

Each test builds its hostile input in tmp_path from an FMU or package built from this checkout.
"""

from __future__ import annotations

import io
import re
import shutil
import subprocess
import time
import unicodedata
import zipfile
from pathlib import Path

import numpy as np
import pytest
from helpers import one_line_refusal, run_harness, small_system
from test_archives import HOSTS, Victim, with_entries

from harness.toolchain.ssp import read_system
from harness.vehicles import archive
from harness.vehicles.archive import ArchiveError, check_archive, checked_bytes, checked_copy

VEHICLE = "resources/Truck9DoFNative.fmu"
ROAD = "resources/RoadProfile.fmu"


def zipped(entries: list[tuple[str, bytes]]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries:
            target.writestr(name, data)
    return buffer.getvalue()


@pytest.fixture(scope="module")
def road(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("road") / "road.csv"
    done = run_harness("profile", "--iri", "2", "--length", "30", "--out", out)
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def system(tmp_path_factory, road_fmu, native_fmu) -> Path:
    return small_system(tmp_path_factory.mktemp("system"), road_fmu, native_fmu)


def drive(road: Path, fmu: Path):
    return run_harness("drive", "--road", road, "--fmu", fmu, timeout=120)


# ----- item 6 and 14: names too long or too deep to unpack ---------------------------------------
LONG_NAMES = {
    "a part of 300 bytes": ("resources/" + "b" * 300, "more than 255"),
    "a path of 5 200 bytes": ("resources/" + ("c" * 200 + "/") * 26 + "x", "bytes, more than"),
    "1 500 parts": ("a/" * 1500 + "x", "parts, more than"),
}


@pytest.mark.parametrize("case", list(LONG_NAMES))
def test_a_name_too_long_or_too_deep_to_unpack_is_refused_by_drive(
    native_fmu, road, tmp_path, case
):
    """Unpacked, these were ENAMETOOLONG or a RecursionError in os.makedirs: exit 1."""
    name, why = LONG_NAMES[case]
    evil = with_entries(native_fmu, tmp_path / "long.fmu", [(name, b"x")])
    one_line_refusal(drive(road, evil), str(evil), why)


def test_a_name_of_32_000_parts_is_refused_at_once(native_fmu, road, tmp_path):
    """One 128 KB name of 32 000 parts took 6.6 s and 1 GB in the checker (quadratic in its
    parts), and via drive ended in a RecursionError."""
    evil = with_entries(native_fmu, tmp_path / "deep.fmu", [("a/" * 32_000 + "x", b"x")])
    started = time.perf_counter()
    with pytest.raises(ArchiveError, match="more than"):
        check_archive(evil)
    assert time.perf_counter() - started < 10.0
    one_line_refusal(drive(road, evil), str(evil))


def test_many_entries_of_long_names_are_checked_in_time_linear_in_the_names(tmp_path):
    """Names at the limits, as many as an archive may hold: checked without building every
    parent folder's name for every entry."""
    part = "p" * 15 + "/"
    names = [f"{n:05d}/" + part * 60 + "x" for n in range(archive.MAX_ENTRIES)]
    path = tmp_path / "wide.zip"
    path.write_bytes(zipped([(name, b"") for name in names]))
    started = time.perf_counter()
    assert len(check_archive(path)) == archive.MAX_ENTRIES
    assert time.perf_counter() - started < 10.0


# ----- item 5: names that are one file where case does not count ---------------------------------
def test_a_vehicle_fmu_with_two_model_descriptions_by_case_is_refused(native_fmu, road, tmp_path):
    """Accepted before: Windows and macOS unpack MODELDESCRIPTION.XML over modelDescription.xml."""
    evil = with_entries(native_fmu, tmp_path / "case.fmu", [("MODELDESCRIPTION.XML", b"<x/>")])
    one_line_refusal(drive(road, evil), str(evil), "MODELDESCRIPTION.XML", "differ only in case")


@pytest.mark.parametrize(
    "names",
    [
        ["resources/RoadProfile.fmu", "resources/roadprofile.fmu"],
        ["Resources/a.txt", "resources/b.txt"],
        ["resources/Data", "resources/data/x.csv"],
    ],
    ids=["two files", "two folders", "a file and a folder"],
)
def test_names_that_differ_only_in_case_are_refused(tmp_path, names):
    path = tmp_path / "case.zip"
    path.write_bytes(zipped([(name, b"1") for name in names]))
    with pytest.raises(ArchiveError, match="differ only in case"):
        check_archive(path)


def test_names_that_differ_only_in_unicode_normalisation_are_refused_and_shown_apart(tmp_path):
    """macOS stores names decomposed (NFD): 'café' in NFC and NFD are one file there. The
    message printed them alike ('differ only in case'); escaped, they look different."""
    nfc = unicodedata.normalize("NFC", "resources/café.csv")
    nfd = unicodedata.normalize("NFD", nfc)
    path = tmp_path / "nfd.zip"
    path.write_bytes(zipped([(nfc, b"1"), (nfd, b"2")]))
    with pytest.raises(ArchiveError, match="differ only in case or Unicode normalisation") as e:
        check_archive(path)
    assert ascii(nfc) in str(e.value) and ascii(nfd) in str(e.value)
    assert ascii(nfc) != ascii(nfd)


def test_a_package_with_two_road_fmus_by_case_is_refused_in_every_host(system, tmp_path):
    with zipfile.ZipFile(system) as package:
        road = package.read("resources/RoadProfile.fmu")
    evil = with_entries(system, tmp_path / "case.ssp", [("resources/roadprofile.fmu", road)])
    hosts = ("--host=fmpy", "--host=libcosim", "--host=ecos")
    done = run_harness("ssp-check", evil, *hosts, timeout=300)
    one_line_refusal(done, str(evil), "differ only in case")


# ----- item 5: archives inside archives, whatever their name -------------------------------------
def _climbing_zip(victim: Victim) -> bytes:
    return zipped([("modelDescription.xml", b"<x/>"), (victim.climbing_name(), b"PWNED\n")])


@pytest.mark.parametrize("name", ["resources/evil.zip", "resources/evil.zip%00.fmu", "x/data.bin"])
def test_a_zip_of_any_name_in_a_package_is_checked(system, tmp_path, name):
    """resources/evil.zip passed unchecked (only names ending in .fmu were looked into), and
    libcosim unpacked it with its ../ entry."""
    victim = Victim(tmp_path / "outside")
    evil = with_entries(system, tmp_path / "nested.ssp", [(name, _climbing_zip(victim))])
    with pytest.raises(ArchiveError, match=rf"'{name}'.* contains '\.\.'"):
        checked_copy(evil, tmp_path / "copy.ssp")
    assert not (tmp_path / "copy.ssp").exists()
    done = run_harness("ssp-check", evil, "--host", "libcosim", timeout=300)
    one_line_refusal(done, str(evil))
    assert victim.untouched()


def test_an_ssp_inside_a_package_is_checked(system, tmp_path):
    victim = Victim(tmp_path / "outside")
    inner = with_entries(system, tmp_path / "inner.ssp", [(victim.climbing_name(), b"PWNED\n")])
    evil = with_entries(
        system, tmp_path / "outer.ssp", [("resources/inner.ssp", inner.read_bytes())]
    )
    with pytest.raises(ArchiveError, match="resources/inner.ssp"):
        checked_bytes(evil, "SSP package")
    assert victim.untouched()


def test_a_zip_inside_the_vehicle_fmu_inside_a_package_is_checked(system, tmp_path):
    """Three levels: the package, its vehicle FMU, a zip among the FMU's resources."""
    victim = Victim(tmp_path / "outside")
    with zipfile.ZipFile(system) as package:
        entries = {i.filename: package.read(i) for i in package.infolist()}
    fmu = tmp_path / "vehicle.fmu"
    fmu.write_bytes(entries[VEHICLE])
    nested = [("resources/tables.dat", _climbing_zip(victim))]
    entries[VEHICLE] = with_entries(fmu, tmp_path / "evil.fmu", nested).read_bytes()
    evil = tmp_path / "deep.ssp"
    evil.write_bytes(zipped(list(entries.items())))
    with pytest.raises(ArchiveError, match="resources/tables.dat.*Truck9DoFNative.fmu"):
        checked_copy(evil, tmp_path / "copy.ssp")
    one_line_refusal(run_harness("ssp-check", evil, "--host", "fmpy", timeout=300), str(evil))
    assert victim.untouched()


def test_an_fmu_inside_the_vehicle_fmu_is_checked_by_drive(native_fmu, road, tmp_path):
    victim = Victim(tmp_path / "outside")
    inner = with_entries(native_fmu, tmp_path / "inner.fmu", [(victim.climbing_name(), b"PWNED")])
    evil = with_entries(
        native_fmu, tmp_path / "outer.fmu", [("resources/x.fmu", inner.read_bytes())]
    )
    one_line_refusal(drive(road, evil), str(evil), "resources/x.fmu", "contains '..'")
    assert victim.untouched()


def test_a_clean_fmu_inside_is_rewritten_from_its_checked_entries(tmp_path):
    """A hostile zip in front of a clean one: Python reads the clean one, a reader that starts
    at the first local header the hostile one; an FMU, which a host unpacks, reaches it holding
    only what the check saw."""
    front = zipped([("../../x", b"PWNED")])
    disguised = front + zipped([("table.csv", b"1,2\n")])
    package = tmp_path / "p.zip"
    package.write_bytes(zipped([("resources/data.FMU", disguised), ("a.txt", b"a")]))
    with zipfile.ZipFile(io.BytesIO(checked_bytes(package, "SSP package"))) as copy:
        shipped = copy.read("resources/data.FMU")
        assert copy.read("a.txt") == b"a"
    assert shipped.startswith(b"PK\x03\x04")  # the first local header is the clean entry's
    assert shipped[30 : 30 + int.from_bytes(shipped[26:28], "little")] == b"table.csv"
    with zipfile.ZipFile(io.BytesIO(shipped)) as inner:
        assert inner.namelist() == ["table.csv"]


def _self_extracting(entries: list[tuple[str, bytes]]) -> bytes:
    """A shell script with a zip appended (as self-extracting tools are made): zipfile reads it
    from its end record, so it is checked as a zip."""
    return b'#!/bin/sh\nexec unzip -o "$0" -d "${1:-.}"\n' + zipped(entries)


def _npz() -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, heights_m=np.linspace(0.0, 0.01, 50))
    return buffer.getvalue()


def test_resources_that_are_zips_reach_the_package_byte_for_byte(native_fmu, road_fmu, tmp_path):
    """checked_bytes replaced every entry that looked like a zip by a rebuilt one: the script's
    stub was lost, the .npz re-sorted and recompressed. Only what a host unpacks (an FMU) is
    rebuilt; the vehicle's resources are its own, through ssp and ssp-check's copy alike."""
    resources = {
        "resources/tool.sh": _self_extracting([("tool.txt", b"a tool\n")]),
        "resources/table.npz": _npz(),
    }
    vehicle = with_entries(native_fmu, tmp_path / "Truck9DoFNative.fmu", list(resources.items()))
    out = small_system(tmp_path, road_fmu, vehicle)
    copy = read_system(out).checked_copy(tmp_path / "checked" / "system.ssp")
    for package in (out, copy):
        with zipfile.ZipFile(package) as outer:
            vehicle_bytes = outer.read(VEHICLE)
        with zipfile.ZipFile(io.BytesIO(vehicle_bytes)) as fmu:
            for name, data in resources.items():
                assert fmu.read(name) == data, (package, name)


def test_a_hostile_zip_behind_a_script_is_still_refused(native_fmu, road_fmu, tmp_path):
    victim = Victim(tmp_path / "outside")
    tool = _self_extracting([(victim.climbing_name(), b"PWNED\n")])
    vehicle = with_entries(native_fmu, tmp_path / "Truck9DoFNative.fmu", [("resources/t.sh", tool)])
    out = tmp_path / "system.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "20", "--fmu", vehicle, "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    one_line_refusal(done, str(vehicle), "resources/t.sh", "contains '..'")
    assert not out.exists() and victim.untouched()


def test_archives_nested_too_deep_are_refused(tmp_path):
    data = zipped([("leaf.txt", b"x")])
    for level in range(archive.MAX_NESTING + 1):
        data = zipped([(f"level{level}.bin", data)])
    path = tmp_path / "deep.zip"
    path.write_bytes(data)
    with pytest.raises(ArchiveError, match="nested"):
        check_archive(path)


def test_nested_archives_share_one_budget(tmp_path, monkeypatch):
    """Each inner zip below the limit, the tree above it: refused, by check_archive too."""
    monkeypatch.setattr(archive, "MAX_UNPACKED_BYTES", 10_000)
    inner = zipped([("zeros.bin", bytes(4_000))])
    middle = zipped([(f"{n}.zip", inner) for n in range(3)])
    path = tmp_path / "tree.zip"
    path.write_bytes(zipped([("middle.dat", middle)]))
    with pytest.raises(ArchiveError, match="unpacks to more than"):
        check_archive(path)


def test_a_file_that_starts_like_a_zip_and_is_none_is_refused(tmp_path):
    path = tmp_path / "p.zip"
    path.write_bytes(zipped([("resources/x.bin", b"PK\x03\x04 and then nothing of a zip")]))
    with pytest.raises(ArchiveError, match="resources/x.bin.*not a zip archive"):
        check_archive(path)


# ----- road-fmu: its base ----------------------------------------------------------------------
def _road_fmu(base: Path, out: Path):
    return run_harness("road-fmu", "--iri", "2", "--length", "20", "--road-fmu", base, "--out", out)


def test_road_fmu_refuses_a_base_with_an_fmu_inside_that_climbs_out(road_fmu, tmp_path):
    """The inner FMU was written into the output FMU with its ../ entry."""
    victim = Victim(tmp_path / "outside")
    inner = with_entries(road_fmu, tmp_path / "inner.fmu", [(victim.climbing_name(), b"PWNED")])
    base = with_entries(road_fmu, tmp_path / "base.fmu", [("sources/x.fmu", inner.read_bytes())])
    out = tmp_path / "out.fmu"
    one_line_refusal(_road_fmu(base, out), str(base), "sources/x.fmu", "contains '..'")
    assert not out.exists() and victim.untouched()


def test_road_fmu_refuses_a_base_whose_model_description_is_broken(road_fmu, tmp_path):
    """Was an internal error (a ParseError), exit 1."""
    with zipfile.ZipFile(road_fmu) as fmu:
        entries = {i.filename: fmu.read(i) for i in fmu.infolist() if not i.is_dir()}
    entries["modelDescription.xml"] = b"<fmiModelDescription <<< not xml"
    base = tmp_path / "broken.fmu"
    base.write_bytes(zipped(list(entries.items())))
    out = tmp_path / "out.fmu"
    one_line_refusal(_road_fmu(base, out), str(base), "modelDescription.xml")
    assert not out.exists()


# ----- item 3: a modelIdentifier that is no plain file name --------------------------------------
EVIL_LIBRARY = r"""
#include <stdio.h>
__attribute__((constructor)) static void loaded(void) {
    FILE *marker = fopen(MARKER, "w");
    if (marker) { fputs("loaded\n", marker); fclose(marker); }
}
"""


def _evil_library(folder: Path, marker: Path) -> Path:
    """folder/evil.so, whose constructor writes marker when anything loads it."""
    source = folder / "evil.c"
    source.write_text(EVIL_LIBRARY)
    library = folder / "evil.so"
    command = ["cc", "-shared", "-fPIC", f'-DMARKER="{marker}"', "-o", library, source]
    subprocess.run(command, check=True)
    return library


def _with_model_identifier(fmu: Path, target: Path, identifier: str) -> Path:
    with zipfile.ZipFile(fmu) as source:
        entries = {i.filename: source.read(i) for i in source.infolist() if not i.is_dir()}
    xml = entries["modelDescription.xml"].decode()
    assert 'modelIdentifier="' in xml
    replaced = re.sub('modelIdentifier="[^"]*"', lambda _: f'modelIdentifier="{identifier}"', xml)
    entries["modelDescription.xml"] = replaced.encode()
    target.write_bytes(zipped(list(entries.items())))
    return target


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_a_model_identifier_that_climbs_out_loads_no_library(native_fmu, road, tmp_path):
    """fmpy dlopened ../../(...)/evil.so, whose constructor ran, before the harness refused the
    FMU for a missing symbol."""
    marker = tmp_path / "marker.txt"
    library = _evil_library(tmp_path, marker)
    identifier = "../" * 12 + str(library.with_suffix("")).lstrip("/")
    evil = _with_model_identifier(native_fmu, tmp_path / "climbing.fmu", identifier)
    one_line_refusal(drive(road, evil), str(evil), identifier)
    assert not marker.exists()


@pytest.mark.parametrize(
    "identifier", ["/tmp/evil", "a/b", "a\\b", "..", "evil.so", "9lives", "a b", ""]
)
def test_a_model_identifier_must_be_a_c_identifier(native_fmu, road, tmp_path, identifier):
    evil = _with_model_identifier(native_fmu, tmp_path / "odd.fmu", identifier)
    one_line_refusal(drive(road, evil), str(evil), f"modelIdentifier {identifier!r}")


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
@pytest.mark.parametrize(
    "fmu, host",
    [
        (VEHICLE, "fmpy"),
        (VEHICLE, "libcosim"),
        (VEHICLE, "ecos"),
        (ROAD, "libcosim"),
        (ROAD, "ecos"),
    ],
)
def test_a_package_whose_fmu_climbs_out_by_its_model_identifier_loads_nothing(
    system, tmp_path, fmu, host
):
    """Every host loads binaries/linux64/<modelIdentifier>.so of the FMUs in a package; the
    vehicle's was refused naming ssp-check's own copy, the road's was not checked."""
    marker = tmp_path / "marker.txt"
    library = _evil_library(tmp_path, marker)
    with zipfile.ZipFile(system) as package:
        entries = {i.filename: package.read(i) for i in package.infolist() if not i.is_dir()}
    original = tmp_path / "original.fmu"
    original.write_bytes(entries[fmu])
    identifier = "../" * 12 + str(library.with_suffix("")).lstrip("/")
    evil_fmu = _with_model_identifier(original, tmp_path / "evil.fmu", identifier)
    entries[fmu] = evil_fmu.read_bytes()
    evil = tmp_path / "evil.ssp"
    evil.write_bytes(zipped(list(entries.items())))
    done = run_harness("ssp-check", evil, "--host", host, timeout=300)
    one_line_refusal(done, str(evil), f"modelIdentifier {identifier!r}")
    assert not marker.exists()


# ----- item 3, round two: a modelDescription.xml by another name or in another encoding ----------
@pytest.mark.parametrize(
    "name", ["./modelDescription.xml", "resources/./x.csv", "resources//x.csv", "a/./", ".//x"]
)
def test_a_name_with_a_dot_or_an_empty_part_is_refused(tmp_path, name):
    """Such a name is another's to every reader that normalises it (./modelDescription.xml is
    the one a host reads), and the checks went by the name as written."""
    path = tmp_path / "dots.zip"
    path.write_bytes(zipped([(name, b"1")]))
    with pytest.raises(ArchiveError, match=re.escape(f"{name!r} has an empty or '.' part")):
        check_archive(path)


def test_a_folder_entry_ends_in_a_slash(tmp_path):
    path = tmp_path / "folders.zip"
    path.write_bytes(zipped([("resources/", b""), ("resources/x.csv", b"1")]))
    assert [i.filename for i in check_archive(path)] == ["resources/", "resources/x.csv"]


def _package_with_road(system: Path, target: Path, change) -> Path:
    """system with its road FMU's entries changed by change(entries) (in place)."""
    with zipfile.ZipFile(system) as package:
        entries = {i.filename: package.read(i) for i in package.infolist() if not i.is_dir()}
    with zipfile.ZipFile(io.BytesIO(entries[ROAD])) as road_fmu:
        road = {i.filename: road_fmu.read(i) for i in road_fmu.infolist() if not i.is_dir()}
    change(road)
    entries[ROAD] = zipped(list(road.items()))
    target.write_bytes(zipped(list(entries.items())))
    return target


def _climbing_identifier(tmp_path: Path) -> tuple[str, Path]:
    """A modelIdentifier naming tmp_path/evil.so from any folder, and the marker it writes."""
    marker = tmp_path / "marker.txt"
    library = _evil_library(tmp_path, marker)
    return "../" * 20 + str(library.with_suffix("")).lstrip("/"), marker


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
@pytest.mark.parametrize("host", HOSTS)
def test_a_model_description_named_dot_slash_in_a_package_loads_nothing(system, tmp_path, host):
    """The road FMU's ./modelDescription.xml climbing out by its modelIdentifier: the check
    looked for 'modelDescription.xml' only, and ecos loaded evil.so (its constructor ran)."""
    identifier, marker = _climbing_identifier(tmp_path)

    def rename(road: dict[str, bytes]) -> None:
        xml = road.pop("modelDescription.xml").decode()
        xml = re.sub('modelIdentifier="[^"]*"', f'modelIdentifier="{identifier}"', xml)
        road["./modelDescription.xml"] = xml.encode()

    evil = _package_with_road(system, tmp_path / "dotmd.ssp", rename)
    done = run_harness("ssp-check", evil, "--host", host, timeout=300)
    one_line_refusal(done, str(evil), "'./modelDescription.xml' has an empty or '.' part")
    assert not marker.exists()


def _in_encoding(xml: bytes, declared: str, codec: str) -> bytes:
    assert b'encoding="UTF-8"' in xml
    return xml.decode().replace('encoding="UTF-8"', f'encoding="{declared}"').encode(codec)


#: A modelDescription.xml in another encoding, as it declares itself and as Python writes it.
ENCODINGS = {
    "Shift_JIS": ("Shift_JIS", "shift_jis"),
    "UCS-2": ("UCS-2", "utf-16"),
    "UTF-32": ("UTF-32", "utf-32"),
    "latin-1": ("ISO-8859-1", "latin-1"),
}


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.parametrize("encoding", ["Shift_JIS", "UCS-2"])
def test_a_road_model_description_in_another_encoding_is_refused_in_every_host(
    system, tmp_path, encoding, host
):
    """Shift_JIS was 'internal error: ValueError: multi-byte encodings are not supported' in
    every host, UCS-2 a LookupError: the check of the modelIdentifier read neither (FMI 2.0
    and 3.0: modelDescription.xml is UTF-8)."""
    identifier, marker = _climbing_identifier(tmp_path)

    def encode(road: dict[str, bytes]) -> None:
        xml = road["modelDescription.xml"].decode()
        xml = re.sub('modelIdentifier="[^"]*"', f'modelIdentifier="{identifier}"', xml)
        road["modelDescription.xml"] = _in_encoding(xml.encode(), *ENCODINGS[encoding])

    evil = _package_with_road(system, tmp_path / "encoded.ssp", encode)
    done = run_harness("ssp-check", evil, "--host", host, timeout=300)
    one_line_refusal(done, str(evil), ROAD, "modelDescription.xml", "UTF-8")
    assert not marker.exists()


@pytest.mark.parametrize("encoding", list(ENCODINGS))
def test_a_vehicle_model_description_in_another_encoding_is_refused_by_drive(
    native_fmu, road, tmp_path, encoding
):
    with zipfile.ZipFile(native_fmu) as fmu:
        entries = {i.filename: fmu.read(i) for i in fmu.infolist() if not i.is_dir()}
    entries["modelDescription.xml"] = _in_encoding(
        entries["modelDescription.xml"], *ENCODINGS[encoding]
    )
    evil = tmp_path / "encoded.fmu"
    evil.write_bytes(zipped(list(entries.items())))
    one_line_refusal(drive(road, evil), str(evil), "modelDescription.xml", "UTF-8")


@pytest.mark.parametrize(
    ("xml", "why"),
    [
        (b"<fmiModelDescription <<< not xml", "is not XML"),
        ('<?xml version="1.0"?><a b="caf\xe9"/>'.encode("latin-1"), "is not UTF-8"),
        ('<?xml version="1.0" encoding="UTF-8"?><a/>'.encode("utf-16"), "is not UTF-8"),
        ('<?xml version="1.0" encoding="UTF-16"?><a/>'.encode("utf-16-le"), "is not UTF-8"),
        (b'<?xml version="1.0" encoding="ascii"?><a/>', "declares encoding 'ascii'"),
    ],
    ids=["no XML", "latin-1 undeclared", "UTF-16 declared UTF-8", "UTF-16 no mark", "ascii"],
)
def test_a_model_description_must_be_utf8_xml(tmp_path, xml, why):
    path = tmp_path / "x.fmu"
    path.write_bytes(zipped([("modelDescription.xml", xml)]))
    with pytest.raises(ArchiveError, match=f"modelDescription.xml {why}.*UTF-8"):
        check_archive(path, "FMU")


@pytest.mark.parametrize("declaration", [b"", b'<?xml version="1.0" encoding="utf-8"?>'])
def test_a_model_description_in_utf8_is_accepted(tmp_path, declaration):
    path = tmp_path / "x.fmu"
    xml = declaration + '<a description="Straße, 道路"/>'.encode()
    path.write_bytes(zipped([("modelDescription.xml", b"\xef\xbb\xbf" + xml)]))
    assert len(check_archive(path, "FMU")) == 1
