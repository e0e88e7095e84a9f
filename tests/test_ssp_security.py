"""Hostile SSP packages that get past the archive check: names a host decodes, references
outside the package, entries the SSD does not name, and XML that a reader expands (issue 25,
items 1, 2, 4 and 14; harness/toolchain/ssp.py, "One rule for names a host will decode").

Each package is `harness ssp`'s, with its SystemStructure.ssd or its entries changed as the
issue describes; `ssp-check` must refuse it in one line naming what is wrong (exit code 2) in
every host, before any host sees it, with the watched file outside untouched.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest
from helpers import one_line_refusal, run_harness, small_system
from test_archives import HOSTS, Victim, with_entries

from harness.toolchain.ssp import FMPY_PARAMETERS, PARAMETERS, read_system

SSD = "SystemStructure.ssd"
VEHICLE = "resources/Truck9DoFNative.fmu"
VEHICLE_SOURCE = f'source="{VEHICLE}"'.encode()
BINDING = f'<ssd:ParameterBinding source="{PARAMETERS}"/>'.encode()


@pytest.fixture(scope="module")
def base_system(tmp_path_factory, road_fmu, native_fmu) -> Path:
    return small_system(tmp_path_factory.mktemp("base"), road_fmu, native_fmu)


def entries_of(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as package:
        return {i.filename: package.read(i) for i in package.infolist()}


def repacked(
    base: Path,
    target: Path,
    ssd: tuple[tuple[bytes, bytes], ...] = (),
    add: dict[str, bytes] | None = None,
    drop: tuple[str, ...] = (),
) -> Path:
    """base with its SSD's text replaced (old, new), entries added and entries dropped."""
    entries = entries_of(base)
    for old, new in ssd:
        assert old in entries[SSD]
        entries[SSD] = entries[SSD].replace(old, new)
    for name in drop:
        del entries[name]
    entries.update(add or {})
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as package:
        for name, data in entries.items():
            package.writestr(name, data)
    return target


def hostile_fmu(base: Path, folder: Path, victim: Victim) -> bytes:
    """The package's clean vehicle FMU plus an entry that climbs to the victim."""
    folder.mkdir(exist_ok=True)
    clean = folder / "clean.fmu"
    clean.write_bytes(entries_of(base)[VEHICLE])
    evil = with_entries(clean, folder / "evil.fmu", [(victim.climbing_name(), b"PWNED\n")])
    return evil.read_bytes()


# ----- item 1: a source libcosim percent-decodes to another entry --------------------------------
def nul_escape(base: Path, tmp_path: Path, victim: Victim) -> tuple[Path, str]:
    """The truck's source `resources/evil.zip%00.fmu`, an entry of exactly that name holding
    the clean vehicle, and `resources/evil.zip`, an FMU with a ../ entry: libcosim decodes
    %00, its C string ends there and it unpacks evil.zip."""
    source = "resources/evil.zip%00.fmu"
    clean = entries_of(base)[VEHICLE]
    evil = hostile_fmu(base, tmp_path / "made", victim)
    package = repacked(
        base,
        tmp_path / "nul.ssp",
        ssd=((VEHICLE_SOURCE, f'source="{source}"'.encode()),),
        add={source: clean, "resources/evil.zip": evil},
        drop=(VEHICLE,),
    )
    return package, source


# ----- item 2: %2e%2e decodes to .. ------------------------------------------------------------
def dot_escape(base: Path, tmp_path: Path, victim: Victim) -> tuple[Path, str]:
    """The truck's source climbs out of the package in %2e%2e to an FMU with a ../ entry; the
    package holds an entry of that literal name (the clean vehicle)."""
    outside = tmp_path / "evil"
    hostile_fmu(base, outside, victim)
    source = "resources/" + "%2e%2e/" * 40 + str(outside / "evil.fmu").lstrip("/")
    package = repacked(
        base,
        tmp_path / "dots.ssp",
        ssd=((VEHICLE_SOURCE, f'source="{source}"'.encode()),),
        add={source: entries_of(base)[VEHICLE]},
        drop=(VEHICLE,),
    )
    return package, source


# ----- item 4: a ParameterBinding outside the package -------------------------------------------
def outside_binding(base: Path, tmp_path: Path, victim: Victim) -> tuple[Path, str]:
    """Both components bound to a parameter set outside the package, at another speed."""
    outside = tmp_path / "evil"
    outside.mkdir(exist_ok=True)
    slow = entries_of(base)[PARAMETERS].replace(b'value="22.22222222222222"', b'value="10.0"')
    (outside / "params.ssv").write_bytes(slow)
    source = "../" * 40 + str(outside / "params.ssv").lstrip("/")
    new = f'<ssd:ParameterBinding source="{source}"/>'.encode()
    return repacked(base, tmp_path / "binding.ssp", ssd=((BINDING, new),)), source


