"""RoadProfile.fmu: the road as an FMU without Python (fmu_src/native/road_profile.c).

Its C reader is held to harness/road/profile_io.py: the same heights from the same files, the
same refusals in the same words. Past the end of the road it fails, never plays zeros.
"""

from __future__ import annotations

import math
import subprocess
import zipfile

import numpy as np
import pytest
from conftest import ROOT
from helpers import HandDriven, run_harness
from test_profile_io import (
    LINE_LIMIT,
    MALFORMED_CSV,
    MALFORMED_ERD,
    NOT_A_PROFILE,
    NOT_TEXT,
    SPREADSHEET_CSV,
    THREE_CHANNEL_ERD,
    _sparse,
    in_a_fresh_process,
)

from harness.road.generator import RoadSpec, generate
from harness.road.profile_io import (
    MAX_PROFILE_BYTES,
    ProfileFileError,
    read_profile,
    write_profile,
)

SPEED = 80 / 3.6


@pytest.fixture(scope="module")
def profile():
    return generate(RoadSpec(iri=4.0, seed=5, length_m=30.0))


def play(fmu, steps: int, profile_file=None, speed: float = SPEED, step: float | None = None):
    """(road_left, road_right, x_front) after each of `steps` steps, the last status, the log."""
    road = HandDriven(fmu)
    if profile_file is not None:
        road.fmu.setString([road.vr["profile"]], [str(profile_file)])
    status = road.initialise(speed=speed)
    rows = [road.get("road_left", "road_right", "x_front")] if status == 0 else []
    step = step or 0.01 / speed  # one 10 mm sample per step
    for k in range(steps if status == 0 else 0):
        status = road.status(
            "doStep", currentCommunicationPoint=k * step, communicationStepSize=step
        )
        if status != 0:
            break
        rows.append(road.get("road_left", "road_right", "x_front"))
    road.free()
    return np.array(rows), status, road.log


@pytest.mark.parametrize("suffix", [".csv", ".erd"])
def test_plays_a_file_as_the_harness_reads_it(road_fmu, profile, tmp_path, suffix):
    path = write_profile(profile, tmp_path / f"road{suffix}")
    expected = read_profile(path)
    rows, status, log = play(road_fmu, expected.x.size - 1, path)
    assert status == 0, log
    assert rows[:, 0] == pytest.approx(expected.left, rel=1e-12, abs=1e-15)
    assert rows[:, 1] == pytest.approx(expected.right, rel=1e-12, abs=1e-15)
    assert rows[:, 2] == pytest.approx(expected.x, abs=1e-9)


@pytest.mark.parametrize("text", SPREADSHEET_CSV.values(), ids=SPREADSHEET_CSV)
def test_plays_a_csv_as_spreadsheets_write_it_as_the_harness_reads_it(road_fmu, tmp_path, text):
    path = tmp_path / "sheet.csv"
    path.write_bytes(text.encode("utf-8"))
    rows, status, log = play(road_fmu, 2, path)
    assert status == 0, log
    assert rows[:, 0] == pytest.approx(read_profile(path).left, rel=1e-12)
    assert rows[:, 1] == pytest.approx([-1e-3, -2e-3, -3e-3], rel=1e-12)


def test_an_erd_in_mm_with_three_channels_takes_the_named_tracks(road_fmu, tmp_path):
    path = tmp_path / "ltpp.erd"
    path.write_text(THREE_CHANNEL_ERD)
    expected = read_profile(path)
    played, status, log = play(road_fmu, 49, path, step=0.025 / SPEED)
    assert status == 0, log
    assert played[10, 0] == pytest.approx(1.0e-3) and played[10, 1] == pytest.approx(3.0e-3)
    assert played[:, 0] == pytest.approx(expected.left) and played[:, 1] == pytest.approx(
        expected.right
    )


def test_between_samples_it_interpolates_and_at_half_speed_it_plays_each_sample_twice(
    road_fmu, profile, tmp_path
):
    path = write_profile(profile, tmp_path / "road.csv")
    expected = read_profile(path)
    rows, status, log = play(road_fmu, 200, path, speed=SPEED / 2, step=0.01 / SPEED)
    assert status == 0, log
    midpoints = 0.5 * (expected.left[:100] + expected.left[1:101])
    assert rows[1::2, 0] == pytest.approx(midpoints, rel=1e-9, abs=1e-15)
    assert rows[::2, 0] == pytest.approx(expected.left[:101], rel=1e-9, abs=1e-15)


