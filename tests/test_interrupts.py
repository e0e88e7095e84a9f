"""Ctrl-C and failing FMI calls: a sweep stops at once, stores nothing half-done, leaves no
worker behind; every FMI call's status in the driving loop is checked."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from helpers import alive, build_test_fmu, children, interrupt, sweep_command

from harness.runs import interrupts
from harness.runs.run import RunSpec
from harness.runs.sweep import ResultStore, execute
from harness.runs.worker_pool import WORKER_GRACE_S
from harness.vehicles.fmu_runner import FmuRunError, FmuRunner

GRID = dict(iris=(1, 2, 3, 4), crossfalls=(0, 2, 4), length_m=1000.0)
INTERRUPTED = re.compile(
    r"^interrupted; (\d+) of 12 runs stored, resume with the same command$", re.MULTILINE
)


def grid_specs() -> list[RunSpec]:
    return [
        RunSpec(
            speed_kmh=80,
            iri=i,
            crossfall_pct=c,
            study="sweep",
            relation="calibrated",
            length_m=GRID["length_m"],
        )
        for i in GRID["iris"]
        for c in GRID["crossfalls"]
    ]


@pytest.fixture(scope="module")
def clean_rows(truck_fmu, tmp_path_factory):
    """The grid computed without interruption: what every stored run must equal."""
    store = ResultStore(tmp_path_factory.mktemp("clean"))
    keys, failures = execute(truck_fmu, grid_specs(), store, workers=2, progress=False)
    assert not failures
    return {key: store.get(key) for key in keys}


def _without_timing(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "wall_s"}


@pytest.mark.slow
@pytest.mark.parametrize(
    "workers, whole_group",
    [(1, False), (2, False), (2, True)],
    ids=["1 worker", "2 workers", "group"],
)
def test_ctrl_c_stops_a_sweep_at_once_and_stores_only_whole_runs(
    truck_fmu, tmp_path, clean_rows, workers, whole_group
):
    out = tmp_path / "sweep"
    command = sweep_command(
        truck_fmu,
        out,
        *("--iris", ",".join(map(str, GRID["iris"]))),
        *("--crossfalls", ",".join(map(str, GRID["crossfalls"]))),
        length_m=GRID["length_m"],
        workers=workers,
    )
    code, stderr, seconds, pids = interrupt(command, out / "runs", whole_group)
    assert code == 130, stderr
    assert seconds < 5.0
    assert "Traceback" not in stderr
    assert stderr.strip().splitlines() == [INTERRUPTED.search(stderr).group(0)], stderr
    stored = {p.stem: json.loads(p.read_text())["row"] for p in (out / "runs").glob("*.json")}
    assert int(INTERRUPTED.search(stderr).group(1)) == len(stored) < 12
    for key, row in stored.items():  # nothing from an interrupted simulation
        assert _without_timing(row) == _without_timing(clean_rows[key])
    time.sleep(1.0)
    assert not [pid for pid in pids if alive(pid)]  # no orphaned worker
    resumed = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    after = {p.stem: json.loads(p.read_text())["row"] for p in (out / "runs").glob("*.json")}
    assert len(after) == 12
    assert all(after[key] == row for key, row in stored.items())  # kept, not redone


def test_a_pending_interrupt_stops_a_run_between_steps_and_frees_the_instance(truck_runner):
    interrupts._State.pending = True
    try:
        with pytest.raises(interrupts.Interrupted):
            truck_runner.run(np.zeros(5000), np.zeros(5000), 4.5e-4)
    finally:
        interrupts.reset()
    out = truck_runner.run(np.zeros(100), np.zeros(100), 4.5e-4).outputs  # the FMU still works
    assert out["Fz_fl"][-1] == pytest.approx(30615.6, abs=0.1)


@pytest.fixture(scope="module")
def flaky(tmp_path_factory):
    return FmuRunner(
        build_test_fmu("FlakyTruck", tmp_path_factory.mktemp("flaky"), ("StaticTruck.py",))
    )


@pytest.mark.parametrize("call, name", [(1, "getReal"), (2, "setReal"), (3, "doStep")])
def test_an_error_status_of_any_call_in_the_loop_fails_the_run(flaky, call, name):
    """Before, only doStep was checked: a failing getReal left the last step's numbers."""
    with pytest.raises(
        FmuRunError, match=rf"{name} at t = 0\.2.* returned error.*call {call} fails"
    ):
        flaky.run(np.zeros(1000), np.zeros(1000), 1e-3, {"failing_call": float(call)})
    assert flaky.run(np.zeros(100), np.zeros(100), 1e-3).outputs["Fz_fl"][-1] > 0


