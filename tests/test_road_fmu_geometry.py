"""RoadProfile.fmu's road geometry: outputs road_crossfall [1] and road_curvature [1/m] at the
front axle, from the profile CSV's optional columns crossfall and curvature, which
`harness road-fmu --geometry` samples at the profile's stations; 0 and 0 on a road without them.
The variables of before keep their value references."""

from __future__ import annotations

import zipfile
from xml.etree.ElementTree import fromstring, tostring

import numpy as np
import pytest
from helpers import HandDriven, run_harness
from test_road_fmu import SPEED

from harness.road.generator import RoadSpec, generate
from harness.road.geometry import GeometryError, RoadGeometry, read_geometry_csv, write_geometry_csv
from harness.road.profile_io import read_profile, write_profile
from harness.toolchain import road_fmu as road_module
from harness.vehicles.fmu_archive import fixed_zip

OUTPUTS = ("road_left", "road_right", "x_front", "road_crossfall", "road_curvature")
#: The value references before the geometry outputs, which hosts and packages may hold.
OLD_REFERENCES = {
    "road_left": 0,
    "road_right": 1,
    "x_front": 2,
    "speed": 3,
    "crossfall": 4,
    "profile": 5,
    "road": 6,
}
ROAD = RoadSpec(iri=3.0, seed=2, length_m=40.0)  # stations -50 to 40 m


def play(fmu, steps: int, profile_file=None, speed: float = SPEED, step: float | None = None):
    """OUTPUTS at initialisation and after each step (rows), the last status and the log."""
    road = HandDriven(fmu)
    if profile_file is not None:
        road.fmu.setString([road.vr["profile"]], [str(profile_file)])
    status = road.initialise(speed=speed)
    rows = [road.get(*OUTPUTS)] if status == 0 else []
    step = step or 0.01 / speed
    for k in range(steps if status == 0 else 0):
        status = road.status(
            "doStep", currentCommunicationPoint=k * step, communicationStepSize=step
        )
        if status != 0:
            break
        rows.append(road.get(*OUTPUTS))
    road.free()
    return np.array(rows), status, road.log


def curved_geometry(path, start_m: float = -60.0, end_m: float = 45.0):
    """A geometry CSV on its own stations (3.7 m apart, not the profile's 10 mm): a crossfall
    ramp from 1 % to 6 % and an S-bend, both through zero, written as a user would."""
    x = np.arange(start_m, end_m + 3.7, 3.7)
    crossfall = 0.01 + 0.05 * (x - x[0]) / (x[-1] - x[0])
    curvature = 4e-3 * np.sin(2 * np.pi * (x - x[0]) / 60.0)
    return write_geometry_csv(RoadGeometry(x, crossfall, curvature, "curved"), path)


@pytest.fixture(scope="module")
def geometry_fmu(road_fmu, tmp_path_factory):
    """road-fmu --iri 3 --seed 2 --length 40 --geometry curved.csv: (FMU, geometry CSV)."""
    folder = tmp_path_factory.mktemp("geometry")
    csv = curved_geometry(folder / "curved.csv")
    out = folder / "curved.fmu"
    done = run_harness(
        "road-fmu", "--iri", "3", "--seed", "2", "--length", "40", "--geometry", csv,
        "--road-fmu", road_fmu, "--out", out, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "crossfall and curvature from curved.csv" in done.stdout
    return out, csv


# ----- the variables -----------------------------------------------------------------------------
def test_the_old_variables_keep_their_value_references_and_the_new_outputs_are_declared(road_fmu):
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(road_fmu)).modelVariables}
    assert {n: variables[n].valueReference for n in OLD_REFERENCES} == OLD_REFERENCES
    assert {n: road_module.vr(n) for n in OLD_REFERENCES} == OLD_REFERENCES
    for name, unit in (("road_crossfall", "1"), ("road_curvature", "1/m")):
        assert variables[name].causality == "output" and variables[name].unit == unit
        assert f"#define VR_{name} {variables[name].valueReference}" in road_module.c_header()


def test_outputs_keep_their_place_in_the_model_structure(road_fmu):
    """ModelStructure indexes variables by place (from 1): every output is listed, no other."""
    from fmpy import read_model_description

    md = read_model_description(str(road_fmu))
    listed = [u.variable.name for u in md.outputs]
    assert listed == [v.name for v in md.modelVariables if v.causality == "output"]
    assert listed == ["road_left", "road_right", "x_front", "road_crossfall", "road_curvature"]


# ----- playing it --------------------------------------------------------------------------------
def test_without_geometry_the_outputs_are_0_and_0_exactly(road_fmu, tmp_path):
    rows, status, log = play(road_fmu, 300)  # the shipped road, a CSV without the columns
    assert status == 0, log
    assert np.ptp(rows[:, 0]) > 0  # the heights move
    assert np.all(rows[:, 3:] == 0.0)
    erd = write_profile(generate(ROAD), tmp_path / "road.erd")
    rows, status, log = play(road_fmu, 100, erd)
    assert status == 0, log
    assert np.all(rows[:, 3:] == 0.0)


