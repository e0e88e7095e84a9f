"""`harness ssp` and `harness ssp-check`: the road and a truck as an SSP system, run in
libcosim, the ecos command-line tool and fmpy, against `harness drive` on the same road."""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pandas as pd
import pytest
from conftest import ROOT
from helpers import run_harness

from harness.toolchain import ssp_check
from harness.toolchain.ssp import (
    FMPY_PARAMETERS,
    PARAMETERS,
    read_system,
    vehicle_geometry_inputs,
)

#: A host must reproduce drive to rounding; a vehicle fed one step late misses by far more
#: (test_a_one_step_delay_would_be_seen), so the tolerance can tell the two apart.
REL = 1e-9


def write_system(tmp_path, road_fmu, vehicle, name: str, *options: str):
    out = tmp_path / f"{name}.ssp"
    done = run_harness(
        "ssp", "--iri", "4", "--seed", "1", "--length", "60", "--speed", "80",
        "--crossfall", "5", "--fmu", vehicle, "--road-fmu", road_fmu, "--out", out, *options,
        timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def native_system(tmp_path_factory, road_fmu, native_fmu):
    return write_system(tmp_path_factory.mktemp("ssp"), road_fmu, native_fmu, "native")


@pytest.fixture(scope="module")
def python_system(tmp_path_factory, road_fmu, truck_fmu):
    return write_system(tmp_path_factory.mktemp("ssp"), road_fmu, truck_fmu, "python")


def test_the_package_is_valid_ssp_and_binds_speed_and_crossfall(native_system, native_fmu):
    from fmpy import read_model_description
    from fmpy.ssp.ssd import read_ssd, read_ssv

    ssd = read_ssd(str(native_system), validate=True)  # against the SSP 1.0 schemas
    assert sorted(c.name for c in ssd.system.elements) == ["road", "truck"]
    geometry = vehicle_geometry_inputs(read_model_description(str(native_fmu)))
    assert {(c.startElement, c.endConnector) for c in ssd.system.connections} == {
        ("road", "road_left"),
        ("road", "road_right"),
        *(("road", name) for name in geometry),  # what the truck declares (test_ssp_geometry)
    }
    plain = read_ssv(str(native_system), resource=PARAMETERS)
    prefixed = read_ssv(str(native_system), resource=FMPY_PARAMETERS)
    assert {p.name: float(p.value) for p in plain.parameters} == pytest.approx(
        {"speed": 80 / 3.6, "crossfall": 0.05}
    )
    assert {p.name for p in prefixed.parameters} == {
        "road.speed",
        "road.crossfall",
        "truck.speed",
        "truck.crossfall",
    }
    package = read_system(native_system)
    assert package.step_s == pytest.approx(0.01 / (80 / 3.6), rel=1e-6)
    assert package.vehicle_entry == "resources/Truck9DoFNative.fmu"
    with zipfile.ZipFile(native_system) as archive:
        assert "resources/RoadProfile.fmu" in archive.namelist()


def test_the_ssd_defines_every_unit_its_connectors_name(native_system, native_fmu):
    """SSP 1.0 (5.3.5): a unit a connector names is defined in the same file, here with the SI
    base exponents the FMUs' own UnitDefinitions give it."""
    from fmpy import read_model_description

    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon"}  # fmt: skip
    with zipfile.ZipFile(native_system) as archive:
        root = ET.fromstring(archive.read("SystemStructure.ssd"))
    named = {real.get("unit") for real in root.iterfind(".//ssd:Connector/ssc:Real", ns)}
    defined = {
        unit.get("name"): dict(unit.find("ssc:BaseUnit", ns).attrib)
        for unit in root.iterfind("ssd:Units/ssc:Unit", ns)
    }
    assert named - {None} == set(defined)
    md = read_model_description(str(native_fmu))
    in_fmu = {u.name: u.baseUnit for u in md.unitDefinitions}
    for name, exponents in defined.items():
        base = in_fmu[name]
        fmu_exponents = {
            k: str(getattr(base, k)) for k in ("kg", "m", "s", "rad") if getattr(base, k)
        }
        assert exponents == fmu_exponents, name


def _check(system, hosts):
    with tempfile.TemporaryDirectory() as folder:
        return ssp_check.compare(read_system(system), hosts, Path(folder))


def _assert_equal_to_drive(table: pd.DataFrame, host: str) -> None:
    criteria = table.drop(index=list(ssp_check.FACTS))
    for key, drive in criteria["drive"].items():
        if key.startswith("pd_"):  # percentage points
            assert criteria.at[key, host] == pytest.approx(drive, abs=1e-6), key
        else:
            assert criteria.at[key, host] == pytest.approx(drive, rel=REL), key
    assert table.at["max_abs_force_difference_N", host] < 1e-4  # ecos writes 6 decimals


@pytest.mark.slow
def test_the_native_truck_gives_drive_s_criteria_in_libcosim_ecos_and_fmpy(native_system):
    ecos_copies = set(Path("/tmp").glob("ecos_ssp_*"))  # ecos unpacks into $TMPDIR, keeps it
    table = _check(native_system, ["libcosim", "ecos", "fmpy"])
    for host in ("libcosim", "ecos", "fmpy"):
        _assert_equal_to_drive(table, host)
    assert set(Path("/tmp").glob("ecos_ssp_*")) <= ecos_copies


@pytest.mark.slow
def test_the_pythonfmu_truck_gives_drive_s_criteria_in_libcosim_ecos_and_fmpy(python_system):
    table = _check(python_system, ["libcosim", "ecos", "fmpy"])
    for host in ("libcosim", "ecos", "fmpy"):
        _assert_equal_to_drive(table, host)


def test_a_one_step_delay_would_be_seen(native_system):
    table = _check(native_system, [])
    late, drive = table["one step late"], table["drive"]
    assert abs(late["dlc_rl"] - drive["dlc_rl"]) / drive["dlc_rl"] > 100 * REL
    assert abs(late["mean_fl"] - drive["mean_fl"]) / drive["mean_fl"] > 100 * REL


def test_a_vehicle_that_does_not_run_in_ecos_is_reported_not_scored(python_system, monkeypatch):
    """ecos goes on when fmi2Instantiate fails and logs zeros; without PYTHONHOME the pythonfmu
    truck cannot import numpy in ecos. That must be an error, not criteria."""
    environment = ssp_check.ecos_environment

    def without_home(package):
        return {k: v for k, v in environment(package).items() if k != "PYTHONHOME"}

    monkeypatch.setattr(ssp_check, "ecos_environment", without_home)
    with pytest.raises(ssp_check.HostError, match="ecos: all tyre forces are 0 N"):
        _check(python_system, ["ecos"])


def test_the_command_prints_the_table_and_writes_it(native_system, tmp_path):
    out = tmp_path / "check.csv"
    done = run_harness("ssp-check", native_system, "--host", "libcosim", "--out", out)
    assert done.returncode == 0, done.stderr
    assert "libcosim - drive" in done.stdout and "one step late - drive" in done.stdout
    table = pd.read_csv(out, index_col="criterion")
    assert list(table.columns) == ["drive", "one step late", "libcosim"]


def test_hosts_that_are_not_installed_are_skipped_by_name(native_system, monkeypatch, capsys):
    from harness.cli import main

    monkeypatch.setattr(ssp_check, "installed", lambda host: host == "fmpy")
    assert main(["ssp-check", str(native_system)]) == 0
    captured = capsys.readouterr()
    assert "skipped libcosim: pip install libcosimpy" in captured.err
    assert "skipped ecos: pip install ecospy" in captured.err
    assert "fmpy - drive" in captured.out and "ecos - drive" not in captured.out


@pytest.mark.parametrize(
    "command, message",
    [
        (["ssp", "--iri", "2", "--speed", "0"], "--speed must be > 0"),
        (["ssp", "--iri", "2", "--crossfall", "20"], "--crossfall 20 %: 20 % is beyond the +-15 %"),
        (["ssp", "--iri", "2", "--fmu", "ROAD"], "road_left"),
        (["ssp", "--iri", "2", "--fmu", "nowhere.fmu"], "no FMU at"),
        (["ssp", "--out", "x.ssp"], "give either --road FILE or --iri"),
        (["ssp", "--iri", "2", "--out", "x.zip"], "ends in .ssp"),
        (["ssp", "--iri", "2", "--length", "1"], "shorter than the vehicle"),
        (["ssp", "--iri", "1e9", "--length", "10"], "IRI must be within 0.001..100 m/km"),
        (["ssp", "--road", "README"], "not a readable CSV"),
        (["ssp-check", "nowhere.ssp"], "SSP package nowhere.ssp: no such file"),
        (["ssp-check", "."], "is a folder, not a zip archive"),
        (["ssp-check", "ROAD"], "not an SSP package written by 'harness ssp'"),
        (["ssp-check", "README"], "not a zip archive"),
    ],
)
def test_bad_arguments_get_one_line(tmp_path, road_fmu, command, message):
    substitutes = {"ROAD": str(road_fmu), "README": str(ROOT / "README.md")}
    command = [substitutes.get(a, a) for a in command]
    command = [str(tmp_path / a) if a.startswith("x.") else a for a in command]
    if command[0] == "ssp":
        command += ["--road-fmu", str(road_fmu)]
        if "--out" not in command:
            command += ["--out", str(tmp_path / "x.ssp")]
    done = run_harness(*command, timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not list(tmp_path.glob("x.*"))


def test_a_package_libcosim_refuses_is_bad_input(native_system, monkeypatch, capsys):
    """libcosimpy asserts when the C library returns no execution: one line, exit 2."""
    from libcosimpy.CosimExecution import CosimExecution

    from harness.cli import main

    def refuse(cls, path, step_size=None):
        raise AssertionError(
            "Unable to create execution from path. Please check if path is correct."
        )

    monkeypatch.setattr(CosimExecution, "from_ssp_file", classmethod(refuse))
    assert main(["ssp-check", str(native_system), "--host", "libcosim"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert error == [
        "error: ssp-check: libcosim: cannot load the package: Unable to create execution from"
        " path. Please check if path is correct."
    ]