def missing_binding(base: Path, tmp_path: Path, victim: Victim) -> tuple[Path, str]:
    """A ParameterBinding to a parameter set the package does not hold."""
    source = "resources/missing.ssv"
    new = f'<ssd:ParameterBinding source="{source}"/>'.encode()
    return repacked(base, tmp_path / "missing.ssp", ssd=((BINDING, new),)), source


CASES = {
    "%00 in the truck's source": nul_escape,
    "%2e%2e in the truck's source": dot_escape,
    "a ParameterBinding outside the package": outside_binding,
    "a ParameterBinding to no entry": missing_binding,
}


@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.parametrize("case", list(CASES))
def test_a_source_a_host_would_read_elsewhere_is_refused_in_every_host(
    base_system, tmp_path, case, host
):
    victim = Victim(tmp_path / "outside")
    package, source = CASES[case](base_system, tmp_path, victim)
    done = run_harness("ssp-check", package, "--host", host, timeout=300)
    line = one_line_refusal(done, str(package))
    # the %00 package's evil.zip is refused by content (archive.py) before its SSD is read
    assert repr(source) in line or "'resources/evil.zip' in SSP package" in line, line
    assert victim.untouched()


@pytest.mark.parametrize(
    ("source", "why"),
    [
        ("resources/evil.zip%00.fmu", "'%'"),
        ("resources/evil.zip#.fmu", "'#'"),
        ("resources/evil.zip?.fmu", "'?'"),
        ("resources/./truck.fmu", "'.'"),
        ("resources//truck.fmu", "empty"),
        ("truck.fmu", "resources/"),
    ],
)
def test_every_uri_form_of_a_source_is_refused(base_system, tmp_path, source, why):
    """The package holds an entry of the literal name (the clean vehicle), and one of the name
    libcosim decodes it to (the clean vehicle too, so that nothing else refuses the package): a
    host that reads the source as a URI would load another entry, or resolve it differently."""
    clean = entries_of(base_system)[VEHICLE]
    package = repacked(
        base_system,
        tmp_path / "uri.ssp",
        ssd=((VEHICLE_SOURCE, f'source="{source}"'.encode()),),
        add={source: clean, "resources/evil.zip": clean},
        drop=(VEHICLE,),
    )
    done = run_harness("ssp-check", package, "--host", "fmpy", timeout=300)
    one_line_refusal(done, repr(source), why)


def test_a_source_with_a_control_character_is_refused(base_system, tmp_path):
    """XML cannot hold a NUL, but a character reference gives a source a tab (&#9;); a C host
    would read such a name its own way."""
    clean = entries_of(base_system)[VEHICLE]
    package = repacked(
        base_system,
        tmp_path / "tab.ssp",
        ssd=((VEHICLE_SOURCE, b'source="resources/evil.zip&#9;.fmu"'),),
        add={"resources/evil.zip\t.fmu": clean, "resources/evil.zip": clean},
        drop=(VEHICLE,),
    )
    done = run_harness("ssp-check", package, "--host", "ecos", timeout=300)
    one_line_refusal(done, repr("resources/evil.zip\t.fmu"), "control character")


@pytest.mark.parametrize(
    ("source", "why"),
    [
        ("file:///etc/params.ssv", "':'"),
        ("/etc/params.ssv", "absolute"),
        ("resources\\..\\..\\params.ssv", "backslash"),
    ],
)
def test_a_binding_source_in_uri_or_host_form_is_refused(base_system, tmp_path, source, why):
    """No entry can have such a name (the archive check refuses it): the source alone is
    refused, before a host reads it."""
    new = f'<ssd:ParameterBinding source="{source}"/>'.encode()
    package = repacked(base_system, tmp_path / "scheme.ssp", ssd=((BINDING, new),))
    done = run_harness("ssp-check", package, "--host", "libcosim", timeout=300)
    one_line_refusal(done, repr(source), why)


def test_a_binding_to_another_parameter_set_in_the_package_is_refused(base_system, tmp_path):
    """libcosim and ecos would apply its speed, drive the one of parameters.ssv."""
    other = "resources/other.ssv"
    slow = entries_of(base_system)[PARAMETERS].replace(b"22.22222222222222", b"10.0")
    new = f'<ssd:ParameterBinding source="{other}"/>'.encode()
    package = repacked(base_system, tmp_path / "other.ssp", ((BINDING, new),), {other: slow})
    done = run_harness("ssp-check", package, "--host", "libcosim", timeout=300)
    one_line_refusal(done, repr(other), PARAMETERS)


