"""`harness ssp` and `ssp-check` with the road's geometry: the road's road_crossfall and
road_curvature outputs are connected to the vehicle's inputs of those names where its
modelDescription.xml declares both (drive feeds both or neither) and left out where it does not;
ssp-check takes both forms, and its hosts agree with drive fed the same geometry per station."""

from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import ROOT
from helpers import build_test_fmu, run_harness
from test_ssp import _assert_equal_to_drive, _check, write_system

from harness.cli_common import UsageError
from harness.road.generator import RoadSpec, generate
from harness.road.geometry import RoadGeometry, write_geometry_csv
from harness.toolchain import ssp_check
from harness.toolchain.road_fmu import GEOMETRY_OUTPUTS
from harness.toolchain.ssp import connections, read_system, vehicle_geometry_inputs
from harness.vehicles.fmu_archive import fixed_zip

HEIGHTS = {("road", "road_left"), ("road", "road_right")}
GEOMETRY = {("road", "road_crossfall"), ("road", "road_curvature")}
#: write_system's road (test_ssp): IRI 4, seed 1, 60 m after the 50 m lead-in.
ROAD = RoadSpec(iri=4.0, seed=1, length_m=60.0)


def model_description(*variables: tuple[str, str, str]):
    """A parsed modelDescription.xml (fmpy's), reduced to its (name, causality, type) variables."""
    return SimpleNamespace(
        modelVariables=[SimpleNamespace(name=n, causality=c, type=t) for n, c, t in variables]
    )


@pytest.fixture(scope="module")
def geometry_csv(tmp_path_factory):
    """A 4 % crossfall ramp and an S-bend of 250 m radius, both 0 where the road starts (fmpy
    starts every connection at 0)."""
    x = np.linspace(-50.0, 60.0, 111)
    crossfall = 0.04 * np.clip((x + 50.0) / 60.0, 0.0, 1.0)
    curvature = 4e-3 * np.sin(2 * np.pi * (x + 50.0) / 40.0)
    path = tmp_path_factory.mktemp("geometry") / "bend.csv"
    return write_geometry_csv(RoadGeometry(x, crossfall, curvature, "bend"), path)


@pytest.fixture(scope="module")
def trucks(tmp_path_factory):
    """StaticTruck (no geometry inputs, as every vehicle before issue 15) and GeometryTruck."""
    dest = tmp_path_factory.mktemp("trucks")
    return {
        name: Path(build_test_fmu(name, dest, ("StaticTruck.py",) if name != "StaticTruck" else ()))
        for name in ("StaticTruck", "GeometryTruck")
    }


@pytest.fixture(scope="module")
def systems(tmp_path_factory, road_fmu, trucks, geometry_csv):
    """Each truck on the road with --geometry bend.csv, and GeometryTruck without it."""
    folder = tmp_path_factory.mktemp("systems")
    made = {
        name: write_system(folder, road_fmu, fmu, name, "--geometry", str(geometry_csv))
        for name, fmu in trucks.items()
    }
    made["straight"] = write_system(folder, road_fmu, trucks["GeometryTruck"], "straight")
    return made


def _connections(system) -> set[tuple[str, str]]:
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(system), validate=True)  # against the SSP 1.0 schemas
    return {(c.startElement, c.endConnector) for c in ssd.system.connections}


# ----- which connections -------------------------------------------------------------------------
BOTH = (("road_crossfall", "input", "Real"), ("road_curvature", "input", "Real"))


@pytest.mark.parametrize(
    "variables, expected",
    [
        ((("road_left", "input", "Real"), *BOTH), GEOMETRY_OUTPUTS),
        ((BOTH[1], ("road_left", "input", "Real")), ()),  # drive would feed neither
        ((("road_left", "input", "Real"), ("road_right", "input", "Real")), ()),
        ((("road_crossfall", "output", "Real"), ("road_curvature", "parameter", "Real")), ()),
        ((BOTH[0], ("road_curvature", "input", "Integer")), ()),
    ],
    ids=["both", "curvature-only", "neither", "not-inputs", "not-real"],
)
def test_the_geometry_inputs_connected_are_the_ones_the_vehicle_declares(variables, expected):
    inputs = vehicle_geometry_inputs(model_description(*variables))
    assert inputs == expected
    assert {(o, i) for _, o, _, i in connections(inputs)} == {
        ("road_left", "road_left"),
        ("road_right", "road_right"),
        *((n, n) for n in expected),
    }


def test_a_vehicle_with_the_inputs_gets_them_connected(systems):
    assert _connections(systems["GeometryTruck"]) == HEIGHTS | GEOMETRY
    assert read_system(systems["GeometryTruck"]).geometry_inputs == GEOMETRY_OUTPUTS
    # the vehicle's inputs are connected whether the road has geometry or not (then 0 and 0)
    assert _connections(systems["straight"]) == HEIGHTS | GEOMETRY


