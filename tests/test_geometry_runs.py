"""Road geometry through the harness as a user runs it: drive over an OpenCRG road and with
--geometry, sweeps over steady curves, and a foreign FMU that has no geometry inputs."""

from __future__ import annotations

import math
import shutil
import time

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT

import build
from harness import cli
from harness.road.generator import RoadSpec, generate
from harness.road.geometry import (
    GeometryError,
    RoadGeometry,
    read_geometry_csv,
    write_geometry_csv,
)
from harness.road.limits import MAX_GEOMETRY_BYTES
from harness.road.profile_io import write_profile
from harness.runs.run import RunSpec, run_one
from harness.vehicles.fmu_runner import FmuRunner

CRG = ROOT / "tests" / "data" / "opencrg" / "handmade_curved_banked_sloped.crg"


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.fixture(scope="module")
def road_csv(tmp_path_factory):
    folder = tmp_path_factory.mktemp("roads")
    return write_profile(generate(RoadSpec(iri=2, seed=3, length_m=300.0)), folder / "road.csv")


def test_drive_over_a_crg_road_takes_its_geometry(capsys, truck_fmu, tmp_path):
    """The curved, banked, sloped sample (22 m, radius 91 m) at 30 km/h: its curve loads the
    outer (right) wheels, which a straight run of its heights does not."""
    out = tmp_path / "row.csv"
    code, printed, err = run_cli(
        capsys, "drive", "--road", CRG, "--fmu", truck_fmu, "--speed", 30, "--out", out
    )
    assert code == 0, err
    row = pd.read_csv(out).iloc[0]
    assert row["geometry"] == str(CRG)
    assert row["mean_fr"] > row["mean_fl"] and row["mean_rr"] > row["mean_rl"]
    assert "pd_A4_p95" in printed


def test_drive_takes_a_geometry_csv_beside_a_profile(capsys, truck_fmu, road_csv, tmp_path):
    """A left curve of radius 200 m at 60 km/h: 1.39 m/s2 toward the centre, so the right
    wheels carry more than on the straight road; the row names the geometry."""
    geometry = write_geometry_csv(
        RoadGeometry(np.array([-60.0, 400.0]), np.zeros(2), np.full(2, 1 / 200.0)),
        tmp_path / "curve.csv",
    )
    rows = {}
    for name, extra in (("straight", ()), ("curve", ("--geometry", geometry))):
        out = tmp_path / f"{name}.csv"
        code, _, err = run_cli(
            capsys,
            "drive",
            "--road",
            road_csv,
            "--fmu",
            truck_fmu,
            "--speed",
            60,
            "--out",
            out,
            *extra,
        )
        assert code == 0, err
        rows[name] = pd.read_csv(out).iloc[0]
    shift = (rows["curve"]["mean_rr"] - rows["curve"]["mean_rl"]) - (
        rows["straight"]["mean_rr"] - rows["straight"]["mean_rl"]
    )
    assert shift > 1000.0  # N: the curve's load transfer onto the outer rear wheel
    assert rows["curve"]["geometry"] == str(geometry)


@pytest.mark.parametrize(
    "extra, message",
    [
        (("--geometry", "missing.csv"), "no such file"),
        (("--geometry", "short.csv"), "the geometry covers x = 0 to 10 m"),
        (("--geometry", "steep.csv"), "crossfall 0.2 at x = 10 m is beyond"),
        (("--geometry", "road.txt"), "road geometry is read from"),
        (("--geometry", "wide.csv"), "wide.csv: line 1 is longer than 4096 bytes"),
        (("--lane-offset", "nan"), "--lane-offset must be"),
    ],
)
def test_bad_geometry_is_one_line_exit_2(capsys, truck_fmu, road_csv, tmp_path, extra, message):
    files = {
        "short.csv": (np.array([0.0, 10.0]), np.zeros(2)),
        "steep.csv": (np.array([0.0, 10.0, 400.0]), np.array([0.0, 0.2, 0.0])),
    }
    for name, (x, crossfall) in files.items():
        table = pd.DataFrame({"x": x, "crossfall": crossfall, "curvature": 0.0})
        table.to_csv(tmp_path / name, index=False)
    (tmp_path / "road.txt").write_text("x,crossfall,curvature\n")
    (tmp_path / "wide.csv").write_text("x,crossfall,curvature" + ",c" * 100_000 + "\n0,0,0\n")
    extra = [str(tmp_path / e) if e in (*files, "road.txt", "wide.csv") else e for e in extra]
    code, _, err = run_cli(capsys, "drive", "--road", road_csv, "--fmu", truck_fmu, *extra)
    assert code == 2
    assert err.count("\n") == 1 and message in err, err


