"""Vehicle files, as a stranger uses them: a foreign FMU (examples/foreign_vehicle/ForeignTruck:
per-wheel road inputs in mm, forces in kN negative in compression, speed in km/h, no crossfall
parameter) mapped onto the harness's contract by a TOML file, through `python -m harness` and
through the Python API (harness.vehicles: layout, vehicle_file, fmu_runner).

- every bad vehicle file is one line on stderr naming the file and the key, exit 2, before any
  run, and nothing is written to --out (beside a copy of the FMU, or with --vehicle);
- the example gives the same criteria as Truck9DoF (the same physics), in drive, sweep and
  compare, and crossfall goes into its road heights (it sees no gravity tilt, and says so);
- per-wheel road inputs: an exact shift for a whole number of samples, linear interpolation
  otherwise, the first sample held before the start;
- units come from the modelDescription (hand-made ones here), never from the file.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import signal
import subprocess
import time
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT
from fmpy import read_model_description
from helpers import interrupt, run_harness, sweep_command

import build
from harness import cli
from harness.road.generator import RoadSpec, generate
from harness.runs import run as runs
from harness.runs.run import RunSpec
from harness.runs.sweep import ResultStore, execute
from harness.vehicles.fmu_runner import FmuRunner, RunInputError
from harness.vehicles.layout import (
    Axle,
    RoadMode,
    VehicleFileError,
    VehicleLayout,
    Wheel,
    delayed,
)
from harness.vehicles.vehicle_file import read_vehicle_file

EXAMPLE_TOML = ROOT / "examples" / "foreign_vehicle" / "ForeignTruck.toml"
EXAMPLE = EXAMPLE_TOML.read_text(encoding="utf-8")
SPEED_80 = 80 / 3.6
STEP_80 = 0.01 / SPEED_80  # one 10 mm road sample per step at 80 km/h
WHEELS = ("fl", "fr", "rl", "rr")
NO_TILT = "no gravity tilt"


def edit(old: str, new: str, text: str = EXAMPLE) -> str:
    """The example vehicle file with one edit; fails loudly if the example no longer has `old`
    (so that a test never silently runs the good file)."""
    assert old in text, f"the example vehicle file no longer contains {old!r}"
    return text.replace(old, new, 1)


def cut_after(marker: str, occurrence: int = 1, extra: int = 0) -> str:
    """The example cut `extra` characters after the occurrence-th `marker` (a half-written
    file)."""
    at = -1
    for _ in range(occurrence):
        at = EXAMPLE.index(marker, at + 1)
    return EXAMPLE[: at + len(marker) + extra]


def one_line_error(code: int, err: str) -> str:
    """Assert 'one line on stderr, exit 2'; return that line."""
    lines = err.strip().splitlines()
    assert code == 2, f"exit {code}, stderr: {err!r}"
    assert len(lines) == 1, f"not one line: {err!r}"
    assert lines[0].startswith("error: "), lines[0]
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


# ----- fixtures -----------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def foreign_fmu(tmp_path_factory) -> Path:
    """ForeignTruck.fmu built from this checkout, its vehicle file (ForeignTruck.toml) beside it."""
    path = build.build_example("ForeignTruck", tmp_path_factory.mktemp("foreign_vf"))
    assert path.with_suffix(".toml").is_file()
    return path


@pytest.fixture
def bare_fmu(foreign_fmu, tmp_path) -> Path:
    """A copy of ForeignTruck.fmu alone in a folder of its own: no vehicle file beside it."""
    folder = tmp_path / "fmu"
    folder.mkdir()
    return Path(shutil.copyfile(foreign_fmu, folder / "ForeignTruck.fmu"))


@pytest.fixture(scope="module")
def road_csv(tmp_path_factory) -> Path:
    """`python -m harness profile --iri 2 --length 100 --out road.csv`, as a user makes one."""
    path = tmp_path_factory.mktemp("road") / "road.csv"
    done = run_harness("profile", "--iri", "2", "--length", "100", "--out", str(path), timeout=300)
    assert done.returncode == 0, done.stderr
    return path


@pytest.fixture(scope="module")
def road():
    """The same kind of road through the API: 100 m + 50 m lead-in, 10 mm samples."""
    return generate(RoadSpec(iri=2, seed=0, length_m=100.0))


@pytest.fixture
def run_cli(capsys):
    """harness.cli.main in this process (what `python -m harness` runs); the signal handlers it
    installs are put back afterwards."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}

    def run(*argv) -> tuple[int, str, str]:
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exit_:  # argparse's own exits
            code = exit_.code
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    yield run
    for number, handler in saved.items():
        signal.signal(number, handler)


# ----- 1. bad vehicle files -----------------------------------------------------------------------
_NESTED = "[" * 100_000 + "]" * 100_000


#: Bad vehicle files: (content (str is written as UTF-8), words the one-line message must
#: contain besides the file's path, drive options).
def bad(name: str, content, *words: str, options: tuple[str, ...] = ()):
    return pytest.param(content, words, options, id=name)


BAD_FILES = [
    bad(
        "force the FMU lacks",
        edit('force = "Ftz_FL"', 'force = "Ftz_XX"'),
        "axle 1 left.force",
        "Ftz_XX",
    ),
    bad(
        "road the FMU lacks", edit('road = "zr_RR"', 'road = "zr_rr"'), "axle 2 right.road", "zr_rr"
    ),
    bad("speed the FMU lacks", edit('speed = "vx"', 'speed = "v_x"'), "[vehicle] speed", "v_x"),
    bad(
        "x parameter the FMU lacks",
        edit('x = "wheelbase"', 'x = "wheel_base"'),
        "axle 2 x",
        "wheel_base",
    ),
    bad(
        "track parameter the FMU lacks",
        edit('track = "track_rear"', 'track = "track_r"'),
        "axle 2 track",
        "track_r",
    ),
    bad(
        "an input given as a force",
        edit('force = "Ftz_FL"', 'force = "zr_FL"'),
        "axle 1 left.force",
        "zr_FL",
        "input",
    ),
    bad(
        "an output given as a road",
        edit('road = "zr_FL"', 'road = "Ftz_FL"'),
        "axle 1 left.road",
        "Ftz_FL",
        "output",
    ),
    bad(
        "a parameter given as a force",
        edit('force = "Ftz_RL"', 'force = "wheelbase"'),
        "axle 2 left.force",
        "wheelbase",
        "parameter",
    ),
    bad(
        "a calculated parameter as x", edit('x = "wheelbase"', 'x = "l_rear"'), "axle 2 x", "l_rear"
    ),
    bad(
        "two wheels on one input",
        edit('road = "zr_FR"', 'road = "zr_FL"'),
        "axle 1 right.road",
        "zr_FL",
    ),
    bad(
        "two axles on one input",
        edit('road = "zr_RL"', 'road = "zr_FL"'),
        "axle 2 left.road",
        "zr_FL",
    ),
    bad(
        "one output used twice",
        edit('force = "Ftz_RR"', 'force = "Ftz_FL"'),
        "axle 2 right.force",
        "Ftz_FL",
    ),
    bad("x a list", edit('x = "wheelbase"', "x = [3.5]"), "axle 2 x"),
    bad("x a bool", edit('x = "wheelbase"', "x = true"), "axle 2 x"),
    bad("x inf", edit('x = "wheelbase"', "x = inf"), "axle 2 x"),
    bad("x -inf", edit('x = "wheelbase"', "x = -inf"), "axle 2 x"),
    bad("x nan", edit('x = "wheelbase"', "x = nan"), "axle 2 x"),
    bad("x the string inf", edit('x = "wheelbase"', 'x = "inf"'), "axle 2 x", "inf"),
    bad("x a date", edit('x = "wheelbase"', "x = 1979-05-27"), "axle 2 x"),
    bad("x a table", edit('x = "wheelbase"', "x = { m = 3.5 }"), "axle 2 x"),
    bad("x empty string", edit('x = "wheelbase"', 'x = ""'), "axle 2 x"),
    bad("x negative", edit('x = "wheelbase"', "x = -3.5"), "axle 2 x"),
    bad("x missing", edit('x = "wheelbase"     # the FMU', "# the FMU"), "axle 2 x"),
    bad("first axle not at 0", edit("x = 0.0 ", "x = 0.5 "), "axle 1 x"),
    bad("first axle at a parameter", edit("x = 0.0 ", 'x = "wheelbase" '), "axle 1 x"),
    bad("axles not increasing", edit('x = "wheelbase"', "x = 0.0"), "axles"),
    bad(
        "missing [vehicle]",
        edit(
            '[vehicle]\nspeed = "vx"        # forward speed parameter [km/h]\nforce_sign = -1', ""
        ),
        "[vehicle]",
    ),
    bad(
        "vehicle = 5",
        edit(
            '[vehicle]\nspeed = "vx"        # forward speed parameter [km/h]\nforce_sign = -1',
            "vehicle = 5",
        ),
        "[vehicle]",
        "must be a table",
        "got 5",
    ),
    bad("axle = 5", "axle = 5\n" + EXAMPLE.split("[[axle]]")[0], "[[axle]]", "got 5"),
    bad("[vehicle] misspelt", edit("[vehicle]", "[vehicel]"), "vehicel"),
    bad("[vehicle] not a table", edit("[vehicle]\n", 'vehicle = "vx"\n[vehicle_]\n'), "vehicle"),
    bad("missing speed", edit('speed = "vx"', ""), "[vehicle] speed"),
    bad("speed a list", edit('speed = "vx"', 'speed = ["vx"]'), "[vehicle] speed"),
    bad("typo forc", edit('force = "Ftz_FL"', 'forc = "Ftz_FL"'), "axle 1 left", "forc"),
    bad("typo in [vehicle]", edit("force_sign = -1", "forcesign = -1"), "[vehicle]", "forcesign"),
    bad("typo in an axle", edit('track = "track_rear"', 'trak = "track_rear"'), "trak"),
    bad(
        "typo at the top", edit("[[axle]]            # rear", "[[axles]]           # rear"), "axles"
    ),
    bad("no [[axle]]", EXAMPLE[: EXAMPLE.index("[[axle]]")], "[[axle]]"),
    bad("wheel missing", edit('left = { road = "zr_RL", force = "Ftz_RL" }', ""), "axle 2 left"),
    bad(
        "wheel without force",
        edit('left = { road = "zr_RL", force = "Ftz_RL" }', 'left = { road = "zr_RL" }'),
        "axle 2 left.force",
    ),
    bad(
        "wheel without road",
        edit('left = { road = "zr_RL", force = "Ftz_RL" }', 'left = { force = "Ftz_RL" }'),
        "axle 2 left.road",
    ),
    bad(
        "road_left without road_right",
        edit('speed = "vx"', 'speed = "vx"\nroad_left = "zr_FL"'),
        "road_left",
    ),
    bad(
        "liftoff an input",
        edit('speed = "vx"', 'speed = "vx"\nliftoff = "zr_FL"'),
        "[vehicle] liftoff",
        "zr_FL",
    ),
    bad("a key given twice", edit('speed = "vx"', 'speed = "vx"\nspeed = "vx"'), "TOML"),
    bad("not TOML", "this is not a vehicle file\n", "TOML"),
    bad("a JSON file", '{"vehicle": {"speed": "vx"}}\n', "TOML"),
    bad("not UTF-8", EXAMPLE.encode().replace(b"front axle", b"front \xff axle", 1), "UTF-8"),
    bad("UTF-16", EXAMPLE.encode("utf-16"), "UTF-8"),
    bad("empty", b"", "[vehicle]"),
    bad("only comments", "# to be written\n", "[vehicle]"),
    bad("speed of unit kg", edit('speed = "vx"', 'speed = "m_body"'), "[vehicle] speed", "m_body"),
    bad(
        "speed of unit m",
        edit('speed = "vx"', 'speed = "wheelbase"'),
        "[vehicle] speed",
        "wheelbase",
    ),
    bad(
        "crossfall of unit m",
        edit('speed = "vx"', 'speed = "vx"\ncrossfall = "track_front"'),
        "[vehicle] crossfall",
        "track_front",
    ),
    bad(
        "crossfall an input",
        edit('speed = "vx"', 'speed = "vx"\ncrossfall = "zr_FL"'),
        "[vehicle] crossfall",
        "zr_FL",
    ),
    bad("force_sign 2", edit("force_sign = -1", "force_sign = 2"), "force_sign"),
    bad("force_sign 0", edit("force_sign = -1", "force_sign = 0"), "force_sign"),
    bad("force_sign a string", edit("force_sign = -1", 'force_sign = "-1"'), "force_sign"),
    bad("force_sign a bool", edit("force_sign = -1", "force_sign = true"), "force_sign"),
    bad("truncated in a string", cut_after('road = "zr_R'), "TOML"),
    bad("truncated in a table header", cut_after("[[ax", occurrence=2), "TOML"),
    bad("truncated in a key", cut_after("\ntrac"), "TOML"),
    bad("truncated in an inline table", cut_after("left = { road", occurrence=2), "TOML"),
    bad("truncated after the rear axle's x", cut_after('x = "wheelbase"'), "axle 2"),
    bad(
        "no track, crossfall 2 %",
        edit('track = "track_rear"', ""),
        "axle 2",
        "track",
        options=("--crossfall", "2"),
    ),
    bad(
        "no tracks, crossfall -1 %",
        edit('track = "track_front"', "", edit('track = "track_rear"', "")),
        "track",
        options=("--crossfall", "-1"),
    ),
    bad("larger than 1 MiB", EXAMPLE + ("# " + "x" * 78 + "\n") * 14000, "MiB"),
    bad("deeply nested x", edit('x = "wheelbase"', "x = " + _NESTED)),
]