@pytest.mark.parametrize(
    ("binding", "words"),
    [
        (
            f'<ssd:ParameterBinding source="{PARAMETERS}" prefix="truck."/>',
            ("parameter bindings", "prefix or a mapping"),
        ),
        (
            f'<ssd:ParameterBinding source="{PARAMETERS}"><ssd:ParameterMapping'
            f' source="{PARAMETERS}"/></ssd:ParameterBinding>',
            ("ParameterMapping source", "nothing but FMUs and parameter sets"),
        ),
        (
            f'<ssd:ParameterBinding source="{PARAMETERS}"><ssd:ParameterMapping>'
            "<ssm:ParameterMapping xmlns:ssm="
            '"http://ssp-standard.org/SSP1/SystemStructureParameterMapping" version="1.0">'
            '<ssm:MappingEntry source="speed" target="crossfall"/></ssm:ParameterMapping>'
            "</ssd:ParameterMapping></ssd:ParameterBinding>",
            ("parameter bindings", "prefix or a mapping"),
        ),
    ],
    ids=["prefix", "mapping file", "inline mapping"],
)
def test_a_binding_that_renames_the_parameters_is_refused(base_system, tmp_path, binding, words):
    """A prefix or a mapping would give a host other names than drive's; ssp writes neither."""
    package = repacked(base_system, tmp_path / "renamed.ssp", ((BINDING, binding.encode()),))
    done = run_harness("ssp-check", package, "--host", "libcosim", timeout=300)
    one_line_refusal(done, str(package), *words)


# ----- the hosts get only what the SSD names --------------------------------------------------
def test_the_hosts_get_only_the_entries_the_ssd_references(base_system, tmp_path):
    """Extra entries the SSP standard allows (documentation/, extra/) or not (a stray file at
    the root, an unreferenced resource) never reach a host; the system still runs."""
    extra = {
        "documentation/index.html": b"<html></html>",
        "extra/org.example/notes.txt": b"notes",
        "resources/unreferenced.bin": b"\x00" * 10,
        "stray.txt": b"stray",
    }
    package = repacked(base_system, tmp_path / "extra.ssp", add=extra)
    copy = read_system(package).checked_copy(tmp_path / "copy.ssp")
    assert sorted(entries_of(copy)) == sorted(
        [SSD, PARAMETERS, FMPY_PARAMETERS, "resources/RoadProfile.fmu", VEHICLE]
    )
    done = run_harness("ssp-check", package, "--host", "libcosim", timeout=300)
    assert done.returncode == 0, done.stderr


# ----- item 14: fmpy's parameter set and the SSD's XML ----------------------------------------
ENTITY = (
    b'<?xml version="1.0" encoding="UTF-8"?>\n'
    b'<!DOCTYPE ssv:ParameterSet [<!ENTITY secret SYSTEM "file:///etc/hostname">]>\n'
)


def _with_entity(xml: bytes, before: bytes) -> bytes:
    """xml with a DOCTYPE that declares an external entity, used before `before`."""
    body = xml.split(b"?>", 1)[1]
    assert before in body
    return ENTITY + body.replace(before, b"&secret;" + before, 1)


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ("missing", (f"has no {FMPY_PARAMETERS}",)),
        ("garbage", (FMPY_PARAMETERS, "not UTF-8 XML")),
        ("entity", (FMPY_PARAMETERS, "DOCTYPE")),
        ("other values", (FMPY_PARAMETERS, PARAMETERS)),
        ("ssd entity", (SSD, "DOCTYPE")),
        ("duplicate component", ("'truck'", "twice")),
    ],
)
def test_ssp_check_in_fmpy_refuses_a_broken_package_in_one_line(
    base_system, tmp_path, change, words
):
    """Each was an internal error in fmpy (exit code 1)."""
    entries = entries_of(base_system)
    fmpy_set, ssd = entries[FMPY_PARAMETERS], entries[SSD]
    changes = {
        "missing": {"drop": (FMPY_PARAMETERS,)},
        "garbage": {"add": {FMPY_PARAMETERS: b"\x89PNG garbage <<<"}},
        "entity": {"add": {FMPY_PARAMETERS: _with_entity(fmpy_set, b"<ssv:Parameter ")}},
        "other values": {"add": {FMPY_PARAMETERS: fmpy_set.replace(b'"0.0"', b'"0.1"', 1)}},
        "ssd entity": {"add": {SSD: _with_entity(ssd, b"<ssd:Component ")}},
        "duplicate component": {"add": {SSD: _duplicated_truck(ssd)}},
    }
    package = repacked(base_system, tmp_path / "broken.ssp", **changes[change])
    done = run_harness("ssp-check", package, "--host", "fmpy", timeout=300)
    one_line_refusal(done, str(package), *words)


