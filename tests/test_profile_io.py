"""Profile files: CSV and ERD round trips, real-world ERD variants, malformed files."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

from harness.road.generator import MAX_SAMPLES, RoadProfile, RoadSpec, generate
from harness.road.profile_io import (
    MAX_LINE_BYTES,
    MAX_PROFILE_BYTES,
    MAX_SAMPLE_LINE_BYTES,
    ProfileFileError,
    read_profile,
    write_profile,
)


@pytest.fixture(scope="module")
def profile():
    return generate(RoadSpec(iri=3.0, seed=2, length_m=100.0))


@pytest.mark.parametrize("suffix", [".csv", ".erd"])
def test_round_trip(profile, tmp_path, suffix):
    back = read_profile(write_profile(profile, tmp_path / f"road{suffix}"))
    assert back.x == pytest.approx(profile.x, abs=1e-6)
    assert back.left == pytest.approx(profile.left, rel=1e-8, abs=1e-12)
    assert back.right == pytest.approx(profile.right, rel=1e-8, abs=1e-12)
    assert back.spacing_m == pytest.approx(0.01)


#: A profiler's ERD: three channels in mm, every 25 mm, the right track the third channel.
THREE_CHANNEL_ERD = (
    "ERDFILEV2.00\n      3,     50,     -1,      1,      5,       0.0250,     -1,\n"
    "TITLE   LTPP-like section\nSHORTNAMLeft    Centre  Right\nUNITSNAMmm      mm      mm\n"
    "XUNITS  m\nEND\n"
    + "\n".join(f" {i * 0.1:.3f}, {i * 0.2:.3f}, {i * 0.3:.3f}" for i in range(50))
    + "\n"
)


def test_erd_from_a_profiler_with_three_channels_in_mm(tmp_path):
    path = tmp_path / "ltpp.erd"
    path.write_text(THREE_CHANNEL_ERD)
    back = read_profile(path)
    assert back.spacing_m == pytest.approx(0.025)
    assert back.left[10] == pytest.approx(1.0e-3)  # 1.0 mm
    assert back.right[10] == pytest.approx(3.0e-3)  # the channel named Right, not the second


def _csv(tmp_path, text: str):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


#: (file text, what the refusal must say); tests/test_road_fmu.py holds the FMU's C reader to
#: the same words.
MALFORMED_CSV = [
    (
        "x,left,right\n0,0,0\n0.01,0.001\n0.02,0,0\n",
        "missing value in column 'right' at data row 2 \\(line 3\\)",
    ),
    (
        "x,left,right\n0,0,0\n0.01,nan,0\n0.02,0,0\n",
        "non-finite left nan at data row 2 \\(line 3\\)",
    ),
    ("x,left,right\n0,0,0\n0.01,0,inf\n0.02,0,0\n", "non-finite right inf at data row 2"),
    (
        "x,left,right\n0,0,0\n0.01,0,1e300\n0.02,0,0\n",
        "right height 1e\\+300 m at data row 2 \\(line 3\\) is beyond",
    ),
    ("x,left,right\n0,0,0\n0.01,-25000,0\n0.02,0,0\n", "check the units"),
    ("x,left,right\n0,0,0\n0.01,0,0\n0.05,0,0\n0.06,0,0\n", "non-uniform spacing"),
    ("x,left,right\n0,0,0\n0.01,abc,0\n0.02,0,0\n", "non-numeric value 'abc' in column 'left'"),
    (  # blank lines are skipped but counted: the line is the one an editor shows
        "x,left,right\n\n0,0,0\n  \n0.01, abc ,0\n0.02,0,0\n",
        "non-numeric value 'abc' in column 'left' at data row 2 \\(line 5\\)",
    ),
    ("x,left,right\n0,0,0\n\n\n0.01,0,nan\n", "non-finite right nan at data row 2 \\(line 5\\)"),
    ("x,left\n0,0\n0.01,0\n", "missing right"),
    ("x,left,right\n0,0,0\n", "at least 2 samples"),
    ("x,left,right\n0.02,0,0\n0.01,0,0\n0,0,0\n", "stations must increase"),
    (
        "x,left,right\n0,0,0\n0.01,\0,0\n",
        "byte 24 is a NUL byte: a binary file, not a CSV or ERD text profile",
    ),
]
#: CSV as spreadsheets and other tools write it, which must read as x = 0, 0.01, 0.02 with
#: left = 1, 2, 3 mm and right = -1, -2, -3 mm; tests/test_road_fmu.py plays each in the FMU.
SPREADSHEET_CSV = {
    "quoted": '"x","left","right"\n"0","0.001","-0.001"\n"0.01","0.002","-0.002"\n'
    '"0.02","0.003","-0.003"\n',
    "bom, crlf, blank lines": "\ufeffx,left,right\r\n0,0.001,-0.001\r\n\r\n"
    "0.01,0.002,-0.002\r\n0.02,0.003,-0.003\r\n",
    "other order, extra column, spaces": " Right , X ,note, LEFT \n-0.001, 0,a,0.001\n"
    "-0.002,0.01,b,0.002\n-0.003,0.02,c,0.003\n",
}
MALFORMED_ERD = [
    ("ERDFILEV2.00\n 2, 3, 1, -1, -1, 0.01, 0\nEND\n 0 0\n 0 0\n 0\n", "unequal or truncated"),
    ("ERDFILEV2.00\n 2, 2, 1, -1, -1, 0.01, 0\nEND\n 0 x\n 0 0\n", "non-numeric"),
    ("ERDFILEV2.00\n 2, 2, 1, -1, -1, 0.01, 0\n 0 0\n 0 0\n", "no END"),
    ("PROFILE\n 2, 2\nEND\n", "first line"),
    ("ERDFILEV2.00\n 1, 2, 1, -1, -1, 0.01, 0\nEND\n 0\n 0\n", "needs 2"),
    ("ERDFILEV2.00\n 2, 2, 1, -1, -1, 0, 0\nEND\n 0 0\n 0 0\n", "DX must be > 0"),
    (
        "ERDFILEV2.00\n 2, 2, 1, -1, -1, 0.01, 0\nUNITSNAMfurlong furlong\nEND\n 0 0\n 0 0\n",
        "unknown unit 'furlong'",
    ),
    ("ERDFILEV2.00\n 2, 2, 1, -1, -1, 0.01, 0\nEND\n 0 0\n 0\0 0\n", "byte 50 is a NUL byte"),
]


@pytest.mark.parametrize("text, message", MALFORMED_CSV)
def test_malformed_csv_is_refused_with_the_reason(tmp_path, text, message):
    with pytest.raises(ProfileFileError, match=message):
        read_profile(_csv(tmp_path, text))


@pytest.mark.parametrize("text", SPREADSHEET_CSV.values(), ids=SPREADSHEET_CSV)
def test_csv_as_spreadsheets_write_it_is_read(tmp_path, text):
    profile = read_profile(_csv(tmp_path, text))
    assert profile.x == pytest.approx([0, 0.01, 0.02])
    assert profile.left == pytest.approx([1e-3, 2e-3, 3e-3])
    assert profile.right == pytest.approx([-1e-3, -2e-3, -3e-3])


@pytest.mark.parametrize("text, message", MALFORMED_ERD)
def test_malformed_erd_is_refused_with_the_reason(tmp_path, text, message):
    path = tmp_path / "bad.erd"
    path.write_text(text)
    with pytest.raises(ProfileFileError, match=message):
        read_profile(path)


def test_csv_is_plain_and_its_metadata_sit_beside_it(profile, tmp_path):
    """pandas and spreadsheets read the CSV as it is; the metadata are in road.json."""
    import pandas as pd

    path = write_profile(profile, tmp_path / "road.csv")
    assert path.read_text().splitlines()[0] == "x,left,right"
    table = pd.read_csv(path)
    assert list(table.columns) == ["x", "left", "right"] and len(table) == profile.x.size
    assert table.left.to_numpy() == pytest.approx(profile.left, rel=1e-8, abs=1e-12)
    metadata = json.loads((tmp_path / "road.json").read_text())
    assert metadata["seed"] == 2 and metadata["iri_design"] == 3.0
    assert read_profile(path).metadata["g_n0"] == pytest.approx(profile.metadata["g_n0"])


def test_the_older_csv_with_a_json_first_line_is_still_read(profile, tmp_path):
    old = tmp_path / "old.csv"
    body = "\n".join(
        f"{x:.9g},{a:.9g},{b:.9g}" for x, a, b in zip(profile.x, profile.left, profile.right)
    )
    old.write_text("# " + json.dumps(profile.metadata) + "\nx,left,right\n" + body + "\n")
    back = read_profile(old)
    assert back.left == pytest.approx(profile.left, rel=1e-8, abs=1e-12)
    assert back.metadata["seed"] == 2


def test_a_damaged_sidecar_is_named(profile, tmp_path):
    path = write_profile(profile, tmp_path / "road.csv")
    (tmp_path / "road.json").write_text("{not json")
    with pytest.raises(ProfileFileError, match="road.json \\(the metadata of road.csv\\)"):
        read_profile(path)


def test_missing_file(tmp_path):
    with pytest.raises(ProfileFileError, match="no such file"):
        read_profile(tmp_path / "nope.csv")


def test_measured_profile_drives_the_truck(tmp_path, truck_runner, profile):
    """A profile read back from ERD is what the harness feeds the FMU."""
    back = read_profile(write_profile(profile, tmp_path / "road.erd"))
    step = back.spacing_m / (80 / 3.6)
    out = truck_runner.run(back.left, back.right, step).outputs
    assert np.std(out["Fz_fl"]) > 100


def test_drive_command_runs_a_measured_profile(tmp_path, truck_fmu):
    """`harness drive` on an ERD file: criteria written, the low (left) side loaded more."""
    import pandas as pd
    from helpers import run_harness

    road = tmp_path / "measured.erd"
    write_profile(generate(RoadSpec(iri=2.0, seed=4, length_m=200.0)), road)
    out = tmp_path / "row.csv"
    done = run_harness(
        "drive",
        "--road",
        str(road),
        "--fmu",
        str(truck_fmu),
        "--crossfall",
        "3",
        "--out",
        str(out),
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    row = pd.read_csv(out).iloc[0]
    assert row.section_start_m == 0.0 and row.section_end_m == pytest.approx(196.49, abs=0.02)
    assert row.mean_fl > row.mean_fr and row.pd_A4_p95 > 40
    bad = run_harness("drive", "--road", str(tmp_path / "none.erd"), timeout=120)
    assert bad.returncode == 2 and "no such file" in bad.stderr


# ----- files too big, and entries that are no file -----------------------------------------------
def _sparse(path: Path, size: int) -> Path:
    """A file of `size` NUL bytes that takes no disk space."""
    with path.open("wb") as handle:
        handle.truncate(size)
    return path


def _folder(path: Path) -> Path:
    path.mkdir()
    return path


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


_NO_FILE = "not a regular file; a profile is a CSV or ERD file"
_TOO_BIG = (
    f"bytes is more than a profile file may have, {MAX_PROFILE_BYTES} bytes (10 million"
    " samples, the longest road the harness makes, at up to 64 bytes a line); split the road"
)
#: Entries that are no profile, made in a folder, and the words after "PATH: " that refuse them
#: before a byte is read; tests/test_road_fmu.py holds the FMU's C reader to the same words.
NOT_A_PROFILE = {
    "folder": (lambda d: _folder(d / "road.csv"), "is a folder, not a profile file"),
    "FIFO": (lambda d: _fifo(d / "road.csv"), f"is a FIFO, {_NO_FILE}"),
    "device": (lambda d: Path("/dev/zero"), f"is a character device, {_NO_FILE}"),
    "1 GiB of NUL": (lambda d: _sparse(d / "road.csv", 1 << 30), f"1073741824 {_TOO_BIG}"),
    "a byte too many": (
        lambda d: _sparse(d / "road.erd", MAX_PROFILE_BYTES + 1),
        f"{MAX_PROFILE_BYTES + 1} {_TOO_BIG}",
    ),
}


def in_a_fresh_process(prepare: str, *args: str, timeout: float = 60) -> dict:
    """Run `attempt = prepare(*args)` in a new interpreter, then attempt(): its result, how far
    the process's peak RSS rose above its RSS before the call [MB] (Linux: /proc resets the
    peak) and the seconds it took. A call that hangs fails the test at its timeout."""
    script = textwrap.dedent(prepare) + textwrap.dedent("""
        import json, re, sys, time
        def rss_mb(kind):  # VmRSS now, VmHWM its peak since the reset below
            status = open("/proc/self/status").read()
            return int(re.search(kind + r":\\s+(\\d+) kB", status)[1]) / 1024
        attempt = prepare(*sys.argv[1:])
        with open("/proc/self/clear_refs", "w") as peak:
            peak.write("5")  # the peak so far (imports) is forgotten
        before = rss_mb("VmRSS")
        started = time.monotonic()
        result = attempt()
        seconds = time.monotonic() - started
        grown = rss_mb("VmHWM") - before
        print(json.dumps({"result": result, "rss_mb": grown, "seconds": seconds}))
    """)
    done = subprocess.run(
        [sys.executable, "-c", script, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
        env={**os.environ, "PYTHONPATH": f"{ROOT}:{ROOT / 'tests'}:{ROOT / 'fmu_src'}"},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


READ_IN_PYTHON = """
    from harness.road.profile_io import ProfileFileError, read_profile
    def prepare(path):
        def attempt():
            try:
                return str(read_profile(path).x.size)
            except ProfileFileError as error:
                return str(error)
        return attempt