def _write(path: Path, content) -> Path:
    path.write_bytes(content.encode("utf-8") if isinstance(content, str) else content)
    return path


@pytest.mark.parametrize("where", ["beside", "--vehicle"])
@pytest.mark.parametrize("content, words, options", BAD_FILES)
def test_a_bad_vehicle_file_is_one_line_exit_2_before_any_run(
    run_cli, bare_fmu, road_csv, tmp_path, where, content, words, options
):
    if where == "beside":
        vehicle = _write(bare_fmu.with_suffix(".toml"), content)
        argv = ()
    else:
        vehicle = _write(tmp_path / "my vehicle.toml", content)  # a space, as users name files
        argv = ("--vehicle", vehicle)
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli(
        "drive", "--fmu", bare_fmu, *argv, "--road", road_csv, *options, "--out", out
    )
    line = one_line_error(code, err)
    assert str(vehicle) in line, f"the message does not name the file: {line}"
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert not stdout, f"criteria printed although the file is bad: {stdout!r}"
    assert not out.parent.exists()


def test_the_same_files_without_the_fault_drive(run_cli, bare_fmu, road_csv, tmp_path):
    """The control of the test above: the unedited example with --vehicle, and the example
    without tracks at crossfall 0 (the tracks are only needed to tilt the road)."""
    for name, text, options in (
        ("example.toml", EXAMPLE, ("--crossfall", "2")),
        ("no_tracks.toml", edit('track = "track_front"', "", edit('track = "track_rear"', "")), ()),
        ("crlf.toml", EXAMPLE.replace("\n", "\r\n"), ()),  # written on Windows
        ("force_sign_float.toml", edit("force_sign = -1", "force_sign = -1.0"), ()),
    ):
        vehicle = _write(tmp_path / name, text)
        code, stdout, err = run_cli(
            "drive", "--fmu", bare_fmu, "--vehicle", vehicle, "--road", road_csv, *options
        )
        assert code == 0, (name, err)
        assert "mean_fl" in stdout and NO_TILT in stdout


@pytest.mark.parametrize("kind", ["directory", "symlink loop", "dangling symlink", "fifo"])
@pytest.mark.parametrize("where", ["beside", "--vehicle"])
def test_something_that_is_not_a_file_where_the_vehicle_file_should_be(
    run_cli, bare_fmu, road_csv, tmp_path, kind, where
):
    """A folder, a symlink loop, a dangling link or a FIFO named as the vehicle file: one line
    naming it, exit 2, no hang. Beside the FMU it is still what the user meant as the vehicle
    file, so the message must name it, not only say the FMU breaks the two-axle contract."""
    path = bare_fmu.with_suffix(".toml") if where == "beside" else tmp_path / "vehicle.toml"
    if kind == "directory":
        path.mkdir()
    elif kind == "symlink loop":
        path.symlink_to(path.name)
    elif kind == "dangling symlink":
        path.symlink_to(tmp_path / "not there.toml")
    else:
        os.mkfifo(path)
    argv = () if where == "beside" else ("--vehicle", path)
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli("drive", "--fmu", bare_fmu, *argv, "--road", road_csv, "--out", out)
    line = one_line_error(code, err)
    assert path.name in line, f"the message does not name {path.name}: {line}"
    assert not out.parent.exists() and not stdout


def test_a_huge_vehicle_file_is_refused_without_reading_it(run_cli, bare_fmu, road_csv, tmp_path):
    """A 512 MiB (sparse) file named as the vehicle file: refused by its size, at once, without
    reading it into memory (the 1 MiB limit)."""
    vehicle = tmp_path / "huge.toml"
    with open(vehicle, "wb") as handle:
        handle.truncate(512 << 20)
    started = time.monotonic()
    code, _, err = run_cli("drive", "--fmu", bare_fmu, "--vehicle", vehicle, "--road", road_csv)
    seconds = time.monotonic() - started
    line = one_line_error(code, err)
    assert str(vehicle) in line and "MiB" in line
    assert seconds < 1.5, f"{seconds:.1f} s to refuse a file by its size: it was read"


def test_an_unreadable_vehicle_file_is_one_line_exit_2(
    run_cli, bare_fmu, road_csv, tmp_path, monkeypatch
):
    """A file the user may not read (chmod 000; simulated, the tests may run as root)."""
    vehicle = _write(tmp_path / "locked.toml", EXAMPLE)
    real = Path.read_bytes
    real_open = Path.open

    def read_bytes(self):
        if self == vehicle:
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    def open_(self, *args, **kwargs):
        if self == vehicle:
            raise PermissionError(13, "Permission denied", str(self))
        return real_open(self, *args, **kwargs)

    monkeypatch.setattr(Path, "read_bytes", read_bytes)
    monkeypatch.setattr(Path, "open", open_)
    code, _, err = run_cli("drive", "--fmu", bare_fmu, "--vehicle", vehicle, "--road", road_csv)
    line = one_line_error(code, err)
    assert str(vehicle) in line