def test_its_outputs_are_the_geometry_csv_at_the_stations(geometry_fmu):
    fmu, csv = geometry_fmu
    expected = generate(ROAD)
    rows, status, log = play(fmu, expected.x.size - 1)
    assert status == 0, log
    crossfall, curvature = read_geometry_csv(csv).at(expected.x)
    assert rows[:, 2] == pytest.approx(expected.x, abs=1e-9)
    assert rows[:, 3] == pytest.approx(crossfall, rel=1e-12, abs=1e-17)
    assert rows[:, 4] == pytest.approx(curvature, rel=1e-12, abs=1e-17)
    assert np.ptp(rows[:, 3]) > 0.01 and np.ptp(rows[:, 4]) > 1e-3  # both vary
    heights = np.column_stack([expected.left, expected.right])
    assert rows[:, :2] == pytest.approx(heights, rel=1e-12, abs=1e-15)  # the heights unchanged


def test_between_stations_the_geometry_is_interpolated_as_the_heights_are(geometry_fmu):
    fmu, csv = geometry_fmu
    stations = generate(ROAD).x[:101]
    rows, status, log = play(fmu, 200, speed=SPEED / 2, step=0.01 / SPEED)
    assert status == 0, log
    crossfall, curvature = read_geometry_csv(csv).at(stations)
    assert rows[::2, 3] == pytest.approx(crossfall, rel=1e-9)
    assert rows[1::2, 3] == pytest.approx(0.5 * (crossfall[:-1] + crossfall[1:]), rel=1e-9)
    assert rows[1::2, 4] == pytest.approx(0.5 * (curvature[:-1] + curvature[1:]), rel=1e-9)


def test_a_profile_file_with_geometry_columns_is_played_with_them(road_fmu, tmp_path):
    """The String parameter `profile` takes the resource's form too: a user's CSV."""
    path = tmp_path / "road.csv"
    path.write_text(
        "x,left,right,curvature,crossfall\n0,0,0,0.001,0.02\n0.5,1e-3,2e-3,-0.002,0.03\n"
        "1.0,0,0,0,-0.04\n"
    )
    rows, status, log = play(road_fmu, 2, path, step=0.5 / SPEED)
    assert status == 0, log
    assert rows[:, 3] == pytest.approx([0.02, 0.03, -0.04], rel=1e-12)
    assert rows[:, 4] == pytest.approx([0.001, -0.002, 0.0], rel=1e-12, abs=1e-17)
    assert rows[:, 1] == pytest.approx(read_profile(path).right)  # profile_io reads it too


#: A bad geometry in a profile file, and the words of the refusal: the reader's own, or None for
#: those of harness/road/geometry.py, whose limits the FMU keeps.
BAD_GEOMETRY = {
    "one-column": (
        "x,left,right,crossfall\n0,0,0,0\n1,0,0,0\n",
        "a road's geometry needs both columns crossfall and curvature; missing curvature",
    ),
    "missing-value": (
        "x,left,right,crossfall,curvature\n0,0,0,0,0\n1,0,0,,0\n",
        "missing value in column 'crossfall' at data row 2 (line 3)",
    ),
    "nan": (
        "x,left,right,crossfall,curvature\n0,0,0,nan,0\n1,0,0,0,0\n",
        "non-finite crossfall nan at data row 1 (line 2)",
    ),
    "crossfall-20-%": ("x,left,right,crossfall,curvature\n0,0,0,0,0\n1,0,0,0.2,0\n", None),
    "radius-2-m": ("x,left,right,crossfall,curvature\n0,0,0,0,-0.5\n1,0,0,0,0\n", None),
}


@pytest.mark.parametrize("text, words", BAD_GEOMETRY.values(), ids=BAD_GEOMETRY)
def test_bad_geometry_in_a_profile_file_is_refused_in_the_words_of_the_harness(
    road_fmu, tmp_path, text, words
):
    path = tmp_path / "road.csv"
    path.write_text(text)
    _, status, log = play(road_fmu, 1, path, step=1 / SPEED)
    assert status == 3, log
    if words is None:
        table = np.genfromtxt(path, delimiter=",", names=True)
        with pytest.raises(GeometryError) as harness_words:
            RoadGeometry(table["x"], table["crossfall"], table["curvature"], str(path))
        expected = str(harness_words.value)
    else:
        expected = f"{path}: {words}"
    assert log[-1] == f"[error] fmi2ExitInitializationMode: ProfileFileError: {expected}"


# ----- python -m harness road-fmu --geometry ----------------------------------------------------
def test_the_resource_is_the_profile_csv_with_two_more_columns(geometry_fmu):
    fmu, csv = geometry_fmu
    with zipfile.ZipFile(fmu) as archive:
        shipped = archive.read("resources/profile.csv")
        description = archive.read("resources/road.txt").decode()
    assert shipped.startswith(b"x,left,right,crossfall,curvature\n")
    played = road_module.shipped_geometry(shipped)
    stations = generate(ROAD).x
    expected = read_geometry_csv(csv).at(stations)
    assert played.x_m.tolist() == stations.tolist()
    assert played.crossfall.tolist() == expected[0].tolist()  # repr: every digit
    assert played.curvature_1_m.tolist() == expected[1].tolist()
    assert description.endswith("; crossfall and curvature from curved.csv\n")