"""


@pytest.mark.parametrize("make, words", NOT_A_PROFILE.values(), ids=NOT_A_PROFILE)
def test_what_is_no_profile_file_is_refused_before_it_is_read(tmp_path, make, words):
    """1 GiB of NUL bytes took `drive --road` 3.35 GB and 24 s to refuse; a folder was "no such
    file". The refusal comes from the file system entry: no memory, no time, a FIFO not opened."""
    path = make(tmp_path)
    refused = in_a_fresh_process(READ_IN_PYTHON, str(path))
    assert refused["result"] == f"{path}: {words}"
    assert refused["rss_mb"] < 20 and refused["seconds"] < 2, refused


def test_the_size_limit_is_the_longest_road_in_the_widest_line_the_harness_writes(tmp_path):
    """10 million samples (the generator's limit), each line at most 64 bytes: the widest lines
    profile_io writes, CSV and ERD, with signs and three-digit exponents, fit."""
    assert MAX_PROFILE_BYTES == MAX_SAMPLES * MAX_SAMPLE_LINE_BYTES
    x = np.array([-49.99, 99_999.99])
    widest = RoadProfile(x=x, left=np.full(2, -1.23456789e-100), right=np.full(2, -9876.54321))
    for suffix in (".csv", ".erd"):
        lines = write_profile(widest, tmp_path / f"road{suffix}").read_bytes().splitlines(True)
        data = lines[1:] if suffix == ".csv" else lines[lines.index(b"END\n") + 1 :]
        assert max(len(line) for line in data) <= MAX_SAMPLE_LINE_BYTES


