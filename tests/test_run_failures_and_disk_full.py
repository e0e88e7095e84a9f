"""A failed run and a full disk, as the user reads them: one line each, in words, and nothing
stored is lost."""

from __future__ import annotations

import subprocess

import pytest
from conftest import ROOT
from helpers import build_test_fmu, run_harness, sweep_command

from harness.sweep import ResultStore


def test_a_failed_run_is_named_by_its_operating_point_not_a_raw_runspec(tmp_path):
    nan_truck = build_test_fmu("NaNTruck", tmp_path, ("StaticTruck.py",))
    done = run_harness(
        "sweep", "--fmu", nan_truck, "--out", tmp_path / "s", "--length", "60",
        "--crossfalls", "0,2", "--set", "eccentricity=0.01", "--workers", "1", "--no-progress",
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert "RunSpec(" not in done.stderr
    failed = [line for line in done.stderr.splitlines() if line.startswith("run failed: ")]
    assert failed[0].startswith(
        "run failed: 80 km/h, IRI 2 m/km, crossfall 0 %, seed 0, eccentricity = 0.01: FmuRunError:"
    ), failed
    assert "non-finite Fz_fl" in failed[0]


@pytest.fixture
def small_disk(tmp_path):
    """A 32 KiB tmpfs: room for a few run files, not for a sweep's twelve."""
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=32k", "tmpfs", str(folder)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {mounted.stderr.decode().strip()}")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], check=True)


@pytest.mark.slow
def test_a_full_disk_is_one_line_naming_the_folder_and_the_stored_runs_stay(
    truck_fmu, small_disk, tmp_path
):
    out = small_disk / "sweep"
    command = sweep_command(truck_fmu, out, "--iris", "1,2,3,4", "--crossfalls", "0,2,4")
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"error: no space left on the disk of {out}")
    assert "stored runs among them, is intact" in lines[0] and "internal error" not in lines[0]
    store = ResultStore(out)
    stored = list((out / "runs").glob("*.json"))
    assert stored and not list((out / "runs").glob(".*.tmp"))  # no half-written file
    assert all(store.get(path.stem) for path in stored)  # each one whole and sound
    # on a disk with room, the same command finishes the sweep from where it stopped
    moved = tmp_path / "sweep"
    subprocess.run(["cp", "-a", str(out), str(moved)], check=True)
    kept = {p.name: p.read_bytes() for p in (moved / "runs").glob("*.json")}
    resumed = subprocess.run(
        sweep_command(truck_fmu, moved, "--iris", "1,2,3,4", "--crossfalls", "0,2,4"),
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert len(list((moved / "runs").glob("*.json"))) == 12
    assert all((moved / "runs" / name).read_bytes() == data for name, data in kept.items())