def test_every_truncation_of_the_example_is_refused_or_a_sound_layout(foreign_fmu, tmp_path):
    """A half-written file, cut at any byte: VehicleFileError naming the file, or (where the
    cut leaves valid TOML) a layout; never another exception. A two-axle layout only from the
    whole file (a cut in the rear axle's last line is not valid TOML)."""
    md = read_model_description(str(foreign_fmu))
    data = EXAMPLE.encode()
    path = tmp_path / "cut.toml"
    for n in range(len(data)):
        path.write_bytes(data[:n])
        try:
            layout = read_vehicle_file(path, md)
        except VehicleFileError as error:
            assert str(path) in str(error)
            continue
        if len(layout.axles) == 2:
            assert n >= len(data.rstrip()), data[:n].decode()[-80:]


def test_a_file_cut_after_the_front_axle_is_refused(run_cli, bare_fmu, road_csv, tmp_path):
    """A half-written example that ends after its front axle is valid TOML for a one-axle
    vehicle: the FMU's rear road inputs zr_RL, zr_RR then get no road and its rear forces are
    never read, so the criteria are those of the front axle alone. The harness must not drive
    it as if nothing were wrong."""
    text = EXAMPLE[: EXAMPLE.index("[[axle]]            # rear")]
    vehicle = _write(tmp_path / "half.toml", text)
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli(
        "drive", "--fmu", bare_fmu, "--vehicle", vehicle, "--road", road_csv, "--out", out
    )
    line = one_line_error(code, err)
    assert str(vehicle) in line
    assert not out.parent.exists()


def test_an_explicit_vehicle_file_wins_over_the_one_beside_the_fmu(
    run_cli, bare_fmu, road_csv, tmp_path
):
    _write(bare_fmu.with_suffix(".toml"), "this is not toml")
    good = _write(tmp_path / "good.toml", EXAMPLE)
    code, stdout, err = run_cli("drive", "--fmu", bare_fmu, "--vehicle", good, "--road", road_csv)
    assert code == 0, err
    assert str(good) in stdout  # the note names the layout's source


def test_a_foreign_fmu_without_a_vehicle_file_is_refused(run_cli, bare_fmu, road_csv, tmp_path):
    code, _, err = run_cli("drive", "--fmu", bare_fmu, "--road", road_csv)
    line = one_line_error(code, err)
    assert "road_left" in line  # names what the contract misses


def test_a_vehicle_file_of_another_fmu_names_what_the_fmu_lacks(
    run_cli, truck_fmu, road_csv, tmp_path
):
    vehicle = _write(tmp_path / "foreign.toml", EXAMPLE)
    code, _, err = run_cli("drive", "--fmu", truck_fmu, "--vehicle", vehicle, "--road", road_csv)
    line = one_line_error(code, err)
    assert "vx" in line and str(vehicle) in line


def test_set_cannot_override_the_speed_parameter_the_vehicle_file_names(
    run_cli, foreign_fmu, road_csv
):
    """--set vx=50 would run the FMU at 50 km/h while the harness samples the road, delays the
    rear wheels and labels the row for --speed 80: refused, as --set speed=50 is for the
    contract FMUs."""
    code, stdout, err = run_cli("drive", "--fmu", foreign_fmu, "--road", road_csv, "--set", "vx=50")
    line = one_line_error(code, err)
    assert "vx" in line and "--speed" in line
    assert not stdout


def test_a_wrong_force_sign_is_refused_before_any_run(run_cli, bare_fmu, road_csv, tmp_path):
    """force_sign = 1 for an FMU whose forces are negative in compression gives static wheel
    loads of -30 kN: the mapping is wrong between the file and the FMU (the contract's forces
    are compression positive), so it is one line naming force_sign, exit 2, not a row of
    negative mean forces and DLCs."""
    vehicle = _write(tmp_path / "sign.toml", edit("force_sign = -1", "force_sign = 1"))
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli(
        "drive", "--fmu", bare_fmu, "--vehicle", vehicle, "--road", road_csv, "--out", out
    )
    line = one_line_error(code, err)
    assert "force_sign" in line
    assert not stdout and not out.parent.exists()


def test_sweep_refuses_an_axle_1e308_m_back_in_one_line(run_cli, bare_fmu, tmp_path):
    """x = 1e308 m is a finite number, so it passes the file check; the run must still be
    refused as bad input, before any run, not end in an internal error."""
    vehicle = _write(tmp_path / "far.toml", edit('x = "wheelbase"', "x = 1e308"))
    out = tmp_path / "out"
    code, _, err = run_cli(
        "sweep", "--fmu", bare_fmu, "--vehicle", vehicle, "--out", out, "--length", "50",
        "--workers", "1", "--no-progress",
    )  # fmt: skip
    one_line_error(code, err)
    assert not out.exists()


#: One bad file through each command, in a fresh `python -m harness` as a user runs it.
def _commands(fmu, vehicle, out, road_csv):
    given = ("--fmu", fmu, "--vehicle", vehicle)
    return {
        "drive": ("drive", *given, "--road", road_csv, "--out", out / "r.csv"),
        "sweep": ("sweep", *given, "--out", out, "--length", "50", "--no-progress"),
        "validate": ("validate", *given, "--out", out),
    }


@pytest.mark.slow
@pytest.mark.parametrize("command", ["drive", "sweep", "validate"])
def test_a_bad_vehicle_file_through_each_command_in_a_fresh_process(
    bare_fmu, road_csv, tmp_path, command
):
    vehicle = _write(tmp_path / "bad.toml", edit('force = "Ftz_FL"', 'forc = "Ftz_FL"'))
    out = tmp_path / "out"
    argv = _commands(bare_fmu, vehicle, out, road_csv)[command]
    done = run_harness(*map(str, argv), timeout=300)
    line = one_line_error(done.returncode, done.stderr)
    assert str(vehicle) in line and "forc" in line and "axle 1 left" in line
    assert not out.exists()
    assert not done.stdout


@pytest.mark.slow
def test_compare_refuses_a_bad_vehicle_file_beside_an_fmu_in_a_fresh_process(
    bare_fmu, truck_fmu, tmp_path
):
    vehicle = _write(bare_fmu.with_suffix(".toml"), edit('road = "zr_FR"', 'road = "zr_FL"'))
    out = tmp_path / "out"
    done = run_harness(
        "compare", "--fmu", str(bare_fmu), "--fmu", str(truck_fmu), "--out", str(out),
        "--iris", "2", "--crossfalls", "0", "--seeds", "0,1", "--speeds", "80",
        "--length", "50", "--no-validation", "--no-progress", timeout=300,
    )  # fmt: skip
    line = one_line_error(done.returncode, done.stderr)
    assert str(vehicle) in line and "zr_FL" in line and "axle 1 right.road" in line
    assert not out.exists()


def test_compare_takes_a_vehicle_file_with_vehicle(run_cli, bare_fmu, truck_fmu, tmp_path):
    """The issue: `--vehicle vehicle.toml` maps a foreign FMU for drive, sweep, compare,
    validate and ssp. A bad file given so to compare is refused naming the file and the key
    (not as an unknown option)."""
    vehicle = _write(tmp_path / "bad.toml", edit("force_sign = -1", "force_sign = 2"))
    out = tmp_path / "out"
    code, _, err = run_cli(
        "compare", "--fmu", bare_fmu, "--vehicle", vehicle, "--fmu", truck_fmu, "--out", out,
        "--iris", "2", "--crossfalls", "0", "--seeds", "0,1", "--speeds", "80",
        "--length", "50", "--no-validation", "--no-progress",
    )  # fmt: skip
    line = one_line_error(code, err)
    assert str(vehicle) in line and "force_sign" in line
    assert not out.exists()


def test_ssp_takes_vehicle_and_refuses_a_foreign_fmu(run_cli, bare_fmu, tmp_path):
    """ssp packages two-axle contract FMUs only (the issue): a foreign FMU given with --vehicle
    is refused for that reason (not as an unknown option), in one line naming the FMU, and no
    package is written."""
    vehicle = _write(tmp_path / "vehicle.toml", EXAMPLE)
    out = tmp_path / "out" / "system.ssp"
    code, _, err = run_cli(
        "ssp", "--iri", "2", "--seed", "0", "--length", "100", "--fmu", bare_fmu,
        "--vehicle", vehicle, "--out", out,
    )  # fmt: skip
    line = one_line_error(code, err)
    assert "unrecognized arguments" not in line
    assert bare_fmu.name in line and "ssp" in line
    assert not out.parent.exists()


def test_ssp_refuses_a_foreign_fmu_with_its_vehicle_file_beside_it(run_cli, foreign_fmu, tmp_path):
    out = tmp_path / "out" / "system.ssp"
    code, _, err = run_cli(
        "ssp", "--iri", "2", "--seed", "0", "--length", "100", "--fmu", foreign_fmu, "--out", out
    )
    line = one_line_error(code, err)
    assert foreign_fmu.name in line and "ssp" in line
    assert not out.parent.exists()


# ----- 2. the example gives Truck9DoF's criteria --------------------------------------------------
def _compared(row: pd.Series) -> list[str]:
    return [
        c
        for c in row.index
        if c.startswith(("mean_", "dlc_", "pd_")) or re.fullmatch(r"A[14]_[LR]_p95(_N4?)?", c)
    ]