def test_a_steady_curve_run_at_the_balance_speed_has_no_static_transfer(truck_fmu):
    """RunSpec's steady curve on a 6 % superelevation at v = sqrt(g R e): the run's criteria
    put the two wheel paths within the roads' own difference; at 1.5 v the outer path leads."""
    radius, e = 300.0, 0.06
    balance_kmh = math.sqrt(9.81 * radius * e) * 3.6  # 47.8 km/h
    rows = [
        run_one(str(truck_fmu), RunSpec(v, 0.5, 100 * e, curvature_1_m=1 / radius, length_m=200))
        for v in (balance_kmh, 1.5 * balance_kmh)
    ]
    assert abs(rows[0]["pd_A4_p95"]) < 5.0  # per cent: IRI 0.5 tracks differ a little
    assert rows[1]["pd_A4_p95"] < -40.0  # the right (outer) path takes far more
    assert rows[0]["curvature_1_m"] == pytest.approx(1 / radius)


def test_sweep_over_curvatures_keys_and_labels_each(capsys, truck_fmu, tmp_path):
    code, _, err = run_cli(
        capsys,
        "sweep",
        "--fmu",
        truck_fmu,
        "--out",
        tmp_path,
        "--speeds",
        60,
        "--curvatures",
        "0,0.004",
        "--length",
        150,
        "--workers",
        1,
        "--no-progress",
    )
    assert code == 0, err
    table = pd.read_csv(tmp_path / "results.csv")
    assert sorted(table["curvature_1_m"]) == [0.0, 0.004]
    assert table["key"].nunique() == 2
    curved = table.set_index("curvature_1_m").loc[0.004]
    assert curved["pd_A4_p95"] < table.set_index("curvature_1_m").loc[0.0]["pd_A4_p95"]


def test_a_foreign_fmu_without_geometry_inputs_is_run_with_a_statement(tmp_path):
    """ForeignTruck (examples/foreign_vehicle) has no road_crossfall/road_curvature: the run
    goes on at its crossfall parameter and says what it left out."""
    foreign = build.build_example("ForeignTruck", tmp_path)
    runner = FmuRunner(foreign)
    assert runner.layout.geometry_inputs is None
    n = 400
    result = runner.drive(
        np.zeros(n), np.zeros(n), 1e-3, 20.0, 0.02, geometry=(np.zeros(n), np.full(n, 0.005))
    )
    assert result.notes and "the road's curvature is ignored" in result.notes[0]
    plain = runner.drive(np.zeros(n), np.zeros(n), 1e-3, 20.0, 0.02)
    assert all(np.array_equal(plain.forces[k], result.forces[k]) for k in plain.forces)
    shutil.rmtree(tmp_path, ignore_errors=True)


TRUCK_FILE = """
[vehicle]
speed = "speed"
crossfall = "crossfall"
road_left = "road_left"
road_right = "road_right"
{geometry}
[[axle]]
x = 0.0
left = {{ force = "Fz_fl" }}
right = {{ force = "Fz_fr" }}
[[axle]]
x = 3.5
left = {{ force = "Fz_rl" }}
right = {{ force = "Fz_rr" }}
"""


@pytest.mark.parametrize(
    "geometry, message",
    [
        ('road_crossfall = "road_crossfall"\nroad_curvature = "road_curvature"', None),
        ('road_crossfall = "road_crossfall"', "give road_crossfall and road_curvature together"),
        ('road_crossfall = "speed"\nroad_curvature = "road_curvature"', "not an input"),
        ("", None),  # the project's names are taken as they are
    ],
)
def test_a_vehicle_file_maps_the_geometry_inputs(truck_fmu, tmp_path, geometry, message):
    from harness.vehicles.layout import VehicleFileError

    path = tmp_path / "truck.toml"
    path.write_text(TRUCK_FILE.format(geometry=geometry))
    if message is not None:
        with pytest.raises(VehicleFileError, match=message):
            FmuRunner(truck_fmu, path)
        return
    runner = FmuRunner(truck_fmu, path)
    assert runner.layout.geometry_inputs == ("road_crossfall", "road_curvature")
    n = 200
    curve = (np.zeros(n), np.full(n, 1 / 200.0))
    mapped = runner.drive(np.zeros(n), np.zeros(n), 1e-3, 20.0, 0.0, geometry=curve)
    direct = FmuRunner(truck_fmu).drive(np.zeros(n), np.zeros(n), 1e-3, 20.0, 0.0, geometry=curve)
    assert np.array_equal(mapped.forces["fr"], direct.forces["fr"])
    assert mapped.forces["fr"][-1] > mapped.forces["fl"][-1]


