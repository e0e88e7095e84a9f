"""Test helpers shared by several test modules."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from conftest import ROOT

SPEED_80 = 80 / 3.6
STEP_80 = 0.01 / SPEED_80  # one 10 mm road sample per step at 80 km/h


#: The log categories every FMU of the project declares, in order: one per status, fmi2OK's
#: being logEvents (issue 16; docs/fmi.md, "The state machine and the log").
CATEGORIES = [
    "logEvents",
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
]


def appendix_e(table: str) -> pd.DataFrame:
    """Published values of one Appendix E table, long form."""
    data = pd.read_csv(ROOT / "reference_data" / "appendix_e.csv")
    return data[data["table"] == table]


def published_static_loads(crossfall_pct: int) -> list[float]:
    """Median over speeds of the IRI 0.5 mean forces (Tables E.1, E.2): fl, fr, rl, rr [N]."""
    loads = []
    for table in ("E.1", "E.2"):
        rows = appendix_e(table)
        rows = rows[(rows.crossfall_pct == crossfall_pct) & (rows.iri == 0.5)]
        loads += [rows[rows.group == group].value.median() for group in sorted(rows.group.unique())]
    return loads


def flat_road(seconds: float, step_s: float = STEP_80) -> tuple[np.ndarray, np.ndarray]:
    n = int(round(seconds / step_s))
    return np.zeros(n), np.zeros(n)


def build_test_fmu(name: str, dest, extra: tuple[str, ...] = ()) -> str:
    """tests/fmus/<name>.py built like the project's FMUs (build.py: our FMI layer)."""
    import build

    fmus = ROOT / "tests" / "fmus"
    return str(build.build_fmu(fmus / f"{name}.py", dest, tuple(fmus / e for e in extra)))


def children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def alive(pid: int) -> bool:
    """Running (a zombie waiting for init to reap it is dead)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def interrupt(command: list[str], runs: Path, whole_group: bool, after_runs: int = 2):
    """Start the command, Ctrl-C it once after_runs runs are stored; (rc, stderr, seconds,
    worker pids)."""
    process = subprocess.Popen(
        command,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    deadline = time.time() + 300
    while time.time() < deadline and len(list(runs.glob("*.json"))) < after_runs:
        time.sleep(0.05)
    workers = children(process.pid)
    started = time.monotonic()
    if whole_group:  # what a terminal does on Ctrl-C
        os.killpg(process.pid, signal.SIGINT)
    else:
        process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    return process.returncode, stderr, time.monotonic() - started, workers


def sweep_command(fmu, out, *options: str, length_m: float = 60.0, workers: int = 1) -> list:
    """`python -m harness sweep` of short runs into out, without a progress bar."""
    return [
        *harness_command("sweep", "--fmu", fmu, "--out", out, "--length", length_m),
        *("--workers", str(workers), "--no-progress", *options),
    ]


def harness_command(*args) -> list[str]:
    """The argv of `python -m harness ARGS` (arguments turned into strings)."""
    return [sys.executable, "-m", "harness", *(str(a) for a in args)]


def run_harness(*args: str, timeout: float = 1800):
    """`python -m harness ARGS` from the project root, output captured."""
    return subprocess.run(
        harness_command(*args),
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
    )


def one_line_refusal(done, *words: str) -> str:
    """The one error line of a refused command (exit code 2, no internal error), holding each
    of words."""
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert "internal error" not in lines[0] and "Traceback" not in done.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def small_system(folder: Path, road_fmu: Path, vehicle_fmu: Path) -> Path:
    """A short SSP package of `harness ssp` (a 20 m road of IRI 2) in folder, the base that
    hostile packages are made from."""
    out = folder / "system.ssp"
    done = run_harness(
        "ssp", "--iri", "2", "--length", "20", "--fmu", vehicle_fmu, "--road-fmu", road_fmu,
        "--out", out, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


class HandDriven:
    """One FMU instance driven call by call through fmpy, its log kept in .log.

    `status(call, *args)` returns the FMI status of a call instead of raising, which is what
    the tests of status semantics need.
    """

    def __init__(self, fmu_path, instance_name: str = "test", logging_on: bool = False) -> None:
        """logging_on: the instance's loggingOn. Off by default: warnings and worse reach the log
        all the same, and the info messages left out (logEvents: the static wheel loads,
        lift-off, landing; docs/fmi.md) carry numbers that a native build and its pythonfmu twin
        share to 1e-9, not to the last digit, so that their logs compare equal."""
        import ctypes

        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions
        from fmpy.logging import addLoggerProxy

        from harness.vehicles.fmu_runner import _LOG_TO_CURRENT_RUN, _collecting_log

        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.log: list[str] = []
        self._collect = _collecting_log(self.log)
        self._collect.__enter__()
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOG_TO_CURRENT_RUN  # lives as long as the process
        addLoggerProxy(ctypes.byref(self.callbacks))
        self.unzip_dir = extract(str(fmu_path))  # removed by free()
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def status(self, call: str, *args, **kwargs) -> int:
        from fmpy.fmi1 import FMICallException

        try:
            getattr(self.fmu, call)(*args, **kwargs)
        except FMICallException as error:
            return error.status
        return 0

    def initialise(self, **parameters: float) -> int:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if parameters:
            self.set(**parameters)
        return self.status("exitInitializationMode")

    def set(self, **values: float) -> int:
        return self.status("setReal", [self.vr[k] for k in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[k] for k in names])

    def free(self) -> None:
        import shutil

        self.fmu.freeInstance()
        self._collect.__exit__(None, None, None)
        shutil.rmtree(self.unzip_dir, ignore_errors=True)  # a loaded library may be unlinked