def test_the_test_driver_leaves_no_unpacked_copy_behind(road_fmu, tmp_path, monkeypatch):
    """Each HandDriven unpacks the FMU (2 MB with its road); 100 copies a run piled up in /tmp."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    _, status, log = play(road_fmu, 3)
    assert status == 0, log
    assert not list(tmp_path.iterdir())


def test_past_the_end_of_the_road_it_fails_instead_of_playing_zeros(road_fmu, profile, tmp_path):
    path = write_profile(profile, tmp_path / "road.csv")
    x = read_profile(path).x
    samples = x.size
    rows, status, log = play(road_fmu, samples + 5, path)
    assert status == 3  # fmi2Error
    assert len(rows) == samples  # every sample played, then the error
    end, step = float(x[-1] - x[0]) / SPEED, 0.01 / SPEED
    refused = (samples - 1) * step + step  # the end of the step play() took from sample `samples`
    assert log[-1].startswith(
        f"[error] fmi2DoStep: the step to t = {refused!r} s is past the end of the"
        f" road, which the front axle reaches at t = {end!r} s at speed = {SPEED!r} m/s (x_front ="
    ), log
    assert log[-1].endswith("); the step is refused, outputs hold their last values")


@pytest.mark.parametrize(
    "suffix, text, message",
    [(".csv", *case) for case in MALFORMED_CSV] + [(".erd", *case) for case in MALFORMED_ERD],
)
def test_a_malformed_file_is_refused_in_the_words_of_the_harness(
    road_fmu, tmp_path, suffix, text, message
):
    path = tmp_path / f"bad{suffix}"
    path.write_text(text)
    with pytest.raises(ProfileFileError, match=message) as harness_words:
        read_profile(path)
    _, status, log = play(road_fmu, 1, path)
    assert status == 3
    assert log[-1] == f"[error] fmi2ExitInitializationMode: ProfileFileError: {harness_words.value}"


PLAY_IN_C = """
    from helpers import HandDriven
    def prepare(fmu, path):
        road = HandDriven(fmu)
        road.fmu.setString([road.vr["profile"]], [path])
        def attempt():
            status = road.initialise()
            return [status, road.log[-1] if road.log else ""]
        return attempt