def _duplicated_truck(ssd: bytes) -> bytes:
    start = ssd.index(b'<ssd:Component name="truck"')
    end = ssd.index(b"</ssd:Component>", start) + len(b"</ssd:Component>")
    return ssd[:end] + ssd[start:end] + ssd[end:]


# ----- item 16: an unsafe FMU in a package is named as such -----------------------------------
def test_an_unsafe_fmu_in_a_package_is_named_not_called_a_foreign_package(base_system, tmp_path):
    victim = Victim(tmp_path / "outside")
    evil = hostile_fmu(base_system, tmp_path / "made", victim)
    package = repacked(base_system, tmp_path / "unsafe.ssp", add={VEHICLE: evil})
    done = run_harness("ssp-check", package, "--host", "libcosim", timeout=300)
    line = one_line_refusal(done, f"FMU '{VEHICLE}' in SSP package {package}", "contains '..'")
    assert "not an SSP package written by" not in line
    assert victim.untouched()


# ----- item 5: ssp's guard against replacing the road ------------------------------------------
@pytest.mark.parametrize("name", ["roadprofile.fmu", "ROADPROFILE.FMU", "RoadProfile.FMU"])
def test_a_vehicle_named_like_the_road_in_any_case_is_refused(native_fmu, road_fmu, tmp_path, name):
    clash = tmp_path / name
    clash.write_bytes(native_fmu.read_bytes())
    out = tmp_path / "x.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--fmu", clash, "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    one_line_refusal(done, name, "would replace the road's")
    assert not out.exists()


def test_a_vehicle_whose_name_a_host_would_decode_is_refused_by_ssp(native_fmu, road_fmu, tmp_path):
    odd = tmp_path / "Truck%2e.fmu"
    odd.write_bytes(native_fmu.read_bytes())
    out = tmp_path / "x.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--fmu", odd, "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    one_line_refusal(done, "Truck%2e.fmu", "'%'", "rename it")
    assert not out.exists()


# ----- the SSP files' encoding ---------------------------------------------------------------
@pytest.mark.parametrize("entry", [SSD, PARAMETERS, FMPY_PARAMETERS])
def test_an_ssp_file_in_another_encoding_is_named_as_such(base_system, tmp_path, entry):
    """An SSD declared Shift_JIS was 'not an SSP package written by 'harness ssp' (multi-byte
    encodings are not supported)'; SSP 1.0 requires UTF-8 of the SSD and each parameter set."""
    entries = entries_of(base_system)
    assert b'encoding="UTF-8"' in entries[entry]
    entries[entry] = entries[entry].replace(b'encoding="UTF-8"', b'encoding="Shift_JIS"')
    package = tmp_path / "sjis.ssp"
    with zipfile.ZipFile(package, "w", zipfile.ZIP_DEFLATED) as target:
        for name, data in entries.items():
            target.writestr(name, data)
    done = run_harness("ssp-check", package, "--host", "fmpy", timeout=300)
    line = one_line_refusal(done, str(package), entry, "'Shift_JIS'", "UTF-8")
    assert "not an SSP package written by" not in line


# ----- a vehicle FMU's name in upper case ------------------------------------------------------
def test_a_vehicle_fmu_named_in_upper_case_makes_a_package_ssp_check_reads(
    native_fmu, road_fmu, tmp_path
):
    """ssp --fmu T9.FMU wrote a package that ssp-check refused: "'resources/T9.FMU', which is
    not an FMU in the package" (the .fmu tests were case-sensitive); ecos resolves no source
    that ends in .FMU, so the package names it T9.fmu, and it runs there."""
    vehicle = tmp_path / "T9.FMU"
    vehicle.write_bytes(native_fmu.read_bytes())
    out = tmp_path / "x.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--fmu", vehicle, "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert read_system(out).vehicle_entry == "resources/T9.fmu"
    done = run_harness("ssp-check", out, "--host", "ecos", timeout=300)
    assert done.returncode == 0, done.stderr


def test_a_package_whose_vehicle_ends_in_upper_case_fmu_is_read(base_system, tmp_path):
    """A package made by hand may name its vehicle .FMU: it is an FMU all the same."""
    vehicle = "resources/T9.FMU"
    package = repacked(
        base_system,
        tmp_path / "upper.ssp",
        ssd=((VEHICLE_SOURCE, f'source="{vehicle}"'.encode()),),
        add={vehicle: entries_of(base_system)[VEHICLE]},
        drop=(VEHICLE,),
    )
    system = read_system(package)
    assert system.vehicle_entry == vehicle
    with zipfile.ZipFile(system.checked_copy(tmp_path / "checked" / "upper.ssp")) as copy:
        assert vehicle in copy.namelist()
