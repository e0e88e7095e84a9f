"""A failed run and a full disk, as the user reads them: one line each, in words, and nothing
stored is lost."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from conftest import ROOT
from helpers import build_test_fmu, children, run_harness, sweep_command

from harness.runs.sweep import ResultStore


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


@contextlib.contextmanager
def _tmpfs(folder: Path, options: str):
    folder.mkdir()
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True
    )
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 32 KiB tmpfs: room for a few run files, not for a sweep's twelve."""
    with _tmpfs(tmp_path / "small", "size=32k") as folder:
        yield folder


def test_a_full_disk_under_a_single_file_command_leaves_no_folder(small_disk, road_fmu):
    done = run_harness(
        "ssp", "--iri", "2", "--length", "30", "--road-fmu", road_fmu,
        "--out", small_disk / "new" / "deeper" / "x.ssp",
    )  # fmt: skip
    assert done.returncode == 1, done.stderr
    assert done.stderr.startswith(f"error: no space left on the disk of {small_disk}/new/deeper")
    assert not list(small_disk.iterdir())


def test_a_read_only_disk_is_named_as_such_before_anything_runs(tmp_path):
    with _tmpfs(tmp_path / "ro", "ro,size=16k") as folder:
        done = run_harness("sweep", "--out", folder / "s", "--length", "20")
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"error: --out {folder}/s: cannot create it in {folder} (a read-only file system)"
    )


@pytest.mark.slow
def test_a_worker_killed_from_outside_is_a_failed_run_not_an_internal_error(truck_fmu, tmp_path):
    out = tmp_path / "s"
    command = sweep_command(truck_fmu, out, "--iris", "1,2,3,4", length_m=1000.0, workers=2)
    process = subprocess.Popen(command, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list((out / "runs").glob("*.json")):
        time.sleep(0.05)
    os.kill(children(process.pid)[-1], signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 1, stderr
    assert stderr.strip().splitlines()[-1].startswith("run failed: a worker process died")
    assert "internal error" not in stderr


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