def test_without_geometry_the_resource_is_the_profile_csv_of_before():
    profile = generate(ROAD)
    shipped = road_module.profile_csv(profile)
    tracks = (profile.x.tolist(), profile.left.tolist(), profile.right.tolist())
    before = ["x,left,right"] + [f"{x!r},{a!r},{b!r}" for x, a, b in zip(*tracks)]
    assert shipped == ("\n".join(before) + "\n").encode()  # byte for byte
    played = road_module.shipped_geometry(shipped)
    assert played.x_m.tolist() == profile.x.tolist()
    assert not np.any(played.crossfall) and not np.any(played.curvature_1_m)


def _old_base(road_fmu, path):
    """road_fmu as built before the geometry outputs: modelDescription.xml without them."""
    with zipfile.ZipFile(road_fmu) as archive:
        entries = {i.filename: archive.read(i) for i in archive.infolist()}
    root = fromstring(entries["modelDescription.xml"])
    variables = root.find("ModelVariables")
    for variable in list(variables):
        if variable.get("name") in ("road_crossfall", "road_curvature"):
            variables.remove(variable)
    entries["modelDescription.xml"] = tostring(root, "UTF-8")
    path.parent.mkdir()
    path.write_bytes(fixed_zip(entries))
    return path


@pytest.mark.parametrize(
    "options, message",
    [
        (["--geometry", "SHORT"], "covers x = -60 to 17.7 m, the run needs -50 to 40 m"),
        (["--geometry", "NOCOLUMN"], "needs the columns x,crossfall,curvature; missing curvature"),
        (["--geometry", "STEEP"], "crossfall 0.2 at x = 0 m is beyond +-0.15"),
        (["--geometry", "nowhere.csv"], "nowhere.csv: no such file"),
        (["--geometry", "road.txt"], "road.txt: "),
        (["--geometry", "GOOD", "--track", "9"], "--track must be 0.5-4 m"),
        (["--geometry", "GOOD", "--road-fmu", "OLD"], "rebuild it with 'python build.py"),
    ],
    ids=["short", "no-column", "steep", "missing", "suffix", "track", "old-base"],
)
def test_road_fmu_refuses_bad_geometry_in_one_line(road_fmu, tmp_path, options, message):
    files = {
        "SHORT": curved_geometry(tmp_path / "short.csv", end_m=16.2),
        "GOOD": curved_geometry(tmp_path / "good.csv"),
        "OLD": _old_base(road_fmu, tmp_path / "old" / "RoadProfile.fmu")
        if "OLD" in options
        else None,
    }
    (tmp_path / "nocolumn.csv").write_text("x,crossfall\n-100,0\n100,0\n")
    files["NOCOLUMN"] = tmp_path / "nocolumn.csv"
    (tmp_path / "steep.csv").write_text("x,crossfall,curvature\n-100,0,0\n0,0.2,0\n100,0,0\n")
    files["STEEP"] = tmp_path / "steep.csv"
    options = [str(files.get(o) or o) for o in options]
    road = [] if "--road" in options else ["--iri", "3", "--seed", "2", "--length", "40"]
    base = [] if "--road-fmu" in options else ["--road-fmu", road_fmu]
    out = tmp_path / "out.fmu"
    done = run_harness("road-fmu", *road, *options, *base, "--out", out, timeout=120)
    assert done.returncode == 2, done.stdout + done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not out.exists()


def test_a_crg_road_ships_its_own_geometry_unless_geometry_replaces_it(
    road_fmu, tmp_path, monkeypatch, capsys
):
    """--road X.crg is read as `harness drive` reads it (geometry_sources.read_road: the
    surface's wheel paths and its geometry); here a stand-in for the CRG reader."""
    from harness.cli import main

    profile = generate(ROAD)
    x = np.array([-50.0, 40.0])
    surface = RoadGeometry(x, np.array([0.0, 0.05]), np.array([1e-3, 1e-3]), "surface.crg")
    monkeypatch.setattr(road_module, "read_road", lambda path, track, offset: (profile, surface))
    out = tmp_path / "crg.fmu"
    assert (
        main(["road-fmu", "--road", "surface.crg", "--road-fmu", str(road_fmu), "--out", str(out)])
        == 0
    )
    rows, status, log = play(out, 50)
    assert status == 0, log
    assert rows[:, 3] == pytest.approx(surface.at(profile.x[:51])[0], rel=1e-12)
    assert rows[:, 4] == pytest.approx(np.full(51, 1e-3), rel=1e-12)
    replacement = curved_geometry(tmp_path / "curved.csv")
    command = ["road-fmu", "--road", "surface.crg", "--geometry", str(replacement)]
    assert main([*command, "--road-fmu", str(road_fmu), "--out", str(out)]) == 0
    assert f"note: the geometry of {replacement} replaces the one of surface.crg" in (
        capsys.readouterr().out
    )
    rows, status, log = play(out, 50)
    assert rows[:, 3] == pytest.approx(read_geometry_csv(replacement).at(profile.x[:51])[0])