def test_a_vehicle_without_them_gets_the_heights_alone_and_a_note(
    road_fmu, trucks, geometry_csv, tmp_path
):
    out = tmp_path / "static.ssp"
    done = run_harness(
        "ssp", "--iri", "4", "--seed", "1", "--length", "60", "--geometry", geometry_csv,
        "--fmu", trucks["StaticTruck"], "--road-fmu", road_fmu, "--out", out, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "StaticTruck.fmu has no road_crossfall/road_curvature inputs" in done.stdout
    assert _connections(out) == HEIGHTS
    assert read_system(out).geometry_inputs == ()


def test_the_native_truck_gets_what_it_declares(road_fmu, native_fmu, geometry_csv, tmp_path):
    """Before and after the vehicles take the geometry: the package follows the FMU."""
    from fmpy import read_model_description

    declared = vehicle_geometry_inputs(read_model_description(str(native_fmu)))
    system = write_system(tmp_path, road_fmu, native_fmu, "native", "--geometry", str(geometry_csv))
    assert _connections(system) == HEIGHTS | {("road", n) for n in declared}
    assert read_system(system).geometry_inputs == declared


# ----- ssp-check ---------------------------------------------------------------------------------
def test_drive_feeds_the_geometry_per_station_as_the_road_fmu_plays_it(
    systems, geometry_csv, monkeypatch
):
    """GeometryTruck's forces after step k are its gains times the inputs of step k: drive's
    reference must feed station k's crossfall and curvature over step k."""
    monkeypatch.syspath_prepend(str(ROOT / "tests" / "fmus"))
    from GeometryTruck import GAINS
    from StaticTruck import STATIC

    from harness.road.geometry import read_geometry_csv

    road = generate(ROAD)
    crossfall, curvature = read_geometry_csv(geometry_csv).at(road.x)
    shift = (
        GAINS["road_left"] * road.left
        + GAINS["road_right"] * road.right
        + GAINS["road_crossfall"] * crossfall
        + GAINS["road_curvature"] * curvature
    )
    with tempfile.TemporaryDirectory() as folder:
        reference = ssp_check.drive_reference(read_system(systems["GeometryTruck"]), Path(folder))
    n = reference.forces["Fz_fl"].size
    assert reference.forces["Fz_fl"] == pytest.approx(STATIC["Fz_fl"] + shift[:n], rel=1e-12)
    assert reference.forces["Fz_rr"] == pytest.approx(STATIC["Fz_rr"] - shift[:n], rel=1e-12)


def test_hosts_give_drive_s_criteria_with_the_geometry_connected(systems):
    table = _check(systems["GeometryTruck"], ["libcosim", "ecos", "fmpy"])
    for host in ("libcosim", "ecos", "fmpy"):
        _assert_equal_to_drive(table, host)
    straight = _check(systems["straight"], ["libcosim"])
    for key in ("mean_fl", "dlc_fl"):  # the geometry is there to be seen, and seen late
        drive = table.at[key, "drive"]
        assert abs(straight.at[key, "drive"] - drive) > 1e-3 * drive, key
        assert abs(table.at[key, "one step late"] - drive) > 1e-7 * drive, key


def test_hosts_give_drive_s_criteria_without_the_geometry_connected(systems):
    table = _check(systems["StaticTruck"], ["libcosim", "fmpy"])
    for host in ("libcosim", "fmpy"):
        _assert_equal_to_drive(table, host)


def _rewired(system: Path, out: Path, edit) -> Path:
    """A copy of system whose SystemStructure.ssd went through edit(text)."""
    with zipfile.ZipFile(system) as archive:
        entries = {i.filename: archive.read(i) for i in archive.infolist()}
    entries["SystemStructure.ssd"] = edit(entries["SystemStructure.ssd"].decode()).encode()
    out.write_bytes(fixed_zip(entries))
    return out


def _without_geometry_connections(text: str) -> str:
    lines = io.StringIO(text).readlines()
    return "".join(
        line for line in lines if 'startConnector="road_c' not in line or "<ssd:Conn" not in line
    )


def test_ssp_check_refuses_connections_that_are_not_the_vehicle_s(systems, tmp_path):
    cut = _rewired(systems["GeometryTruck"], tmp_path / "cut.ssp", _without_geometry_connections)
    assert _connections(cut) == HEIGHTS
    with pytest.raises(UsageError, match="its connections are not the ones 'harness ssp' writes"):
        read_system(cut)
    done = run_harness("ssp-check", cut, "--host", "fmpy")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "road.road_crossfall -> truck.road_crossfall" in done.stderr


@pytest.mark.parametrize(
    "options, message",
    [
        (["--crossfall", "12"], "add up to 16 %, beyond +-15 %"),
        (["--length", "100"], "the run needs -50 to 100 m"),
        (["--geometry", "bend.txt"], "bend.txt: "),
    ],
    ids=["total-crossfall", "short-geometry", "suffix"],
)
def test_ssp_refuses_bad_geometry_in_one_line(
    road_fmu, trucks, geometry_csv, tmp_path, options, message
):
    command = ["ssp", "--iri", "4", "--seed", "1", "--fmu", str(trucks["GeometryTruck"])]
    command += ["--road-fmu", str(road_fmu), "--out", str(tmp_path / "x.ssp")]
    if "--geometry" not in options:
        command += ["--length", "60", "--geometry", str(geometry_csv)]
    done = run_harness(*command, *options, timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not (tmp_path / "x.ssp").exists()