def _drive(fmu, road_csv, out: Path, *options) -> tuple[pd.Series, str]:
    done = run_harness(
        "drive", "--fmu", str(fmu), "--road", str(road_csv), *options, "--out", str(out),
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return pd.read_csv(out).iloc[0], done.stdout


@pytest.mark.slow
def test_drive_gives_the_example_the_criteria_of_truck9dof(
    foreign_fmu, truck_fmu, road_csv, tmp_path
):
    foreign, printed = _drive(foreign_fmu, road_csv, tmp_path / "f.csv", "--crossfall", "0")
    truck, truck_printed = _drive(truck_fmu, road_csv, tmp_path / "t.csv", "--crossfall", "0")
    columns = _compared(truck)
    for wanted in (*(f"mean_{w}" for w in WHEELS), *(f"dlc_{w}" for w in WHEELS)):
        assert wanted in columns
    assert {"A1_L_p95", "A1_R_p95", "A4_L_p95", "A4_R_p95", "pd_A4_p95", "pd_A1_p95"} <= set(
        columns
    )
    assert set(_compared(foreign)) == set(columns)
    for column in columns:
        assert foreign[column] == pytest.approx(truck[column], rel=1e-9, abs=1e-12), column
    # the foreign vehicle says how it takes crossfall, the contract FMU does not say it lacks tilt
    assert NO_TILT in foreign["vehicle"] and NO_TILT in printed
    assert "per wheel" in foreign["vehicle"]
    assert NO_TILT not in truck["vehicle"] and NO_TILT not in truck_printed


@pytest.mark.slow
def test_drive_at_3_percent_puts_the_crossfall_into_the_road_and_says_so(
    foreign_fmu, truck_fmu, road_csv, tmp_path
):
    """ForeignTruck at crossfall 3 % = Truck9DoF at crossfall 0 on the road tilted by hand
    (left 0.03 x 1 m lower, right 0.03 x 1 m higher: track 2 m)."""
    foreign, printed = _drive(foreign_fmu, road_csv, tmp_path / "f.csv", "--crossfall", "3")
    profile = pd.read_csv(road_csv)
    tilted = tmp_path / "tilted.csv"
    profile.assign(left=profile.left - 0.03, right=profile.right + 0.03).to_csv(
        tilted, index=False, float_format="%.17g"
    )
    shutil.copyfile(road_csv.with_suffix(".json"), tilted.with_suffix(".json"))
    truck, _ = _drive(truck_fmu, tilted, tmp_path / "t.csv", "--crossfall", "0")
    for column in _compared(truck):
        assert foreign[column] == pytest.approx(truck[column], rel=1e-9, abs=1e-12), column
    assert foreign["crossfall_pct"] == 3
    assert foreign["A4_L_p95"] > foreign["A4_R_p95"]  # the low side carries more
    assert NO_TILT in foreign["vehicle"] and NO_TILT in printed


@pytest.mark.parametrize(
    "foreign_overrides, truck_overrides",
    [
        ({}, {}),
        (
            {"wheelbase": 4.0, "l_front": 2.2, "m_body": 10000.0},
            {"a": 2.2, "b": 1.8, "m_s": 10000.0},
        ),
        ({"track_front": 2.2, "track_rear": 2.2}, {"track_f": 2.2, "track_r": 2.2}),
    ],
    ids=["defaults", "wheelbase and mass", "tracks"],
)
def test_the_api_at_3_percent_equals_truck9dof_on_a_hand_tilted_road(
    foreign_fmu, truck_fmu, road, foreign_overrides, truck_overrides
):
    """FmuRunner.drive: per-wheel road, tracks and wheelbase from the FMU's own parameters
    (overrides included), forces in N compression positive."""
    half = foreign_overrides.get("track_front", 2.0) / 2
    foreign = FmuRunner(foreign_fmu).drive(
        road.left, road.right, STEP_80, SPEED_80, 0.03, foreign_overrides
    )
    truck = FmuRunner(truck_fmu).drive(
        road.left - 0.03 * half, road.right + 0.03 * half, STEP_80, SPEED_80, 0.0, truck_overrides
    )
    assert set(foreign.forces) == set(WHEELS)
    for wheel in WHEELS:
        assert foreign.forces[wheel].shape == (road.left.size + 1,)
        assert np.all(foreign.forces[wheel] > 0)  # N, compression positive
        assert foreign.forces[wheel].mean() > 20e3
        np.testing.assert_allclose(foreign.forces[wheel], truck.forces[wheel], rtol=1e-9)
    # the raw outputs are the FMU's own: kN, negative in compression
    np.testing.assert_allclose(foreign.outputs["Ftz_FL"], -foreign.forces["fl"] / 1e3, rtol=1e-12)


def test_the_example_layout_reads_units_and_crossfall_handling(foreign_fmu):
    layout = FmuRunner(foreign_fmu).layout
    assert layout.mode is RoadMode.PER_WHEEL and not layout.gravity_tilt
    assert layout.road_inputs == ("zr_FL", "zr_FR", "zr_RL", "zr_RR")
    assert layout.force_outputs == ("Ftz_FL", "Ftz_FR", "Ftz_RL", "Ftz_RR")
    assert layout.road_to_si == pytest.approx(1e-3)
    assert layout.force_to_si == pytest.approx(-1e3)
    assert layout.speed_to_si == pytest.approx(1 / 3.6)
    assert layout.fmu_parameters(SPEED_80, 0.03, {}) == pytest.approx({"vx": 80.0})
    assert NO_TILT in layout.describe()


def test_a_first_axle_vehicle_file_for_truck9dof_drives_it_as_the_contract_does(
    truck_fmu, road, tmp_path
):
    """Road mode (a): road heights under the first axle, the FMU delays them itself, with a
    crossfall parameter (gravity tilt)."""
    copy = Path(shutil.copyfile(truck_fmu, tmp_path / "Mapped.fmu"))
    vehicle = _write(
        tmp_path / "mapped.toml",
        """
[vehicle]
speed = "speed"
crossfall = "crossfall"
liftoff = "liftoff_time"
road_left = "road_left"
road_right = "road_right"
[[axle]]
x = 0.0
left = { force = "Fz_fl" }
right = { force = "Fz_fr" }
[[axle]]
x = 3.5
left = { force = "Fz_rl" }
right = { force = "Fz_rr" }
""",
    )
    mapped = FmuRunner(copy, vehicle)
    assert mapped.layout.mode is RoadMode.FIRST_AXLE and mapped.layout.gravity_tilt
    assert NO_TILT not in mapped.layout.describe()
    assert mapped.identity != FmuRunner(truck_fmu).identity  # the file is part of the key
    ours = mapped.drive(road.left, road.right, STEP_80, SPEED_80, 0.02)
    theirs = FmuRunner(truck_fmu).drive(road.left, road.right, STEP_80, SPEED_80, 0.02)
    for wheel in WHEELS:
        np.testing.assert_array_equal(ours.forces[wheel], theirs.forces[wheel])


# ----- 3. sweep -----------------------------------------------------------------------------------
def _snapshot(folder: Path) -> dict[str, tuple[int, bytes]]:
    return {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in folder.glob("*.json")}


@pytest.mark.slow
def test_sweep_with_vehicle_writes_the_crossfall_handling_and_resumes(bare_fmu, tmp_path):
    elsewhere = tmp_path / "vehicles"
    elsewhere.mkdir()
    vehicle = _write(elsewhere / "my truck.toml", EXAMPLE)
    out = tmp_path / "sweep"
    command = sweep_command(
        bare_fmu, out, "--vehicle", vehicle, "--crossfalls", "0,3", "--seeds", "0,1"
    )
    first = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 4 and sorted(set(table.crossfall_pct)) == [0, 3]
    assert table.vehicle.str.contains(NO_TILT).all()
    assert table.vehicle.str.contains("crossfall in the road heights").all()
    assert (table.axles == 2).all()
    at3 = table[table.crossfall_pct == 3]
    assert (at3.A4_L_p95 > at3.A4_R_p95).all()
    stored = _snapshot(out / "runs")
    assert len(stored) == 4
    # a rerun (with progress shown) computes nothing new
    again = subprocess.run(
        [c for c in command if c != "--no-progress"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert again.returncode == 0, again.stderr
    assert _snapshot(out / "runs") == stored
    assert "0/4" not in again.stderr and "4/4" in again.stderr
    assert pd.read_csv(out / "results.csv").equals(table)
    # without its vehicle file the copied FMU is refused
    alone = subprocess.run(
        sweep_command(bare_fmu, tmp_path / "none"), cwd=ROOT, capture_output=True, text=True
    )
    one_line_error(alone.returncode, alone.stderr)
    assert not (tmp_path / "none").exists()


def test_editing_the_vehicle_file_computes_the_runs_anew(bare_fmu, tmp_path):
    vehicle = _write(tmp_path / "v.toml", EXAMPLE)
    store = ResultStore(tmp_path / "out")
    specs = [RunSpec(80, 2, 0, seed=s, study="sweep", length_m=30.0) for s in (0, 1)]
    keys, failures = execute(
        bare_fmu, specs, store, workers=1, progress=False, vehicle_file=vehicle
    )
    assert not failures and len(store.load(keys)) == 2
    same, _ = execute(bare_fmu, specs, store, workers=1, progress=False, vehicle_file=vehicle)
    assert same == keys
    vehicle.write_text(EXAMPLE + "\n# edited\n", encoding="utf-8")
    edited, failures = execute(
        bare_fmu, specs, store, workers=1, progress=False, vehicle_file=vehicle
    )
    assert not failures and set(edited).isdisjoint(keys)
    assert len(store.load(edited)) == 2


def test_a_vehicle_file_edited_between_the_check_and_the_run_loses_no_run(
    bare_fmu, tmp_path, monkeypatch
):
    """A user edits the vehicle file while a sweep starts: the runs must either use the file
    that was checked or be reported, never be stored under keys the sweep does not collect
    (results.csv silently missing them, 'N runs in results.csv' still printed)."""
    vehicle = _write(tmp_path / "v.toml", EXAMPLE)
    real = runs._runner

    def edited_first(fmu_path, vehicle_file=None, identity=None):
        if not edited_first.done:
            vehicle.write_text(EXAMPLE + "\n# a comment added meanwhile\n", encoding="utf-8")
            edited_first.done = True
        return real(fmu_path, vehicle_file, identity)

    edited_first.done = False
    monkeypatch.setattr(runs, "_runner", edited_first)
    store = ResultStore(tmp_path / "out")
    specs = [RunSpec(80, 2, 0, seed=s, study="sweep", length_m=30.0) for s in (0, 1)]
    keys, failures = execute(
        bare_fmu, specs, store, workers=1, progress=False, vehicle_file=vehicle
    )
    assert edited_first.done
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    assert len(results) + len(failures) == len(specs), (
        f"{len(results)} rows in results.csv, {len(failures)} failures, of {len(specs)} runs;"
        f" run files: {sorted(p.stem for p in store.runs.glob('*.json'))}, keys: {keys}"
    )


@pytest.mark.slow
def test_ctrl_c_stops_a_sweep_with_a_vehicle_file_and_the_rerun_resumes(bare_fmu, tmp_path):
    vehicle = _write(tmp_path / "v.toml", EXAMPLE)
    out = tmp_path / "sweep"
    command = sweep_command(
        bare_fmu, out, "--vehicle", vehicle, "--seeds", "0,1,2,3,4,5,6,7", length_m=300.0
    )
    code, stderr, seconds, _ = interrupt(command, out / "runs", whole_group=True, after_runs=2)
    assert code == 130, stderr
    assert re.search(r"interrupted; \d+ of 8 runs stored, resume with the same command", stderr)
    assert "Traceback" not in stderr and seconds < 10
    before = _snapshot(out / "runs")
    assert 2 <= len(before) < 8
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    after = _snapshot(out / "runs")
    assert len(after) == 8 and all(after[name] == before[name] for name in before)
    assert pd.read_csv(out / "results.csv").vehicle.str.contains(NO_TILT).all()


# ----- 4. compare ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def compared(foreign_fmu, truck_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "out"
    done = run_harness(
        "compare", "--fmu", str(foreign_fmu), "--fmu", str(truck_fmu), "--out", str(out),
        "--iris", "2", "--crossfalls", "0", "--seeds", "0,1", "--speeds", "80",
        "--length", "100", "--no-validation", "--no-progress", timeout=600,
    )  # fmt: skip
    return done, out


@pytest.mark.slow
def test_compare_shows_no_difference_between_the_example_and_truck9dof(compared):
    done, out = compared
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "comparison.csv")
    foreign = table[table.model == "ForeignTruck"]
    assert set(foreign.crossfall_pct) == {0} and (foreign.seeds == 2).all()
    criteria = set(foreign.criterion)
    for wanted in ("mean_fl", "mean_rr", "dlc_fl", "dlc_rr", "A4_L_p95", "A4_R_p95", "pd_A4_p95"):
        assert wanted in criteria
    assert len(criteria) >= 26
    worst = foreign.difference.abs().max()
    assert worst < 1e-6, foreign.loc[foreign.difference.abs().idxmax()].to_dict()
    assert foreign[["ci_low", "ci_high"]].abs().max().max() < 1e-6  # paired: the same roads
    results = pd.read_csv(out / "results.csv")
    assert results[results.model == "ForeignTruck"].vehicle.str.contains(NO_TILT).all()


@pytest.mark.slow
def test_compare_report_says_the_example_sees_no_gravity_tilt(compared):
    """docs/harness.md: 'the results' vehicle column, drive's output and the compare report say
    so'."""
    done, out = compared
    assert done.returncode == 0, done.stderr
    report = (out / "report.md").read_text(encoding="utf-8")
    assert NO_TILT in report


# ----- validate -----------------------------------------------------------------------------------
_MAPPED_TRUCK = """
[vehicle]
speed = "speed"
crossfall = "crossfall"
liftoff = "liftoff_time"
road_left = "road_left"
road_right = "road_right"
[[axle]]
x = 0.0
left = { force = "Fz_fl" }
right = { force = "Fz_fr" }
[[axle]]
x = 3.5
left = { force = "Fz_rl" }
right = { force = "Fz_rr" }
"""


@pytest.mark.slow
def test_validate_takes_a_vehicle_file(truck_fmu, tmp_path):
    """Truck9DoF, copied under another name and mapped by a first-axle vehicle file, validates
    as Truck9DoF does (README: it passes)."""
    copy = Path(shutil.copyfile(truck_fmu, tmp_path / "Mapped.fmu"))
    vehicle = _write(tmp_path / "mapped.toml", _MAPPED_TRUCK)
    out = tmp_path / "validation"
    done = run_harness(
        "validate", "--fmu", str(copy), "--vehicle", str(vehicle), "--out", str(out), timeout=900
    )
    assert "internal error" not in done.stderr, done.stderr
    assert done.returncode == 0, done.stderr
    assert (out / "metrics.csv").is_file() and (out / "report.md").is_file()


@pytest.mark.slow
def test_validate_of_the_example_is_a_verdict_and_says_it_sees_no_gravity_tilt(bare_fmu, tmp_path):
    vehicle = _write(tmp_path / "v.toml", EXAMPLE)
    out = tmp_path / "validation"
    done = run_harness(
        "validate", "--fmu", str(bare_fmu), "--vehicle", str(vehicle), "--out", str(out),
        timeout=900,
    )  # fmt: skip
    assert "internal error" not in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert done.returncode in (0, 1), done.stderr
    said = done.stdout + done.stderr
    if (out / "report.md").is_file():
        said += (out / "report.md").read_text(encoding="utf-8")
    assert NO_TILT in said


# ----- 5. per-wheel roads: shift and interpolation ------------------------------------------------
TRACK = np.random.default_rng(7).normal(size=1000).cumsum() * 1e-3


def _shifted(track: np.ndarray, n: int) -> np.ndarray:
    return np.concatenate([np.full(min(n, track.size), track[0]), track[: max(track.size - n, 0)]])


def _by_hand(track: np.ndarray, samples: float) -> np.ndarray:
    """Linear interpolation written out: sample k reads track at k - samples, the first sample
    before the start."""
    out = np.empty_like(track)
    for k in range(track.size):
        at = k - samples
        if at <= 0:
            out[k] = track[0]
            continue
        i = math.floor(at)
        w = at - i
        out[k] = (
            track[i] if w == 0 or i + 1 >= track.size else (1 - w) * track[i] + w * track[i + 1]
        )
    return out


@pytest.mark.parametrize("samples", [0, 1, 7, 350, 999, 1000, 1500])
def test_a_whole_number_of_samples_is_an_exact_shift(samples):
    out = delayed(TRACK, float(samples))
    assert out.shape == TRACK.shape
    assert np.array_equal(out, _shifted(TRACK, samples))
    assert np.all(out[:samples] == TRACK[0])  # the first sample held before the start


def test_a_spacing_computed_in_floating_point_is_still_a_whole_shift():
    """3.5 m at 10 mm is 350.00000000000006 samples in floating point; the speed x step the
    runner uses is not exactly 0.01 either."""
    for spacing in (0.01, SPEED_80 * STEP_80, (60 / 3.6) * (0.01 / (60 / 3.6))):
        assert np.array_equal(delayed(TRACK, 3.5 / spacing), _shifted(TRACK, 350))


@pytest.mark.parametrize("samples", [0.5, 0.25, 1.75, 3.505 / 0.01, 350.5, 998.9, 1200.3])
def test_a_fractional_number_of_samples_is_linear_interpolation(samples):
    out = delayed(TRACK, samples)
    index = np.arange(TRACK.size)
    np.testing.assert_allclose(out, np.interp(index - samples, index, TRACK), rtol=0, atol=1e-15)
    np.testing.assert_allclose(out, _by_hand(TRACK, samples), rtol=1e-12, atol=1e-15)
    assert np.all(out[: math.ceil(samples)] == TRACK[0])


def _per_wheel_layout(x2, tracks=(2.0, 2.4), road_to_si=1e-3, crossfall=None) -> VehicleLayout:
    return VehicleLayout(
        source="by hand",
        axles=(
            Axle(0.0, Wheel(("z1l",), ("f1l",)), Wheel(("z1r",), ("f1r",)), tracks[0]),
            Axle(x2, Wheel(("z2l",), ("f2l",)), Wheel(("z2r",), ("f2r",)), tracks[1]),
        ),
        mode=RoadMode.PER_WHEEL,
        speed="v",
        crossfall=crossfall,
        road_to_si=road_to_si,
    )


def test_road_matrix_interpolates_a_rear_axle_between_samples_and_tilts_each_track():
    left, right = TRACK, TRACK[::-1].copy()
    matrix = _per_wheel_layout(3.505).road_matrix(left, right, 0.01, 0.02, {})
    assert matrix.shape == (TRACK.size, 4)
    index = np.arange(TRACK.size)
    expected = np.column_stack(
        [
            left - 0.02 * 1.0,
            right + 0.02 * 1.0,
            np.interp(index - 350.5, index, left) - 0.02 * 1.2,
            np.interp(index - 350.5, index, right) + 0.02 * 1.2,
        ]
    )
    np.testing.assert_allclose(matrix * 1e-3, expected, rtol=1e-12, atol=1e-15)  # in mm
    # with a crossfall parameter the vehicle is tilted by gravity, not by its road
    tilted = _per_wheel_layout(3.505, crossfall="bank").road_matrix(left, right, 0.01, 0.02, {})
    np.testing.assert_allclose(tilted * 1e-3, expected + [0.02, -0.02, 0.024, -0.024], atol=1e-15)


def test_road_matrix_of_a_whole_spacing_is_the_exact_shift_in_the_fmu_units(foreign_fmu):
    layout = FmuRunner(foreign_fmu).layout
    left, right = TRACK, TRACK[::-1].copy()
    values = {"wheelbase": 3.5, "track_front": 2.0, "track_rear": 2.0}
    matrix = layout.road_matrix(left, right, SPEED_80 * STEP_80, 0.0, values)
    assert np.array_equal(matrix[:, 0], left / 1e-3)
    assert np.array_equal(matrix[:, 2], _shifted(left, 350) / 1e-3)
    assert np.array_equal(matrix[:, 3], _shifted(right, 350) / 1e-3)
    # 3.505 m: half a sample more, interpolated
    values["wheelbase"] = 3.505
    matrix = layout.road_matrix(left, right, 0.01, 0.0, values)
    index = np.arange(TRACK.size)
    np.testing.assert_allclose(
        matrix[:, 2] * 1e-3, np.interp(index - 350.5, index, left), rtol=1e-12, atol=1e-15
    )


# ----- 6. units from the modelDescription ---------------------------------------------------------
def _md(tmp_path, road="mm", force="kN", speed="km/h", crossfall=None, units="", types="",
        road_type=None, force_type=None, extra=""):  # fmt: skip
    """A hand-made FMI 2.0 modelDescription: parameters v, bank, x2; inputs z1l..z2r; outputs
    f1l..f2r, read with fmpy."""

    def real(unit, extra="", declared=None):  # FMI 2.0: declaredType is the <Real>'s
        u = f' unit="{unit}"' if unit is not None else ""
        d = f' declaredType="{declared}"' if declared else ""
        return ("", f"<Real{d}{u}{extra}/>")

    variables = [("v", "parameter", *real(speed, ' start="22.2"'))]
    variables.append(("bank", "parameter", *real(crossfall, ' start="0"')))
    variables.append(("x2", "parameter", *real("m", ' start="4"')))
    for name in ("z1l", "z1r", "z2l", "z2r"):
        variables.append((name, "input", *real(road, ' start="0"', road_type)))
    for name in ("f1l", "f1r", "f2l", "f2r"):
        variables.append((name, "output", *real(force, "", force_type)))
    lines = []
    for i, (name, causality, declared, element) in enumerate(variables):
        variability = "fixed" if causality == "parameter" else "continuous"
        lines.append(
            f'<ScalarVariable name="{name}" valueReference="{i}" causality="{causality}"'
            f' variability="{variability}"{declared}>{element}</ScalarVariable>'
        )
    outputs = "".join(
        f'<Unknown index="{i + 1}"/>' for i, v in enumerate(variables) if v[1] == "output"
    )
    xml = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Hand" guid="{{8c4e810f-3df3-4a00-8276}}">
<CoSimulation modelIdentifier="Hand"/>
<UnitDefinitions>{units}</UnitDefinitions>
<TypeDefinitions>{types}</TypeDefinitions>
<ModelVariables>{"".join(lines)}{extra}</ModelVariables>
<ModelStructure><Outputs>{outputs}</Outputs></ModelStructure>
</fmiModelDescription>
"""
    path = tmp_path / "modelDescription.xml"
    path.write_text(xml, encoding="utf-8")
    return read_model_description(str(path), validate=False)


HAND_FILE = """
[vehicle]
speed = "v"
{crossfall}
force_sign = {sign}
[[axle]]
x = 0.0
track = 2.0
left = {{ road = "z1l", force = "f1l" }}
right = {{ road = "z1r", force = "f1r" }}
[[axle]]
x = "x2"
track = 2.0
left = {{ road = "z2l", force = "f2l" }}
right = {{ road = "z2r", force = "f2r" }}
"""


def _layout(tmp_path, md, crossfall=False, sign=1) -> VehicleLayout:
    text = HAND_FILE.format(crossfall='crossfall = "bank"' if crossfall else "", sign=sign)
    return read_vehicle_file(_write(tmp_path / "hand.toml", text), md)


def _unit(name: str, factor: float, offset: float = 0.0, **exponents: int) -> str:
    attributes = "".join(f' {k}="{v}"' for k, v in exponents.items())
    base = f'<BaseUnit{attributes} factor="{factor!r}" offset="{offset!r}"/>'
    return f'<Unit name="{name}">{base}</Unit>'


@pytest.mark.parametrize(
    "unit, units, to_si",
    [
        ("m", "", 1.0),
        ("mm", "", 1e-3),
        ("cm", "", 1e-2),
        (None, "", 1.0),  # no unit: SI
        ("millimetre", _unit("millimetre", 0.001, m=1), 1e-3),
        ("furlong", _unit("furlong", 201.168, m=1), 201.168),
    ],
    ids=["m", "mm", "cm", "none", "UnitDefinition millimetre", "UnitDefinition furlong"],
)
def test_road_inputs_in_the_modelDescription_unit(tmp_path, unit, units, to_si):
    layout = _layout(tmp_path, _md(tmp_path, road=unit, units=units))
    assert layout.road_to_si == pytest.approx(to_si, rel=1e-15)
    matrix = layout.road_matrix(TRACK, TRACK, 0.01, 0.0, {"x2": 4.0})
    np.testing.assert_allclose(matrix[:, 0], TRACK / to_si, rtol=1e-15)


@pytest.mark.parametrize(
    "unit, units, to_si",
    [
        ("N", "", 1.0),
        ("kN", "", 1e3),
        (None, "", 1.0),
        ("kilonewton", _unit("kilonewton", 1000.0, kg=1, m=1, s=-2), 1e3),
    ],
    ids=["N", "kN", "none", "UnitDefinition kilonewton"],
)
@pytest.mark.parametrize("sign", [1, -1])
def test_forces_in_the_modelDescription_unit_and_the_file_sign(tmp_path, unit, units, to_si, sign):
    layout = _layout(tmp_path, _md(tmp_path, force=unit, units=units), sign=sign)
    assert layout.force_to_si == pytest.approx(sign * to_si, rel=1e-15)
    raw = {f"f{a}{s}": np.array([sign * 30.0, sign * 31.0]) for a in "12" for s in "lr"}
    forces = layout.wheel_forces(raw)
    assert list(forces) == list(WHEELS)
    np.testing.assert_allclose(forces["fl"], np.array([30.0, 31.0]) * to_si, rtol=1e-15)


@pytest.mark.parametrize(
    "unit, units, to_si",
    [
        ("m/s", "", 1.0),
        ("km/h", "", 1 / 3.6),
        (None, "", 1.0),
        ("kph", _unit("kph", 1 / 3.6, m=1, s=-1), 1 / 3.6),
        ("knot", _unit("knot", 1852 / 3600, m=1, s=-1), 1852 / 3600),
    ],
    ids=["m/s", "km/h", "none", "UnitDefinition kph", "UnitDefinition knot"],
)
def test_speed_in_the_modelDescription_unit(tmp_path, unit, units, to_si):
    layout = _layout(tmp_path, _md(tmp_path, speed=unit, units=units))
    assert layout.speed_to_si == pytest.approx(to_si, rel=1e-15)
    parameters = layout.fmu_parameters(SPEED_80, 0.0, {})
    assert parameters == {"v": pytest.approx(SPEED_80 / to_si, rel=1e-14)}


@pytest.mark.parametrize(
    "unit, value",
    [
        ("1", 0.05),
        (None, 0.05),
        ("%", 5.0),
        ("rad", math.atan(0.05)),
        ("deg", math.degrees(math.atan(0.05))),
    ],
    ids=["1", "none", "%", "rad", "deg"],
)
def test_crossfall_parameter_in_the_modelDescription_unit(tmp_path, unit, value):
    layout = _layout(tmp_path, _md(tmp_path, crossfall=unit), crossfall=True)
    assert layout.gravity_tilt and NO_TILT not in layout.describe()
    parameters = layout.fmu_parameters(SPEED_80, 0.05, {"x2": 5.0})
    assert parameters["bank"] == pytest.approx(value, rel=1e-14)
    assert parameters["x2"] == 5.0
    # the road is not tilted when the FMU tilts gravity
    matrix = layout.road_matrix(TRACK, TRACK, 0.01, 0.05, {"x2": 4.0})
    np.testing.assert_allclose(matrix[:, 0] * 1e-3, TRACK, rtol=1e-15)
    assert math.degrees(math.atan(0.05)) == pytest.approx(2.862405226, rel=1e-9)


def test_the_unit_of_a_declared_type_is_the_variable_s_unit(tmp_path):
    """FMI 2.0: a variable without a unit attribute has the unit of its declaredType. A road
    input declared as type 'Height' (unit mm) is in mm, a force of type 'Load' (unit kN) in
    kN: taking them as SI would feed the FMU road heights 1000 times too small."""
    types = (
        '<SimpleType name="Height"><Real unit="mm"/></SimpleType>'
        '<SimpleType name="Load"><Real unit="kN"/></SimpleType>'
    )
    md = _md(tmp_path, road=None, force=None, types=types, road_type="Height", force_type="Load")
    layout = _layout(tmp_path, md)
    assert layout.road_to_si == pytest.approx(1e-3)
    assert layout.force_to_si == pytest.approx(1e3)


@pytest.mark.parametrize(
    "md_options, crossfall, words",
    [
        (dict(road="kN"), False, ["z1l", "kN"]),
        (dict(road="furlong"), False, ["z1l", "furlong"]),  # no UnitDefinition
        (dict(road="m2", units=_unit("m2", 1.0, m=2)), False, ["z1l", "m2"]),  # not a length
        (dict(force="mm"), False, ["f1l", "mm"]),
        (dict(force="kg"), False, ["f1l", "kg"]),
        (dict(speed="rpm"), False, ["[vehicle] speed", "rpm"]),
        (dict(speed="m"), False, ["[vehicle] speed"]),
        (dict(crossfall="m"), True, ["[vehicle] crossfall", "bank"]),
        (dict(crossfall="grad"), True, ["[vehicle] crossfall", "bank"]),
    ],
    ids=[
        "road in kN",
        "road in an undefined unit",
        "road unit of area",
        "force in mm",
        "force in kg",
        "speed in rpm",
        "speed in m",
        "crossfall in m",
        "crossfall in grad",
    ],
)
def test_a_unit_the_harness_cannot_convert_is_refused_naming_it(
    tmp_path, md_options, crossfall, words
):
    md = _md(tmp_path, **md_options)
    with pytest.raises(VehicleFileError) as error:
        _layout(tmp_path, md, crossfall=crossfall)
    message = str(error.value)
    assert str(tmp_path / "hand.toml") in message
    for word in words:
        assert word in message, message


def test_a_unit_with_an_offset_is_refused_naming_the_model_description(tmp_path):
    md = _md(tmp_path, road="ft", units=_unit("ft", 0.3048, 0.1, m=1))
    with pytest.raises(VehicleFileError) as error:
        _layout(tmp_path, md)
    message = str(error.value)
    assert "modelDescription.xml" in message and "hand.toml" not in message, message
    assert "'z1l'" in message and "'ft'" in message and "offset 0.1" in message, message


@pytest.mark.parametrize("element", ["Integer", "Boolean"])
def test_a_road_input_that_is_not_real_is_refused(tmp_path, element):
    start = "false" if element == "Boolean" else "0"
    extra = (
        '<ScalarVariable name="gear" valueReference="99" causality="input"'
        f' variability="discrete"><{element} start="{start}"/></ScalarVariable>'
    )
    md = _md(tmp_path, extra=extra)
    text = HAND_FILE.format(crossfall="", sign=1).replace('road = "z2r"', 'road = "gear"')
    with pytest.raises(VehicleFileError, match=f"gear.*{element}"):
        read_vehicle_file(_write(tmp_path / "hand.toml", text), md)


def test_road_inputs_of_different_units_are_refused(tmp_path):
    md = _md(tmp_path)
    for variable in md.modelVariables:
        if variable.name == "z2r":
            variable.unit = "m"
    with pytest.raises(VehicleFileError, match="different units"):
        _layout(tmp_path, md)


def test_the_example_fmu_declares_its_units_as_the_readme_says(foreign_fmu):
    md = read_model_description(str(foreign_fmu))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["vx"] == "km/h" and units["zr_FL"] == "mm" and units["Ftz_RR"] == "kN"
    assert "crossfall" not in units


# ----- found in review --------------------------------------------------------------------------
def _first_axle_layout(tracks: tuple[float, ...]) -> VehicleLayout:
    axles = tuple(
        Axle(x=float(x), left=Wheel((), (f"f{i}l",)), right=Wheel((), (f"f{i}r",)), track=t)
        for i, (x, t) in enumerate(zip((0.0, 3.5, 5.0), tracks), start=1)
    )
    return VehicleLayout(
        source="test", axles=axles, mode=RoadMode.FIRST_AXLE, first_axle_inputs=("zl", "zr"),
        crossfall=None,
    )  # fmt: skip


def test_crossfall_in_first_axle_roads_needs_one_track():
    """The FMU delays the first axle's tilted road to its other axles: with another track there
    the tilt would twist the vehicle, so it is refused; with one track it is a rigid tilt."""
    road = np.zeros(10)
    with pytest.raises(VehicleFileError, match="tracks differ"):
        _first_axle_layout((2.0, 1.8, 2.0)).road_matrix(road, road, 0.01, 0.03, {})
    matrix = _first_axle_layout((2.0, 2.0, 2.0)).road_matrix(road, road, 0.01, 0.03, {})
    assert matrix[0].tolist() == pytest.approx([-0.03, 0.03])


def test_a_crossfall_parameter_of_the_other_sign(tmp_path):
    """crossfall_sign = -1: an FMU whose crossfall is + = right side lower gets it negated."""
    text = "[vehicle]\nspeed = 'v'\ncrossfall = 'bank'\ncrossfall_sign = -1\n" + "".join(
        f"[[axle]]\nx = {x}\nleft = {{ road = 'z{i}l', force = 'f{i}l' }}\n"
        f"right = {{ road = 'z{i}r', force = 'f{i}r' }}\n"
        for i, x in ((1, 0.0), (2, "'x2'"))
    )
    vehicle = tmp_path / "v.toml"
    vehicle.write_text(text, encoding="utf-8")
    layout = read_vehicle_file(vehicle, _md(tmp_path, crossfall="1"))
    assert layout.fmu_parameters(SPEED_80, 0.05, {})["bank"] == -0.05
    vehicle.write_text(text.replace("crossfall = 'bank'\n", ""), encoding="utf-8")
    with pytest.raises(VehicleFileError, match="no crossfall parameter to sign"):
        read_vehicle_file(vehicle, _md(tmp_path, crossfall="1"))


# ----- issue 25: unit factors, start values, FMI versions, the crossfall limit -----------------
def _edited_fmu(fmu: Path, dest: Path, *edits: tuple[str, str]) -> Path:
    """A copy of fmu (with its vehicle file, if it has one) whose modelDescription.xml has each
    (old, new) edit at every occurrence: a hostile FMU made from a good one."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(dest, "w") as copy:
        for info in source.infolist():
            data = source.read(info)
            if info.filename == "modelDescription.xml":
                for old, new in edits:
                    assert old.encode() in data, f"{fmu.name} no longer has {old!r}"
                    data = data.replace(old.encode(), new.encode())
            copy.writestr(info, data)
    if fmu.with_suffix(".toml").is_file():
        shutil.copyfile(fmu.with_suffix(".toml"), dest.with_suffix(".toml"))
    return dest


#: ForeignTruck's road heights in a unit of its own (the harness then reads the UnitDefinition's
#: factor, not its table of known units), with another factor to metres.
def _road_factor(factor: str) -> tuple[tuple[str, str], ...]:
    return (('"mm"', '"u"'), ('m="1" factor="0.001"', f'm="1" factor="{factor}"'))


HOSTILE_UNITS = [
    pytest.param(_road_factor("-0.001"), ["zr_FL", "'u'", "-0.001"], id="road factor -0.001"),
    pytest.param(_road_factor("1e300"), ["zr_FL", "1e+300"], id="road factor 1e300"),
    pytest.param(_road_factor("1e-300"), ["zr_FL", "1e-300"], id="road factor 1e-300"),
    pytest.param(_road_factor("0"), ["zr_FL", "factor 0"], id="road factor 0"),
    pytest.param(_road_factor("nan"), ["zr_FL", "nan"], id="road factor nan"),
    pytest.param(
        (('"km/h"', '"kph"'), ('factor="0.2777777777777778"', 'factor="0"')),
        ["'vx'", "'kph'", "factor 0"],
        id="speed factor 0",
    ),
    pytest.param(
        (('"km/h"', '"kph"'), ('factor="0.2777777777777778"', 'factor="inf"')),
        ["'vx'", "inf"],
        id="speed factor inf",
    ),
    pytest.param(
        (('"kN"', '"kn"'), ('factor="1000.0"', 'factor="-1000.0"')),
        ["Ftz_", "'kn'", "-1000"],
        id="force factor -1000",
    ),
]


@pytest.mark.parametrize("edits, words", HOSTILE_UNITS)
def test_a_unit_factor_that_is_not_positive_finite_and_plausible_is_refused(
    run_cli, foreign_fmu, road_csv, tmp_path, edits, words
):
    """Issue 25, item 11: a road factor of -0.001 drove an inverted road (exit 0), 1e300 a flat
    one (pd_A4 0), a speed factor of 0 was `internal error: ZeroDivisionError`. The factor is
    the FMU's: the line names the FMU's modelDescription, not the vehicle file (review: it said
    "ForeignTruck.toml: road input zr_FL: ...")."""
    fmu = _edited_fmu(foreign_fmu, tmp_path / "hostile" / "ForeignTruck.fmu", *edits)
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli("drive", "--fmu", fmu, "--road", road_csv, "--out", out)
    line = one_line_error(code, err)
    assert line.startswith(f"error: {fmu}: modelDescription.xml: "), line
    assert str(fmu.with_suffix(".toml")) not in line, line
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert "1e-06 to 1000" in line or "0.001 to 1e+06" in line or "0.001 to 1000" in line, line
    assert not stdout and not out.parent.exists()


#: ForeignTruck's own unit names (which the harness knows) with a BaseUnit that says otherwise.
KNOWN_NAME_UNITS = [
    pytest.param(
        ('m="1" factor="0.001"', 'm="1" factor="-0.001"'),
        ["'zr_FL'", "'mm'", "-0.001", "1e-06 to 1000"],
        id="mm factor -0.001",
    ),
    pytest.param(
        ('m="1" factor="0.001"', 'm="1" factor="0.01"'),
        ["'zr_FL'", "'mm'", "0.01", "0.001"],
        id="mm factor 0.01",
    ),
    pytest.param(
        ('m="1" factor="0.001"', 'm="1" factor="0.001" offset="5"'),
        ["'zr_FL'", "'mm'", "offset 5"],
        id="mm offset 5",
    ),
    pytest.param(
        ('m="1" factor="0.001"', 'kg="1" factor="0.001"'),
        ["'zr_FL'", "'mm'", "not a length"],
        id="mm in kg",
    ),
    pytest.param(
        ('factor="0.2777777777777778"', 'factor="1"'),
        ["'vx'", "'km/h'", "factor 1 ", "0.277778"],
        id="km/h factor 1",
    ),
    pytest.param(
        ('factor="1000.0"', 'factor="1e-300"'),
        ["'Ftz_", "'kN'", "1e-300"],
        id="kN factor 1e-300",
    ),
]


@pytest.mark.parametrize("edit_, words", KNOWN_NAME_UNITS)
def test_a_known_unit_name_does_not_hide_its_base_unit(
    run_cli, foreign_fmu, road_csv, tmp_path, edit_, words
):
    """Review of issue 25, item 11: `<Unit name="mm"><BaseUnit m="1" factor="-0.001"/>` drove
    with the harness's own 0.001 for "mm" (exit 0, no word). The BaseUnit is the unit's
    definition (FMI 2.0/3.0); a name that says otherwise is refused naming both."""
    fmu = _edited_fmu(foreign_fmu, tmp_path / "hostile" / "ForeignTruck.fmu", edit_)
    out = tmp_path / "out" / "row.csv"
    code, stdout, err = run_cli("drive", "--fmu", fmu, "--road", road_csv, "--out", out)
    line = one_line_error(code, err)
    assert line.startswith(f"error: {fmu}: modelDescription.xml: "), line
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert not stdout and not out.parent.exists()


@pytest.mark.parametrize(
    "unit, units, to_si",
    [
        ("mm", _unit("mm", 0.001, m=1), 0.001),
        ("mm", _unit("mm", 0.0010000001, m=1), 0.0010000001),  # rounded: the declared one
        ("mm", '<Unit name="mm"/>', 0.001),  # no BaseUnit: the name is all there is
        ("m", _unit("m", 1.0, m=1), 1.0),
    ],
    ids=["mm 0.001", "mm rounded", "mm without BaseUnit", "m"],
)
def test_a_known_unit_name_takes_its_declared_factor(tmp_path, unit, units, to_si):
    layout = _layout(tmp_path, _md(tmp_path, road=unit, units=units))
    assert layout.road_to_si == to_si


@pytest.mark.parametrize(
    "factor, fine",
    [(1e-6, True), (201.168, True), (1e3, True), (9.9e-7, False), (1.01e3, False)],
    ids=["micrometre", "furlong", "kilometre", "below a micrometre", "above a kilometre"],
)
def test_a_length_unit_is_taken_from_a_micrometre_to_a_kilometre(tmp_path, factor, fine):
    md = _md(tmp_path, road="u", units=_unit("u", factor, m=1))
    if fine:
        assert _layout(tmp_path, md).road_to_si == factor
    else:
        with pytest.raises(VehicleFileError, match="1e-06 to 1000"):
            _layout(tmp_path, md)


@pytest.mark.parametrize("start", ["abc", "nan", "inf", ""])
def test_a_parameter_start_value_that_is_no_number_is_refused_naming_it(
    run_cli, foreign_fmu, road_csv, tmp_path, start
):
    """Issue 25, item 11: start="abc" was `internal error: ValueError: could not convert`."""
    edit_ = ('<Real start="3.5" unit="m"/>', f'<Real start="{start}" unit="m"/>')
    fmu = _edited_fmu(foreign_fmu, tmp_path / "hostile" / "ForeignTruck.fmu", edit_)
    code, stdout, err = run_cli("drive", "--fmu", fmu, "--road", road_csv)
    line = one_line_error(code, err)
    assert str(fmu) in line and f"'wheelbase' has start=\"{start}\"" in line, line
    assert "finite number" in line and not stdout


@pytest.mark.parametrize("beside", [True, False], ids=["with its vehicle file", "contract"])
def test_an_fmi_1_fmu_is_named_as_such(run_cli, foreign_fmu, truck_fmu, road_csv, tmp_path, beside):
    """Issue 25, item 16: an FMI 1.0 FMU was "not a readable FMU: int() argument must be a
    string, a bytes-like object or a real number, not 'NoneType'"."""
    source = foreign_fmu if beside else truck_fmu
    edit_ = ('fmiVersion="2.0"', 'fmiVersion="1.0"')
    fmu = _edited_fmu(source, tmp_path / "old" / source.name, edit_)
    code, _, err = run_cli("drive", "--fmu", fmu, "--road", road_csv)
    line = one_line_error(code, err)
    assert f"{fmu} is an FMI 1.0 FMU" in line and "FMI 2.0 and 3.0" in line, line
    assert "NoneType" not in line


def _tilted_geometry(path: Path, crossfall: float) -> Path:
    path.write_text(f"x,crossfall,curvature\n-100,{crossfall},0\n1000,{crossfall},0\n")
    return path


@pytest.mark.parametrize(
    "command, options, words",
    [
        ("drive", ("--crossfall", "80"), ["80 %", "+-15 %"]),
        ("drive", ("--crossfall", "-16"), ["-16 %", "+-15 %"]),
        ("drive", ("--crossfall", "1e308"), ["1e+308 %", "+-15 %"]),  # was a numpy warning too
        ("drive", ("--crossfall", "10", "--geometry", "G"), ["G", "20 %", "+-15 %"]),
        ("sweep", ("--crossfalls", "0,80"), ["80 %", "+-15 %"]),
        ("sweep", ("--crossfalls", "10", "--geometry", "G"), ["G", "20 %", "+-15 %"]),
        ("compare", ("--crossfalls", "0,80"), ["80 %", "+-15 %"]),
        ("demo", ("--crossfall", "0.8"), ["80 %", "+-15 %"]),  # FmuRunner.drive itself
    ],
    ids=[
        "drive 80",
        "drive -16",
        "drive 1e308",
        "drive 10 on 10",
        "sweep 80",
        "sweep 10 on 10",
        "compare 80",
        "demo 80",
    ],
)
def test_the_crossfall_limit_holds_where_the_crossfall_goes_into_the_road(
    run_cli, bare_fmu, foreign_fmu, truck_fmu, road_csv, tmp_path, command, options, words
):
    """Issue 25, item 10: `drive --fmu ForeignTruck.fmu --crossfall 80` (no crossfall parameter:
    the crossfall goes into the road heights) exited 0 with pd_A4_p95 192.9 %. With a geometry
    of 10 % the total is what is limited."""
    geometry = _tilted_geometry(tmp_path / "my geometry.csv", 0.10)
    options = tuple(str(geometry) if o == "G" else o for o in options)
    words = [str(geometry) if w == "G" else w for w in words]
    out = tmp_path / "out"
    shutil.copyfile(foreign_fmu.with_suffix(".toml"), bare_fmu.with_suffix(".toml"))
    argv = {
        "drive": ("drive", "--fmu", bare_fmu, "--road", road_csv, "--out", out / "row.csv"),
        "sweep": ("sweep", "--fmu", bare_fmu, "--out", out, "--length", "60", "--no-progress"),
        "demo": ("demo", "--fmu", bare_fmu),
        "compare": (
            "compare", "--fmu", bare_fmu, "--fmu", truck_fmu, "--out", out, "--speeds", "80",
            "--iris", "2", "--length", "60", "--no-progress",
        ),
    }[command]  # fmt: skip
    code, stdout, err = run_cli(*argv, *options)
    line = one_line_error(code, err)
    for word in words:
        assert word in line, f"{word!r} not in {line!r}"
    assert "pd_A4" not in stdout and not out.exists()


def test_the_limit_is_the_models_own():
    """One crossfall limit, the models': the harness refuses what an FMU of the project would."""
    from vehicle_fmi.parameters import MAX_ABS_CROSSFALL as MODELS

    from harness.vehicles import contract

    assert contract.MAX_ABS_CROSSFALL == MODELS
    assert contract.crossfall_problem(MODELS) is None
    assert contract.crossfall_problem(-MODELS) is None
    for beyond in (math.nextafter(MODELS, 1.0), -0.8, math.nan, math.inf):
        assert "+-15 %" in contract.crossfall_problem(beyond)


def test_a_road_beyond_the_fmus_unit_is_named_without_a_numpy_warning(foreign_fmu):
    """Issue 25, item 16: a road height that overflows in the FMU's unit (mm) printed numpy's
    "RuntimeWarning: overflow encountered in divide" before the error line."""
    runner = FmuRunner(foreign_fmu)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RunInputError, match="road heights must be finite"):
            runner.drive(np.full(5, 1e308), np.zeros(5), STEP_80, SPEED_80, 0.0)