"""


REFUSED_CHEAPLY = {**NOT_A_PROFILE, **NOT_TEXT}


@pytest.mark.parametrize("make, words", REFUSED_CHEAPLY.values(), ids=REFUSED_CHEAPLY)
def test_what_is_no_profile_file_is_refused_at_once_in_the_words_of_the_harness(
    road_fmu, tmp_path, make, words
):
    """The C reader rose to 1 GiB of RSS to refuse a 1 GiB file, a FIFO hung
    fmi2ExitInitializationMode, and a 600 MB line of NUL bytes grew its line buffer to 600 MB:
    a file is now refused by its file system entry alone, and text by the first NUL byte or
    overlong line, in the block it is read in."""
    path = make(tmp_path)
    refused = in_a_fresh_process(PLAY_IN_C, str(road_fmu), str(path), timeout=30)
    status, message = refused["result"]
    assert status == 3
    assert message == f"[error] fmi2ExitInitializationMode: ProfileFileError: {path}: {words}"
    assert refused["rss_mb"] < 20 and refused["seconds"] < 2, refused


def test_the_c_reader_opens_a_file_at_the_size_limit(road_fmu, tmp_path):
    """A file of exactly the limit is opened (the limit is not lower than stated): 640 MB of NUL
    bytes are refused at the first, in the words of the harness."""
    path = _sparse(tmp_path / "road.csv", MAX_PROFILE_BYTES)
    read = in_a_fresh_process(PLAY_IN_C, str(road_fmu), str(path))
    status, message = read["result"]
    with pytest.raises(ProfileFileError) as harness_words:
        read_profile(path)
    assert status == 3
    assert message == f"[error] fmi2ExitInitializationMode: ProfileFileError: {harness_words.value}"
    assert read["rss_mb"] < 20, read


@pytest.mark.parametrize("suffix, text, words", LINE_LIMIT.values(), ids=LINE_LIMIT)
def test_a_line_may_be_as_long_as_the_limit_and_no_longer_in_the_c_reader_too(
    road_fmu, tmp_path, suffix, text, words
):
    path = tmp_path / f"road{suffix}"
    path.write_text(text)
    _, status, log = play(road_fmu, 1, path)
    if words is None:
        assert status == 0, log
    else:
        assert status == 3
        assert log[-1] == f"[error] fmi2ExitInitializationMode: ProfileFileError: {path}: {words}"


def test_a_missing_file_and_a_bad_speed_are_named(road_fmu, tmp_path):
    _, status, log = play(road_fmu, 1, tmp_path / "none.csv")
    assert status == 3 and any("none.csv: no such file" in line for line in log), log
    _, status, log = play(road_fmu, 1, None, speed=0.0, step=1e-3)
    assert status == 3 and any("'speed' must be > 0 m/s, got 0.0" in line for line in log), log


def test_its_speed_range_is_the_vehicles_and_both_bounds_are_kept(road_fmu):
    """The road took any speed > 0 (its min the smallest double); now the vehicles' range, from
    one place (road_fmu.SPEED_RANGE_M_S: the C header and modelDescription.xml), refused in the
    vehicles' words."""
    from fmpy import read_model_description
    from truck9dof_lib.parameters import SPEED as VEHICLE_SPEEDS

    from harness.toolchain.road_fmu import SPEED_KIND, SPEED_RANGE_M_S, c_header

    assert (VEHICLE_SPEEDS.low, VEHICLE_SPEEDS.high) == SPEED_RANGE_M_S
    assert VEHICLE_SPEEDS.kind == SPEED_KIND
    assert "#define MIN_SPEED 0.1\n#define MAX_SPEED 100.0\n" in c_header()
    speed = next(
        v for v in read_model_description(str(road_fmu)).modelVariables if v.name == "speed"
    )
    assert (float(speed.min), float(speed.max)) == SPEED_RANGE_M_S
    for value in SPEED_RANGE_M_S:
        _, status, log = play(road_fmu, 1, None, speed=value, step=1e-3)
        assert status == 0, log
    for value in (0.09999999999999999, 100.00000000000001, math.inf, math.nan):
        _, status, log = play(road_fmu, 1, None, speed=value, step=1e-3)
        assert status == 3
        words = (
            f"parameter 'speed' = {value!r} m/s is outside 0.1 to 100 m/s, the range the model"
            " admits for speeds"
            if math.isfinite(value)
            else f"parameter 'speed' must be finite, got {value!r}"
        )
        assert log[-1] == f"[error] fmi2ExitInitializationMode: ParameterError: {words}"


@pytest.mark.parametrize("step", [math.inf, math.nan, 0.0, -1e-3])
def test_a_step_size_that_is_no_step_is_fmi2error_as_for_the_vehicles(road_fmu, step):
    """It was fmi2Discard ("retry with a shorter step"); FMI 2.0 requires a step > 0."""
    road = HandDriven(road_fmu)
    assert road.initialise() == 0
    assert road.status("doStep", currentCommunicationPoint=0.0, communicationStepSize=step) == 3
    assert road.log[-1].endswith(f"communication step must be a finite number > 0 s, got {step}")
    assert road.status("doStep", currentCommunicationPoint=0.0, communicationStepSize=1e-3) == 0
    road.free()


def test_its_parameters_are_fixed_after_initialisation(road_fmu):
    road = HandDriven(road_fmu)
    assert road.initialise() == 0
    assert road.set(speed=10.0) == 3
    assert road.get("speed") == [pytest.approx(SPEED)]
    assert road.status("doStep", currentCommunicationPoint=0.0, communicationStepSize=1e-3) == 0
    road.free()


