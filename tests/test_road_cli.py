"""`python -m harness profile` and `road-report` as a user runs them."""

from __future__ import annotations

import pandas as pd
import pytest
from helpers import run_harness as harness


def test_profile_command_writes_the_documented_csv(tmp_path):
    out, plot = tmp_path / "road.csv", tmp_path / "road.png"
    done = harness(
        "profile",
        "--iri",
        "2",
        "--length",
        "1000",
        "--seed",
        "3",
        "--out",
        str(out),
        "--plot",
        str(plot),
    )
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out)  # plain CSV: no comment line to skip
    assert list(table.columns) == ["x", "left", "right"]
    assert table.x.iloc[0] == pytest.approx(-50.0) and table.x.iloc[-1] == pytest.approx(1000.0)
    assert plot.stat().st_size > 10_000
    assert "measured left/right" in done.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--iri", "0"],
        ["--iri", "-1"],
        ["--iri", "2", "--length", "0"],
        ["--iri", "2", "--length", "-10"],
        ["--iri", "2", "--spacing", "0.03"],
        ["--iri", "2", "--spacing", "0.2"],
        ["--iri", "nan"],
        ["--iri", "two"],
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(tmp_path, args):
    done = harness("profile", *args, "--out", str(tmp_path / "r.csv"))
    assert done.returncode == 2
    assert done.stderr.strip().startswith("error:") and len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.csv").exists()


def test_unwritable_output_gives_one_line_and_exit_2(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    done = harness("profile", "--iri", "2", "--out", str(blocker / "r.csv"))
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_road_report_reproduces_table_2_1(tmp_path):
    done = harness("road-report", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    source = pd.read_csv(tmp_path / "table_2_1_source.csv")
    assert list(source.design_iri) == [0.5, 1, 2, 3, 4, 5, 6, 8, 10]
    # Every design IRI gets the same relative error (the profile scales), and it is low.
    assert source.left_diff_pct.nunique() == 1 and source.left_diff_pct.iloc[0] < 0
    calibrated = pd.read_csv(tmp_path / "table_2_1_calibrated.csv")
    assert calibrated.left_diff_pct.abs().max() <= 2.0
    assert calibrated.right_diff_pct.abs().max() <= 2.0
    for name in ("road_profile.png", "road_spectra.png", "table_2_1_source.md"):
        assert (tmp_path / name).stat().st_size > 400


@pytest.mark.parametrize("length", ["10", "11"])
def test_a_section_too_short_to_measure_is_refused_before_anything_is_written(tmp_path, length):
    """Issue 25, item 14: --length 10 was an internal error after the CSV and JSON were written."""
    out, plot = tmp_path / "r.csv", tmp_path / "r.png"
    done = harness(
        "profile", "--iri", "2", "--length", length, "--out", str(out), "--plot", str(plot)
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --length") and "11 m" in lines[0], lines
    assert list(tmp_path.iterdir()) == []
