"""The run store never holds a wrong run: damaged files, checksums, keys that cover the code,
labels, file modes, concurrent sweeps."""

from __future__ import annotations

import json
import shutil
import stat
import subprocess

import pandas as pd
import pytest
from conftest import ROOT
from helpers import sweep_command

from harness.runs.code_version import result_modules
from harness.runs.run import RunSpec
from harness.runs.sweep import ResultStore, execute

SHORT = dict(length_m=60.0, relation="calibrated")


def specs(crossfalls=(0, 1, 2)):
    return [RunSpec(speed_kmh=80, iri=2.0, crossfall_pct=c, **SHORT) for c in crossfalls]


@pytest.fixture
def stored(truck_fmu, tmp_path):
    """A store with three finished runs, and the warnings it gives."""
    warnings: list[str] = []
    store = ResultStore(tmp_path, warn=warnings.append)
    keys, failures = execute(truck_fmu, specs(), store, workers=1, progress=False)
    assert not failures
    return store, keys, warnings


def _damage(path, how: str) -> None:
    envelope = json.loads(path.read_text())
    if how == "truncated":
        path.write_text(path.read_text()[: len(path.read_text()) // 2])
    elif how == "empty":
        path.write_text("")
    elif how == "binary":
        path.write_bytes(b"\x00\xff\xfe\x89PNG" * 20)
    elif how == "not an object":
        path.write_text("[1, 2, 3]")
    elif how == "empty object":
        path.write_text("{}")
    elif how == "row without its criteria":
        del envelope["row"]["dlc_fl"]
        path.write_text(json.dumps(envelope))
    elif how == "hand-edited value":
        envelope["row"]["mean_fl"] += 1e-4  # what an interrupted run once stored
        path.write_text(json.dumps(envelope))
    elif how == "another run's file":
        other = sorted(p for p in path.parent.glob("*.json") if p != path)[0]
        path.write_text(other.read_text())


@pytest.mark.parametrize(
    "how",
    [
        "truncated",
        "empty",
        "binary",
        "not an object",
        "empty object",
        "row without its criteria",
        "hand-edited value",
        "another run's file",
    ],
)
def test_a_damaged_run_file_is_named_moved_aside_and_recomputed(truck_fmu, stored, how):
    store, keys, warnings = stored
    before = store.load(keys)
    victim = store.runs / f"{keys[1]}.json"
    _damage(victim, how)
    keys_again, failures = execute(truck_fmu, specs(), store, workers=1, progress=False)
    assert keys_again == keys and not failures
    assert len(warnings) == 1 and str(victim) in warnings[0], warnings
    assert list((store.runs / "damaged").iterdir())[0].name.startswith(victim.name)
    after = store.load(keys)
    assert len(after) == 3
    pd.testing.assert_frame_equal(
        before.drop(columns="wall_s"), after.drop(columns="wall_s"), check_exact=True
    )


def test_run_files_carry_a_checksum_of_their_row(stored):
    store, keys, _ = stored
    envelope = json.loads((store.runs / f"{keys[0]}.json").read_text())
    assert set(envelope) == {"format", "key", "row", "sha256"}
    assert envelope["row"]["key"] == keys[0] and len(envelope["sha256"]) == 64


def test_run_files_and_results_are_readable_by_everyone(stored):
    store, keys, _ = stored
    for path in [store.runs / f"{keys[0]}.json", store.directory / "results.csv"]:
        assert stat.S_IMODE(path.stat().st_mode) & 0o044 == 0o044, path


def test_the_key_covers_labels_and_the_code_that_makes_the_numbers():
    plain = RunSpec(speed_kmh=80, iri=2, crossfall_pct=1)
    labelled = RunSpec(speed_kmh=80, iri=2, crossfall_pct=1, study="cog_height", variant="x")
    assert plain.key("fmu") != labelled.key("fmu")
    assert plain.key("fmu") == RunSpec(speed_kmh=80.0, iri=2.0, crossfall_pct=1.0).key("fmu")
    names = {path.relative_to(ROOT / "harness").as_posix() for path in result_modules()}
    assert {"runs/criteria.py", "road/generator.py", "road/iri.py", "study/design.py"} <= names
    assert {"runs/run.py", "vehicles/fmu_runner.py", "vehicles/contract.py"} <= names
    assert {"vehicles/layout.py", "road/spectrum.py"} <= names
    no_effect = {"cli.py", "study/figures.py", "study/tables.py", "runs/sweep.py"}
    assert not names & no_effect  # no effect on numbers


@pytest.mark.slow
def test_a_change_to_criteria_is_not_answered_from_old_runs(truck_fmu, tmp_path):
    """A copy of the harness whose DLC is doubled, run into the same folder: recomputed."""
    copy = tmp_path / "code"
    for package in ("harness", "fmu_src"):  # the harness reads the models' limits from fmu_src
        shutil.copytree(
            ROOT / package, copy / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    out = tmp_path / "sweep"
    command = sweep_command(truck_fmu, out)
    first = subprocess.run(command, cwd=copy, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    criteria = copy / "harness" / "runs" / "criteria.py"
    source = criteria.read_text()
    doubled = source.replace(
        "float(np.std(force)) / mean  # Eq. 2", "2 * float(np.std(force)) / mean"
    )
    assert doubled != source
    criteria.write_text(doubled)
    second = subprocess.run(command, cwd=copy, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    runs = sorted(json.loads(p.read_text())["row"]["dlc_fl"] for p in (out / "runs").glob("*.json"))
    assert len(runs) == 2  # the changed code got a key of its own instead of the old run
    assert runs[1] == pytest.approx(2 * runs[0])
    assert pd.read_csv(out / "results.csv").dlc_fl.iloc[0] == pytest.approx(runs[1])


@pytest.mark.slow
def test_concurrent_sweeps_into_one_folder_each_write_their_own_results(truck_fmu, tmp_path):
    out = tmp_path / "shared"

    def sweep(crossfalls: str):
        return subprocess.Popen(
            sweep_command(truck_fmu, out, "--crossfalls", crossfalls),
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    a, b = sweep("0,1,2,3"), sweep("2,3,4,5")
    assert a.wait(timeout=300) == 0 and b.wait(timeout=300) == 0, (a.stderr.read(), b.stderr.read())
    table = pd.read_csv(out / "results.csv")
    # The last sweep to finish wrote it, whole: exactly one grid, never a mix of the two.
    assert sorted(table.crossfall_pct) in ([0, 1, 2, 3], [2, 3, 4, 5])
    assert len(list((out / "runs").glob("*.json"))) == 6
    assert not list(out.glob("*.tmp")) and not list((out / "runs").glob("*.tmp"))
