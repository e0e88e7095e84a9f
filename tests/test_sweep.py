"""Sweeps: keys, resumability (also after a kill), process pool and a real Dask cluster."""

from __future__ import annotations

import json
import signal
import subprocess
import time

import pandas as pd
import pytest
from conftest import ROOT
from helpers import run_harness, sweep_command

from harness.runs.run import RESULT_COLUMNS, RunSpec
from harness.runs.sweep import ResultStore, execute

SHORT = dict(length_m=60.0, relation="calibrated")


def specs(n=3):
    return [RunSpec(speed_kmh=80, iri=2.0, crossfall_pct=c, **SHORT) for c in range(n)]


def test_key_changes_with_fmu_parameters_and_road():
    a = RunSpec(speed_kmh=80, iri=2, crossfall_pct=1)
    assert a.key("x") == RunSpec(speed_kmh=80, iri=2, crossfall_pct=1).key("x")
    assert (
        len(
            {
                a.key("x"),
                a.key("y"),
                RunSpec(speed_kmh=80, iri=2, crossfall_pct=1, seed=1).key("x"),
                RunSpec(speed_kmh=80, iri=2, crossfall_pct=1, overrides=(("h_s", 2.5),)).key("x"),
                RunSpec(speed_kmh=80, iri=2, crossfall_pct=1, relation="calibrated").key("x"),
            }
        )
        == 5
    )


def test_bad_specs_are_refused():
    with pytest.raises(ValueError, match="speed must be > 0"):
        RunSpec(speed_kmh=0, iri=2, crossfall_pct=0)
    with pytest.raises(ValueError, match="at most 250 km/h, got 800"):  # a digit too many
        RunSpec(speed_kmh=800, iri=2, crossfall_pct=0)
    with pytest.raises(ValueError, match="IRI must be within 0.001..100 m/km"):
        RunSpec(speed_kmh=80, iri=-1, crossfall_pct=0)


def test_sweep_writes_the_schema_and_a_rerun_does_nothing(truck_fmu, tmp_path):
    store = ResultStore(tmp_path)
    keys, failures = execute(truck_fmu, specs(), store, workers=2, progress=False)
    assert not failures
    table = pd.read_csv(tmp_path / "results.csv")
    assert list(table.columns[: len(RESULT_COLUMNS)]) == RESULT_COLUMNS
    assert len(table) == 3 and (table.fmu_sha256.str.len() == 64).all()
    assert table.pd_A1_mean.is_monotonic_increasing  # more crossfall, more left/right difference
    stamps = {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.json")}
    start = time.perf_counter()
    execute(truck_fmu, specs(), store, workers=2, progress=False)
    assert time.perf_counter() - start < 5
    assert {p.name: p.stat().st_mtime_ns for p in store.runs.glob("*.json")} == stamps


def test_failed_run_is_reported_and_not_stored(truck_fmu, tmp_path):
    bad = RunSpec(speed_kmh=80, iri=2, crossfall_pct=0, overrides=(("h_s", 9.0),), **SHORT)
    store = ResultStore(tmp_path)
    _, failures = execute(truck_fmu, [bad, *specs(1)], store, workers=1, progress=False)
    assert len(failures) == 1 and "roll-unstable" in failures[0].message
    assert len(list(store.runs.glob("*.json"))) == 1


@pytest.mark.slow
def test_killed_sweep_loses_nothing_it_finished(truck_fmu, tmp_path):
    out = tmp_path / "sweep"
    command = sweep_command(
        truck_fmu, out, "--iris", "1,2,3,4", "--crossfalls", "0,2,4", length_m=200.0
    )
    process = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    runs = out / "runs"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(runs.glob("*.json"))) < 2:
        time.sleep(0.1)
    process.send_signal(signal.SIGKILL)
    process.wait()
    finished = {p.name: json.loads(p.read_text()) for p in runs.glob("*.json")}
    assert 2 <= len(finished) < 12
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    after = {p.name: json.loads(p.read_text()) for p in runs.glob("*.json")}
    assert len(after) == 12
    for name, row in finished.items():
        assert after[name] == row  # finished runs were kept, not redone


@pytest.mark.slow
def test_dask_cluster_gives_the_same_results(truck_fmu, tmp_path):
    from dask import distributed  # a dev dependency: this path must be tested

    local = ResultStore(tmp_path / "local")
    execute(truck_fmu, specs(2), local, workers=1, progress=False)
    with distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        remote = ResultStore(tmp_path / "dask")
        _, failures = execute(
            truck_fmu, specs(2), remote, scheduler=cluster.scheduler_address, progress=False
        )
    assert not failures
    a, b = local.load(), remote.load()
    pd.testing.assert_series_equal(a.A4_L_p95, b.A4_L_p95)
    assert (a.key == b.key).all()


GEOMETRY_FAULTS = {
    # the geometry's 10 % with the run's 10 %: 20 %, beyond the models' 15 %
    "tilted too far": ("-100,0.1,0\n1000,0.1,0\n", ("--crossfalls", "10"), True),
    # the road needs x = -50 to 18.5 m (14 m, the truck's 3.5 m and 1 m); the geometry ends at 10
    "too short": ("-100,0,0\n10,0,0\n", (), True),
    # a set-up the FMU refuses (its mass): no word of the geometry, nothing left either
    "set-up refused": ("-100,0,0\n1000,0,0\n", ("--set", "m_s=1e308"), False),
}


@pytest.mark.parametrize("fault", list(GEOMETRY_FAULTS))
@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_a_refused_set_up_with_a_geometry_leaves_nothing_and_names_the_users_file(
    truck_fmu, vehicle_fmus, tmp_path, command, fault
):
    """Issue 25, item 15: `sweep`/`compare --geometry G --out NEW` with a refused set-up left
    NEW/geometry-*.csv behind, and the error named that copy, not G."""
    rows, options, named = GEOMETRY_FAULTS[fault]
    geometry = tmp_path / "my road geometry.csv"
    geometry.write_text("x,crossfall,curvature\n" + rows)
    new = tmp_path / "new" / "out"
    fmus = ["--fmu", truck_fmu] + (
        ["--fmu", vehicle_fmus["QuarterCar"]] if command == "compare" else []
    )
    argv = [command, *fmus, "--geometry", geometry, "--out", new, "--length", "14", "--no-progress"]
    if command == "compare":
        argv += [
            "--speeds",
            "80",
            "--iris",
            "2",
            *(() if options[:1] == ("--crossfalls",) else ("--crossfalls", "0")),
        ]
    done = run_harness(*(str(a) for a in (*argv, *options)), timeout=300)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert not (tmp_path / "new").exists(), list((tmp_path / "new").rglob("*"))
    assert "geometry-" not in lines[0], lines[0]
    if named:
        assert str(geometry) in lines[0], lines[0]