def _interrupted_after(
    seconds: float, *arguments, temporary: Path | None = None
) -> tuple[int, str, float]:
    """Run `python -m harness ARGUMENTS` (with TMPDIR=temporary if given), Ctrl-C its process
    group after `seconds`."""
    import os
    import signal
    import sys

    process = subprocess.Popen(
        [sys.executable, "-m", "harness", *map(str, arguments)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env={**os.environ, "TMPDIR": str(temporary)} if temporary else None,
    )
    time.sleep(seconds)
    os.killpg(process.pid, signal.SIGINT)
    started = time.monotonic()
    _, stderr = process.communicate(timeout=60)
    return process.returncode, stderr, time.monotonic() - started


def test_ctrl_c_while_the_libraries_load_is_a_quiet_130():
    """numpy, scipy and pandas take about a second to load: no traceback from in there."""
    rc, stderr, _ = _interrupted_after(0.15, "profile", "--help")
    assert rc == 130 or (rc == 0 and not stderr), stderr
    assert "Traceback" not in stderr, stderr


@pytest.mark.slow
@pytest.mark.parametrize("host", ["fmpy", "libcosim", "ecos"])
def test_ctrl_c_stops_ssp_check_in_any_host_and_leaves_nothing(
    road_fmu, native_fmu, tmp_path, host
):
    """2.5 s in, each host is running the 1 km system (they take 2-10 s): it stops at once, and
    no temporary folder or ecos process is left (only this test's count: another ssp-check may
    be running on the machine)."""
    from harness.road.generator import RoadSpec, generate
    from harness.toolchain.ssp import write_ssp

    profile = generate(RoadSpec(iri=2.0, seed=0, length_m=1000.0))
    system = write_ssp(profile, native_fmu, road_fmu, 80 / 3.6, 0.02, tmp_path / "system.ssp")
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    rc, stderr, stopping = _interrupted_after(
        2.5, "ssp-check", system, "--host", host, temporary=temporary
    )
    assert rc == 130 and stderr.strip().endswith("interrupted"), stderr
    assert stopping < 2.0
    assert not list(temporary.iterdir())
    ecos = subprocess.run(
        ["pgrep", "-f", f"ecos simulate --path {system.resolve()}"], capture_output=True, text=True
    )
    assert ecos.stdout == ""


def _session_processes(session: int) -> list[int]:
    """The live processes of a session (pgrep -s), zombies left out."""
    found = subprocess.run(["pgrep", "-s", str(session)], capture_output=True, text=True)
    return [pid for pid in map(int, found.stdout.split()) if alive(pid)]


@pytest.mark.slow
def test_kill_9_of_a_sweep_s_parent_leaves_no_process_and_a_resume_gives_the_same_numbers(
    truck_fmu, tmp_path, clean_rows
):
    """Its two workers and multiprocessing's resource tracker go within 5 s (they kept running
    for over 95 s: they took SIGTERM for an interrupt), and nothing stored is lost."""
    out = tmp_path / "sweep"
    command = sweep_command(
        truck_fmu,
        out,
        *("--iris", ",".join(map(str, GRID["iris"]))),
        *("--crossfalls", ",".join(map(str, GRID["crossfalls"]))),
        length_m=GRID["length_m"],
        workers=2,
    )
    process = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list((out / "runs").glob("*.json"))) < 2:
        time.sleep(0.05)
    family = children(process.pid)
    assert len(family) >= 2, "the workers should be running"
    process.kill()
    process.wait()
    killed = time.monotonic()
    while _session_processes(process.pid) and time.monotonic() < killed + 5.0:
        time.sleep(0.05)
    assert not _session_processes(process.pid), "a process of the sweep outlived its parent"
    assert not [pid for pid in family if alive(pid)]
    resumed = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    after = {p.stem: json.loads(p.read_text())["row"] for p in (out / "runs").glob("*.json")}
    assert {k: _without_timing(r) for k, r in after.items()} == {
        k: _without_timing(r) for k, r in clean_rows.items()
    }


#: Interrupt times over the start-up of a two-worker sweep [s]: the parent loads numpy, scipy,
#: pandas, matplotlib and fmpy (about 1.5 s alone, 3 s with a second one beside it), checks
#: the FMU, then spawns the workers, which load the same (another 1.5-3 s); its 1 km runs take
#: longer than the last interrupt time, so every try is interrupted. Python's own
#: start-up before the harness's first line (about 25 ms) is Python's: docs/harness.md.
STARTUP_TIMES_S = [0.1 + 0.15 * i for i in range(32)]


