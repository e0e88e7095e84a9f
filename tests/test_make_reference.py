"""`make-reference`: each case is stored with its manifest entry at once, so a killed run keeps
what it finished, a second process merges instead of overwriting, and the same command resumes."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from conftest import ROOT
from helpers import harness_command
from helpers import run_harness as harness

from harness.reference import traces
from harness.reference.cases import CASES
from harness.reference.make_reference import planned_entry, up_to_date
from harness.reference.traces import (
    TRACES,
    TraceError,
    case_files,
    load_case,
    load_manifest,
    store_case,
)
from harness.runs.worker_pool import WORKER_GRACE_S
from harness.vehicles.fmu_runner import FmuRunner

GENERATOR = {"tool": "test", "version": "0", "solver": "none"}


def fake_case(name: str, offset_n: float = 0.0) -> tuple[dict, dict[str, bytes]]:
    """A small case: the keys validation reads, and forces offset_n above 30 kN."""
    time_s = np.arange(5) * 0.01
    entry = {
        "name": name,
        "parameters": {"speed": 22.2},
        "lead_in_m": 0.0,
        "section_m": 1.0,
        "tables": [],
        "published": "",
        "generator": GENERATOR,
    }
    outputs = {"Fz_fl": 30000.0 + offset_n + time_s}
    files = case_files(name, time_s, 0 * time_s, 0 * time_s, time_s, outputs, 0.01)
    return entry, files


def test_cases_stored_one_by_one_all_load_in_case_order(tmp_path):
    for name in ("b", "a"):
        store_case(tmp_path, *fake_case(name), order=["a", "b"])
    assert [c["name"] for c in load_manifest(tmp_path)["cases"]] == ["a", "b"]
    assert load_case("b", tmp_path).reference.Fz_fl.iloc[0] == 30000.0


def test_a_kill_while_storing_a_case_leaves_the_others_sound_and_that_one_refused(
    tmp_path, monkeypatch
):
    for name in ("a", "b"):
        store_case(tmp_path, *fake_case(name), order=[])
    real_write = traces.write_atomically

    def killed_after_the_first_file(path, data):
        if path.name == "a_ref.csv":
            raise KeyboardInterrupt
        return real_write(path, data)

    monkeypatch.setattr(traces, "write_atomically", killed_after_the_first_file)
    entry, files = fake_case("a", offset_n=5.0)
    files["a_in.csv"] = files["a_in.csv"].replace(b"0.0", b"0.5")  # the file that gets replaced
    with pytest.raises(KeyboardInterrupt):
        store_case(tmp_path, entry, files, order=[])
    assert load_case("b", tmp_path).reference.Fz_fl.iloc[0] == 30000.0
    with pytest.raises(TraceError, match="a_in.csv does not match its sha256"):
        load_case("a", tmp_path)
    assert not list(tmp_path.glob(".*.tmp")), "a stray temporary file"


def _store_many(directory, prefix: str, count: int, start) -> None:
    start.wait()  # both processes write at the same time
    for index in range(count):
        store_case(directory, *fake_case(f"{prefix}{index}"), order=[])


def test_two_processes_storing_at_once_lose_no_case(tmp_path):
    """Without the manifest lock each process's read-merge-write drops the other's cases."""
    context = multiprocessing.get_context("spawn")
    start = context.Barrier(2)
    writers = [
        context.Process(target=_store_many, args=(tmp_path, prefix, 40, start)) for prefix in "pq"
    ]
    for writer in writers:
        writer.start()
    for writer in writers:
        writer.join(120)
        assert writer.exitcode == 0
    names = {c["name"] for c in load_manifest(tmp_path)["cases"]}
    assert names == {f"{p}{i}" for p in "pq" for i in range(40)}
    for name in ("p0", "q39"):
        load_case(name, tmp_path)


def test_the_shipped_traces_are_up_to_date(truck_fmu):
    """What make-reference would write for each case is what is stored, so on a clean clone
    it has nothing to do, and any change to a case's parameters or road makes it due."""
    import exudyn

    from harness.reference.make_reference import SOLVER
    from harness.reference.traces import generator_record

    defaults = FmuRunner(truck_fmu).defaults()
    generator = generator_record("exudyn", exudyn.__version__, SOLVER)
    for case in CASES:
        entry = planned_entry(case, defaults, generator)
        assert up_to_date(entry, TRACES), case.name
        changed = {**entry, "parameters": {**entry["parameters"], "m_s": 1.0}}
        assert not up_to_date(changed, TRACES)


@pytest.mark.slow
def test_make_reference_interrupted_keeps_finished_cases_and_resumes(tmp_path):
    """Regenerated with Exudyn, a case gives the stored trace again; Ctrl-C after the first case
    keeps it, and the same command then computes only the other."""
    import exudyn  # noqa: F401  (the [reference] extra; dev installs it, so this is tested)

    names = ("flat_iri2_120kmh", "cf5_iri2_80kmh")
    command = harness_command(
        "make-reference", "--cases", ",".join(names), "--workers", "1", "--out", tmp_path
    )
    process = subprocess.Popen(
        command, cwd=ROOT, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.time() + 600
    while time.time() < deadline and not (tmp_path / "manifest.json").exists():
        time.sleep(0.1)
    os.killpg(process.pid, signal.SIGINT)  # what a terminal does on Ctrl-C
    started = time.monotonic()
    _, stderr = process.communicate(timeout=60)
    seconds = time.monotonic() - started
    assert process.returncode == 130, stderr
    assert seconds < WORKER_GRACE_S - 1, "the worker ran on until it was terminated"
    assert "interrupted; 1 of 2 cases stored, resume with the same command" in stderr
    assert "Traceback" not in stderr
    [first] = [c["name"] for c in load_manifest(tmp_path)["cases"]]
    [second] = [n for n in names if n != first]
    for name in names:  # the stored case is whole; the interrupted one left nothing
        present = [p.name for p in tmp_path.glob(f"{name}_*")]
        assert len(present) == (3 if name == first else 0), present

    resumed = harness(*command[3:])
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert "1 of 2 cases up to date" in resumed.stderr
    assert f"reference case {first} stored" not in resumed.stderr
    assert f"reference case {second} stored (2 of 2)" in resumed.stderr
    for name in names:
        again = load_case(name, tmp_path).reference
        stored = load_case(name).reference
        for column in ("Fz_fl", "Fz_rr", "roll_s"):
            np.testing.assert_allclose(again[column], stored[column], rtol=1e-5, atol=1e-9)