def test_the_default_build_ships_the_generated_iri_2_road(road_fmu):
    expected = generate(RoadSpec(iri=2.0, seed=0))
    rows, status, log = play(road_fmu, 300)
    assert status == 0, log
    assert rows[:, 0] == pytest.approx(expected.left[:301], rel=1e-12, abs=1e-15)
    assert rows[:, 1] == pytest.approx(expected.right[:301], rel=1e-12, abs=1e-15)
    road = HandDriven(road_fmu)
    road.fmu.setupExperiment(startTime=0.0)
    road.fmu.enterInitializationMode()  # getters are refused before it (docs/fmi.md)
    description = road.fmu.getString([road.vr["road"]])[0].decode()
    road.free()
    assert description.startswith("generated by harness: IRI 2 m/km, seed 0, 1000 m")


def test_it_links_no_python_and_fmpy_finds_it_valid(road_fmu, tmp_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(road_fmu)) == []
    with zipfile.ZipFile(road_fmu) as archive:
        archive.extract("binaries/linux64/RoadProfile.so", tmp_path)
    symbols = subprocess.run(
        ["nm", "-D", "--undefined-only", str(tmp_path / "binaries/linux64/RoadProfile.so")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "Py" not in symbols


# ----- python -m harness road-fmu ----------------------------------------------------------------
def test_road_fmu_ships_a_generated_road_with_the_numbers_of_harness_profile(road_fmu, tmp_path):
    out = tmp_path / "rough.fmu"
    done = run_harness(
        "road-fmu", "--iri", "6", "--seed", "3", "--length", "40", "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    done = run_harness(
        "profile", "--iri", "6", "--seed", "3", "--length", "40", "--out", tmp_path / "p.csv",
        timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    written = read_profile(tmp_path / "p.csv")  # harness profile writes 9 significant digits
    rows, status, log = play(out, written.x.size - 1)
    assert status == 0, log
    assert rows[:, 0] == pytest.approx(written.left, rel=1e-8, abs=1e-12)
    assert rows[:, 1] == pytest.approx(written.right, rel=1e-8, abs=1e-12)
    exact = generate(RoadSpec(iri=6.0, seed=3, length_m=40.0))
    assert rows[:, 0] == pytest.approx(exact.left, rel=1e-12, abs=1e-14)  # full precision


def test_road_fmu_ships_a_measured_file(road_fmu, profile, tmp_path):
    erd = write_profile(profile, tmp_path / "measured.erd")
    out = tmp_path / "measured.fmu"
    done = run_harness("road-fmu", "--road", erd, "--road-fmu", road_fmu, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "from measured.erd" in done.stdout
    rows, status, log = play(out, 100)
    assert status == 0, log
    assert rows[:, 1] == pytest.approx(read_profile(erd).right[:101], rel=1e-12, abs=1e-15)
    with zipfile.ZipFile(out) as shipped, zipfile.ZipFile(road_fmu) as base:
        binary = "binaries/linux64/RoadProfile.so"
        assert shipped.read(binary) == base.read(binary)


@pytest.mark.parametrize(
    "arguments, message",
    [
        (["--out", "x.fmu"], "give either --road FILE or --iri"),
        (["--iri", "2", "--road", "r.csv", "--out", "x.fmu"], "give either --road FILE or --iri"),
        (["--iri", "2", "--out", "x.ssp"], "ends in .fmu"),
        (["--iri", "-1", "--out", "x.fmu"], "IRI must be within"),
        (["--iri", "2", "--length", "0", "--out", "x.fmu"], "length must be > 0"),
        (["--road", "nowhere.csv", "--out", "x.fmu"], "nowhere.csv: no such file"),
        (["--iri", "2", "--road-fmu", "README.md", "--out", "x.fmu"], "not a zip archive"),
        (["--iri", "2", "--seed", "-3", "--out", "x.fmu"], "seed"),
    ],
)
def test_road_fmu_refuses_bad_arguments_in_one_line(tmp_path, arguments, message):
    arguments = [str(tmp_path / a) if a.endswith((".fmu", ".ssp")) else a for a in arguments]
    arguments = [str(ROOT / a) if a == "README.md" else a for a in arguments]
    done = run_harness("road-fmu", *arguments, timeout=120)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not list(tmp_path.glob("*.fmu"))