@pytest.mark.slow
def test_ctrl_c_at_any_moment_of_start_up_is_a_quiet_130(truck_fmu, tmp_path):
    """In the parent and in starting workers alike, and with a second Ctrl-C 0.12 s later: no
    traceback, no abort, no death by the signal (each was seen: an abort in 2 of about 90
    tries, tracebacks at worker start-up, death by a second Ctrl-C in 4 of 40)."""
    from concurrent.futures import ThreadPoolExecutor

    def interrupted_at(index: int, seconds: float) -> tuple[float, int, str]:
        out = tmp_path / f"sweep{index}"
        iris = ("--iris", "1,2,3,4,5,6")
        command = sweep_command(truck_fmu, out, *iris, length_m=1000.0, workers=2)
        process = subprocess.Popen(
            command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
            start_new_session=True,
        )  # fmt: skip
        time.sleep(seconds)
        os.killpg(process.pid, signal.SIGINT)
        if index % 2:  # a user who presses Ctrl-C twice: the second one meets the shut-down
            time.sleep(0.12)
            os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=120)
        return seconds, process.returncode, stderr

    with ThreadPoolExecutor(2) as tries:  # two at a time: a busy machine, as in CI
        outcomes = list(tries.map(interrupted_at, range(len(STARTUP_TIMES_S)), STARTUP_TIMES_S))
    quiet = re.compile(r"^interrupted(; \d+ of 6 runs stored, resume with the same command)?$")
    bad = [
        (seconds, rc, stderr)
        for seconds, rc, stderr in outcomes
        if rc != 130 or not quiet.match(stderr.strip())
    ]
    assert not bad, bad


def test_a_signal_while_a_library_loads_is_acted_on_once_it_has_loaded():
    """A KeyboardInterrupt raised inside a C extension's initialisation can abort Python; in
    loading() it comes when the import is done, and a second signal raises nothing more."""
    previous = {n: signal.getsignal(n) for n in interrupts.SIGNALS}
    interrupts.install()
    try:
        with pytest.raises(KeyboardInterrupt), interrupts.loading():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler has run by now, and raised nothing here
            reached_the_end = True
        assert reached_the_end
        os.kill(os.getpid(), signal.SIGINT)  # the clean-up the first one started goes on
        time.sleep(0.05)
    finally:
        interrupts.reset()
        for number, handler in previous.items():
            signal.signal(number, handler)


#: `python -c` in a session of its own: a two-worker pool whose n-th worker meets a Ctrl-C of
#: the group at a moment of its start that the start-up test's 150 ms steps seldom hit (a few
#: ms wide): "created", the process exists but its spawn data is not yet written; "started",
#: it is not yet in the pool's table. The sleeping thread takes the signal while the main one
#: blocks it, as numpy's OpenBLAS threads do in the harness. Prints each worker's pid.
_CTRL_C_AS_A_WORKER_STARTS = """
import multiprocessing.context, multiprocessing.util, os, signal, sys, threading, time
from harness.runs import interrupts
from harness.runs.worker_pool import worker_pool

moment, nth = sys.argv[1], int(sys.argv[2])
spawn, start = multiprocessing.util.spawnv_passfds, multiprocessing.context.SpawnProcess.start
workers = []

def ctrl_c():
    os.killpg(0, signal.SIGINT)
    time.sleep(0.1)  # the other thread has taken it; Python's handler runs in this one

def spawning(path, args, passfds):
    pid = spawn(path, args, passfds)
    if "spawn_main" in str(args):
        workers.append(pid)
        print(pid, flush=True)
        if moment == "created" and len(workers) == nth:
            ctrl_c()
    return pid

def starting(process):
    start(process)
    if moment == "started" and len(workers) == nth:
        ctrl_c()

multiprocessing.util.spawnv_passfds, multiprocessing.context.SpawnProcess.start = (
    spawning, starting)
threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
interrupts.install()
try:
    with worker_pool(2) as pool:
        futures = [pool.submit(os.getpid) for _ in range(2)]
        [future.result() for future in futures]
except KeyboardInterrupt:
    print("interrupted", file=sys.stderr)
    sys.exit(130)
"""


@pytest.mark.parametrize("nth", [1, 2], ids=["first worker", "second worker"])
@pytest.mark.parametrize("moment", ["created", "started"])
def test_ctrl_c_as_a_worker_starts_is_a_quiet_130_and_leaves_no_worker(tmp_path, moment, nth):
    """The parent raised it at once, not when the worker was started: one created but not sent
    its spawn data printed "EOFError: Ran out of input", one started but not in the pool's
    table a FileNotFoundError (the parent had removed the pool's semaphores) or, the second
    worker, was joined at exit for ever (or took the other's stop, which was killed)."""
    out, err = tmp_path / "stdout", tmp_path / "stderr"
    started = time.monotonic()
    with out.open("w") as stdout, err.open("w") as stderr:
        process = subprocess.Popen(
            [sys.executable, "-c", _CTRL_C_AS_A_WORKER_STARTS, moment, str(nth)],
            cwd=ROOT, stdout=stdout, stderr=stderr, start_new_session=True,
        )  # fmt: skip
    try:
        try:
            rc = process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            rc = None  # it hung
        seconds = time.monotonic() - started
        workers = [int(pid) for pid in out.read_text().split()]
        left = [pid for pid in workers if alive(pid)]  # as the parent ends
        deadline = time.monotonic() + 10.0  # what they print before they go, if they go
        while _session_processes(process.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    assert len(workers) >= nth
    assert (rc, err.read_text(), left) == (130, "interrupted\n", [])
    assert seconds < WORKER_GRACE_S  # no worker had to be killed: each was told to stop