@pytest.mark.parametrize("suffix", [".csv", ".erd"])
def test_reading_a_long_profile_costs_its_samples_not_the_text(tmp_path, suffix):
    """Half a million samples (24 bytes each as numbers): the whole text as Python strings took
    ten times the file's size, 200 MB for an 18 MB file."""
    road = generate(RoadSpec(iri=2.0, seed=1, length_m=5000.0))
    path = write_profile(road, tmp_path / f"long{suffix}")
    read = in_a_fresh_process(READ_IN_PYTHON, str(path))
    assert read["result"] == str(road.x.size)
    assert read["rss_mb"] < 6 * 24 * road.x.size / 2**20, read


def test_drive_says_a_folder_is_a_folder(tmp_path):
    from helpers import run_harness

    done = run_harness("drive", "--road", str(_folder(tmp_path / "road.csv")), timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {tmp_path / 'road.csv'}: is a folder, not a profile file"


# ----- files that are no text --------------------------------------------------------------------
def _unbroken(path: Path, size: int) -> Path:
    """A file of `size` letters and no newline, written a MiB at a time."""
    with path.open("wb") as handle:
        for start in range(0, size, 1 << 20):
            handle.write(b"a" * min(1 << 20, size - start))
    return path


#: Good data, 300 kB (past the first block and a parser's read-ahead), then a line with a NUL.
_GOOD_ROWS = {
    ".csv": "x,left,right\n" + "".join(f"{i / 100:.2f},0,0\n" for i in range(30_000)),
    ".erd": "ERDFILEV2.00\n 2, 30002, 1, -1, -1, 0.01, 0\nEND\n" + " 0.000 0.000\n" * 30_000,
}
_NUL_ROW = {".csv": b"300.00,0\0,0\n", ".erd": b" 0.000 0\0.000\n"}


def _nul_in_data(path: Path) -> Path:
    path.write_bytes(_GOOD_ROWS[path.suffix].encode() + _NUL_ROW[path.suffix] * 2)
    return path


_BINARY = "is a NUL byte: a binary file, not a CSV or ERD text profile"
_TOO_LONG = (
    f"is longer than {MAX_LINE_BYTES} bytes, the longest line a profile may have;"
    " not a CSV or ERD text profile"
)
#: Files under the size limit that are no text, made in a folder, and the words after "PATH: "
#: that refuse them where the fault is met; tests/test_road_fmu.py holds the C reader to them.
NOT_TEXT = {}
for _suffix in (".csv", ".erd"):
    NOT_TEXT |= {
        f"600 MB of NUL {_suffix}": (
            lambda d, s=_suffix: _sparse(d / f"road{s}", 600_000_000),
            f"byte 0 {_BINARY}",
        ),
        f"600 MB without a newline {_suffix}": (
            lambda d, s=_suffix: _unbroken(d / f"road{s}", 600_000_000),
            f"line 1 {_TOO_LONG}",
        ),
        f"a NUL in a later data line {_suffix}": (
            lambda d, s=_suffix: _nul_in_data(d / f"road{s}"),
            f"byte {len(_GOOD_ROWS[_suffix]) + _NUL_ROW[_suffix].index(0)} {_BINARY}",
        ),
    }


@pytest.mark.parametrize("make, words", NOT_TEXT.values(), ids=NOT_TEXT)
def test_what_is_no_text_is_refused_where_the_fault_is_met(tmp_path, make, words):
    """600 MB of NUL bytes took `drive --road` 8 s and 2 GB to be called a CSV without columns
    x,left,right: pandas held the file as one line. The first NUL byte or a line beyond the
    limit is refused where it is read, before anything else is."""
    path = make(tmp_path)
    refused = in_a_fresh_process(READ_IN_PYTHON, str(path))
    assert refused["result"] == f"{path}: {words}"
    assert refused["rss_mb"] < 20 and refused["seconds"] < 2, refused


_TITLE = "ERDFILEV2.00\n 2, 2, 1, -1, -1, 0.01, 0\nTITLE   {}\nEND\n 0 0\n 0 0\n"
#: (suffix, text, None if it reads, else the words after "PATH: "): a line as long as the limit
#: reads, a byte more is refused, naming the line; tests/test_road_fmu.py plays them in the FMU.
LINE_LIMIT = {
    "a CSV first line of the limit": (
        ".csv",
        "#" + "a" * (MAX_LINE_BYTES - 1) + "\nx,left,right\n0,0,0\n0.01,0,0\n",
        None,
    ),
    "a byte more": (
        ".csv",
        "#" + "a" * MAX_LINE_BYTES + "\nx,left,right\n0,0,0\n0.01,0,0\n",
        f"line 1 {_TOO_LONG}",
    ),
    "an ERD title of the limit": (".erd", _TITLE.format("t" * (MAX_LINE_BYTES - 8)), None),
    "a byte more on line 3": (
        ".erd",
        _TITLE.format("t" * (MAX_LINE_BYTES - 7)),
        f"line 3 {_TOO_LONG}",
    ),
}


@pytest.mark.parametrize("suffix, text, words", LINE_LIMIT.values(), ids=LINE_LIMIT)
def test_a_line_may_be_as_long_as_the_limit_and_no_longer(tmp_path, suffix, text, words):
    path = tmp_path / f"road{suffix}"
    path.write_text(text)
    if words is None:
        assert read_profile(path).x.size == 2
    else:
        with pytest.raises(ProfileFileError) as refused:
            read_profile(path)
        assert str(refused.value) == f"{path}: {words}"


def test_the_line_limit_leaves_room_above_the_longest_line_the_harness_writes(tmp_path):
    """The longest lines the harness writes are metadata (an ERD's COMMENT and TITLE): even for
    a road read from the deepest path Linux allows, with a long title, a hundredth of the limit."""
    road = generate(RoadSpec(iri=2.0, seed=1, length_m=1.0))
    road.metadata |= {"source": "/" + "folder/" * 585, "title": "t" * 1000}
    for suffix in (".csv", ".erd"):
        lines = write_profile(road, tmp_path / f"road{suffix}").read_bytes().splitlines()
        assert max(len(line) for line in lines) < MAX_LINE_BYTES / 100