@pytest.mark.slow
def test_compare_runs_every_model_on_the_geometry(capsys, vehicle_fmus, tmp_path):
    """compare --geometry: both models follow the curve (their rows name geometry.csv), and
    the report says so next to its answer."""
    curve = write_geometry_csv(
        RoadGeometry(np.array([-60.0, 200.0]), np.zeros(2), np.full(2, 1 / 250.0)),
        tmp_path / "curve.csv",
    )
    out = tmp_path / "compare"
    code, _, err = run_cli(
        capsys,
        "compare",
        "--fmu",
        vehicle_fmus["QuarterCar"],
        "--fmu",
        vehicle_fmus["Truck9DoF"],
        "--out",
        out,
        "--speeds",
        60,
        "--iris",
        2,
        "--crossfalls",
        0,
        "--seeds",
        "0,1",
        "--length",
        60,
        "--no-validation",
        "--no-progress",
        "--workers",
        1,
        "--geometry",
        curve,
    )
    assert code == 0, err
    results = pd.read_csv(out / "results.csv")
    (stored,) = out.glob("geometry-*.csv")
    assert set(results["geometry"]) == {str(stored.resolve())}
    assert (results["pd_A4_p95"] < -50).all()  # the curve loads the right (outer) path
    assert f"Every run follows the road geometry of {curve}" in (out / "report.md").read_text()


# ----- the geometry CSV reader's bounds (issue 25, items 7 and 16) -------------------------------
def _timed_refusal(path, *parts: str, seconds: float = 3.0) -> str:
    """read_geometry_csv refuses path in one line naming it and every part, within seconds."""
    started = time.monotonic()
    with pytest.raises(GeometryError) as error:
        read_geometry_csv(path)
    elapsed = time.monotonic() - started
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    for part in parts:
        assert part in message, message
    assert elapsed < seconds, f"{elapsed:.1f} s"
    return message


@pytest.mark.parametrize(
    "line, where",
    [
        ("x,crossfall,curvature" + ",c" * 100_000, "line 1"),  # 200 KB of columns: was 19 s
        ("x,crossfall,curvature" + ",c" * 5_000_000, "line 1"),  # 10 MB: was past 300 s
        ("0,0,0\n10,0,0" + "0" * 10_000_000, "line 3"),  # one 10 MB data line
        ("# " + "a" * 10_000_000, "line 1"),  # a 10 MB comment line
    ],
)
def test_a_geometry_csv_with_a_huge_line_is_refused_within_seconds(tmp_path, line, where):
    path = tmp_path / "long.csv"
    header = "" if line.startswith("x,") or line.startswith("#") else "x,crossfall,curvature\n"
    path.write_text(header + line + "\n20,0,0\n")
    _timed_refusal(path, f"{where} is longer than 4096 bytes", "geometry CSV")


def test_a_geometry_csv_beyond_the_size_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.csv"
    with path.open("wb") as handle:  # sparse: no disk used
        handle.truncate(MAX_GEOMETRY_BYTES + 1)
    _timed_refusal(path, f"{MAX_GEOMETRY_BYTES + 1} bytes is more than a geometry CSV may have")


def test_a_binary_geometry_csv_is_refused(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"x,crossfall,curvature\n0,0,0\n\0\0\0\n")
    _timed_refusal(path, "NUL byte", "not a geometry CSV")


def test_an_empty_cell_is_a_missing_value_not_nan(tmp_path):
    """Was "missing or non-numeric value 'nan'"; the cell is empty."""
    path = tmp_path / "gap.csv"
    path.write_text("x,crossfall,curvature\n0,0.01,0\n10,,0\n20,0.02,0\n")
    message = _timed_refusal(path, "missing value in column 'crossfall' at data row 2")
    assert "nan" not in message
    path.write_text("x,crossfall,curvature\n0,0.01,0\n10,abc,0\n20,0.02,0\n")
    _timed_refusal(path, "non-numeric value 'abc' in column 'crossfall' at data row 2")


def test_a_long_geometry_csv_reads_in_linear_time(tmp_path):
    """A million stations (10 km at 10 mm) read within seconds, in chunks."""
    x = np.arange(1_000_000) * 0.01
    geometry = RoadGeometry(x, np.full(x.size, 0.02), np.zeros(x.size))
    path = write_geometry_csv(geometry, tmp_path / "long.csv")
    started = time.monotonic()
    read = read_geometry_csv(path)
    assert time.monotonic() - started < 10
    np.testing.assert_allclose(read.x_m, x, rtol=0, atol=1e-9)
