"""No call of a host's can crash an FMU of the project, and no step runs at a time that is not the
FMU's (issue 25, items 12, 13 and 16; docs/fmi.md, "What a master can rely on").

Each FMU's binary is called through ctypes, with no fmpy in between, in a child process of its own
(this file run as a script), so that a segfault fails the test instead of killing pytest:

- after fmi2FreeInstance / fmi3FreeInstance every call (doStep, the getters and setters,
  terminate, reset, setDebugLogging, the status getters, a second free) is refused without
  touching the freed memory, and the double free is worded with the face's own function name;
- a NULL value-reference or values array with values to pass is refused, the instance usable;
- doStep at a NaN or infinite current communication point, or at one that is not the FMU's time
  (the start time, then the end of its last step: doStep(5.0) after a step to 0.002 s), is
  fmi2Error / fmi3Error with a logged message, nothing changed; a master accumulating t += h
  (a few ulps off k * h) is not refused.

Every native FMU in both its builds (FMI 2.0 and FMI 3.0) and the Python FMUs (their C bridge,
fmu_src/bridge/fmi2_python_bridge.c). FMI_SAFETY_BUILD names another build folder to check (FMUs
in <it>/ and <it>/fmi3/).
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import pytest

import build

ROOT = Path(__file__).resolve().parents[1]
BUILD = Path(os.environ.get("FMI_SAFETY_BUILD", ROOT / "build"))
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
STEP = 2e-3  # [s]
LAST_SUCCESSFUL_TIME, TERMINATED = 2, 3  # fmi2StatusKind

c_double, c_uint, c_size_t, c_void_p, c_char_p = (
    ctypes.c_double,
    ctypes.c_uint,
    ctypes.c_size_t,
    ctypes.c_void_p,
    ctypes.c_char_p,
)
LOGGER2 = ctypes.CFUNCTYPE(None, c_void_p, c_char_p, ctypes.c_int, c_char_p, c_char_p)
LOGGER3 = ctypes.CFUNCTYPE(None, c_void_p, ctypes.c_int, c_char_p, c_char_p)


class Callbacks2(ctypes.Structure):
    _fields_ = [
        ("logger", LOGGER2),
        ("allocateMemory", c_void_p),
        ("freeMemory", c_void_p),
        ("stepFinished", c_void_p),
        ("componentEnvironment", c_void_p),
    ]


class Raw:
    """One instance of an FMU's binary, called through ctypes by FMI-neutral names; the log
    keeps every message (FMI 2.0's with its doubled '%')."""

    def __init__(self, fmu: Path, folder: Path) -> None:
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(folder)
        md = ElementTree.parse(folder / "modelDescription.xml").getroot()
        self.fmi3 = md.get("fmiVersion").startswith("3")
        identifier = md.find("CoSimulation").get("modelIdentifier")
        platform = "x86_64-linux" if self.fmi3 else "linux64"
        self.dll = ctypes.CDLL(str(folder / "binaries" / platform / f"{identifier}.so"))
        variables = md.find("ModelVariables")
        self.vr = {v.get("name"): int(v.get("valueReference")) for v in variables}
        self.output = next(v.get("name") for v in variables if v.get("causality") == "output")
        self.log: list[str] = []
        self.prefix = "fmi3" if self.fmi3 else "fmi2"
        resources = folder / "resources"
        if self.fmi3:
            self._logger = LOGGER3(lambda env, status, category, text: self._keep(text))
            self.dll.fmi3InstantiateCoSimulation.restype = c_void_p
            self.c = self.dll.fmi3InstantiateCoSimulation(
                b"safety",
                md.get("instantiationToken").encode(),
                f"{resources}/".encode(),
                *(ctypes.c_bool(False),) * 4,
                None,
                c_size_t(0),
                None,
                self._logger,
                None,
            )
        else:
            self._logger = LOGGER2(lambda env, name, status, category, text: self._keep(text))
            self.callbacks = Callbacks2(logger=self._logger)
            self.dll.fmi2Instantiate.restype = c_void_p
            self.c = self.dll.fmi2Instantiate(
                b"safety",
                1,  # fmi2CoSimulation
                md.get("guid").encode(),
                resources.as_uri().encode(),
                ctypes.byref(self.callbacks),
                0,
                0,
            )
        assert self.c, self.log

    def _keep(self, text: bytes) -> None:
        self.log.append(text.decode())

    def call(self, name: str, *args) -> int:
        return self.dll[self.prefix + name](c_void_p(self.c), *args)

    def initialise(self, start_s: float = 0.0) -> list[int]:
        begin = (0, c_double(0.0), c_double(start_s), 0, c_double(0.0))
        if self.fmi3:
            statuses = [self.call("EnterInitializationMode", *begin)]
        else:
            statuses = [self.call("SetupExperiment", *begin), self.call("EnterInitializationMode")]
        return [*statuses, self.call("ExitInitializationMode")]

    def step(self, time_s: float, step_s: float = STEP) -> int:
        if not self.fmi3:
            return self.call("DoStep", c_double(time_s), c_double(step_s), 1)
        flags = [ctypes.c_bool() for _ in range(3)]
        last = c_double()
        return self.call(
            "DoStep",
            c_double(time_s),
            c_double(step_s),
            ctypes.c_bool(True),
            *map(ctypes.byref, flags),
            ctypes.byref(last),
        )

    def real(self, name: str, setter: bool, values=None, refs=None, n: int = 1) -> int:
        """get or set one Float64 (FMI 2.0: Real); values/refs given: those pointers."""
        kind = "Float64" if self.fmi3 else "Real"
        refs = (c_uint * 1)(self.vr[name]) if refs is None else refs
        values = (c_double * 1)(0.0) if values is None else values
        count = (c_size_t(n),) * (2 if self.fmi3 else 1)
        return self.call(
            f"{'Set' if setter else 'Get'}{kind}", refs, *count[:1], values, *count[1:]
        )

    def value(self, name: str) -> float:
        out = (c_double * 1)()
        assert self.real(name, False, values=out) == OK, self.log
        return out[0]

    def free(self) -> None:
        self.dll[self.prefix + "FreeInstance"](c_void_p(self.c))


def after_free(fmu: Raw) -> list[int]:
    """Every call on a freed instance; a second free last."""
    fmu.initialise()
    statuses = [fmu.step(0.0)]
    fmu.free()
    statuses += [fmu.step(STEP), fmu.real(fmu.output, False), fmu.real(fmu.output, True)]
    statuses += [
        fmu.call("Terminate"),
        fmu.call("Reset"),
        fmu.call("SetDebugLogging", 1, c_size_t(0), None),
    ]
    if fmu.fmi3:
        statuses.append(
            fmu.call("EnterInitializationMode", 0, c_double(0), c_double(0), 0, c_double(0))
        )
    else:
        status = ctypes.c_int()
        statuses.append(fmu.call("GetRealStatus", LAST_SUCCESSFUL_TIME, ctypes.byref(c_double())))
        statuses.append(fmu.call("GetBooleanStatus", TERMINATED, ctypes.byref(status)))
        statuses.append(fmu.call("SetupExperiment", 0, c_double(0), c_double(0), 0, c_double(0)))
    fmu.free()
    return statuses


def null_arrays(fmu: Raw) -> list[int]:
    """NULL arrays with one value to pass refused; none to pass taken; then a step as before."""
    fmu.initialise()
    statuses = [fmu.real(fmu.output, False, values=ctypes.POINTER(c_double)())]
    statuses.append(fmu.real(fmu.output, False, refs=ctypes.POINTER(c_uint)()))
    name = "speed" if "speed" in fmu.vr else fmu.output
    statuses.append(fmu.real(name, True, values=ctypes.POINTER(c_double)()))
    statuses.append(fmu.real(name, True, refs=ctypes.POINTER(c_uint)()))
    empty = ctypes.POINTER(c_double)(), ctypes.POINTER(c_uint)()
    statuses.append(fmu.real(fmu.output, False, values=empty[0], refs=empty[1], n=0))
    if not fmu.fmi3:
        statuses.append(fmu.call("GetRealStatus", LAST_SUCCESSFUL_TIME, None))
        statuses.append(fmu.call("GetBooleanStatus", TERMINATED, None))
    statuses.append(fmu.step(0.0))
    fmu.free()
    return statuses


def times(fmu: Raw) -> list[int]:
    """Current communication points that are no time, or not the FMU's; outputs unchanged by the
    refused steps; then 600 steps at t += h (not k * h) and at k * h, from a start of 10 s."""
    fmu.initialise()
    before = fmu.value(fmu.output)
    statuses = [fmu.step(t) for t in (math.nan, math.inf, -math.inf, 5.0, STEP)]
    statuses.append(fmu.step(0.0))
    after_first = fmu.value(fmu.output)
    statuses += [fmu.step(5.0), fmu.step(0.0), fmu.step(STEP + 1e-6), fmu.step(math.nan)]
    assert fmu.value(fmu.output) == after_first
    assert fmu.log and all("current communication point" in line for line in fmu.log), fmu.log
    t = STEP
    for _ in range(300):
        statuses.append(fmu.step(t, 1e-3))
        t += 1e-3
    statuses += [fmu.step(t + k * 1e-3, 1e-3) for k in range(300)]
    fmu.call("Reset")
    statuses += fmu.initialise(start_s=10.0)
    statuses += [fmu.step(0.0), fmu.step(10.0), fmu.step(10.0 + STEP)]
    fmu.free()
    return [statuses, fmu.log[:9], before]


SCENARIOS = {"after_free": after_free, "null_arrays": null_arrays, "times": times}


def child(fmu: str, scenario: str) -> None:
    """The child's part: one scenario, its statuses (and log) as JSON on stdout."""
    with tempfile.TemporaryDirectory() as folder:
        raw = Raw(Path(fmu), Path(folder))
        result = {"statuses": SCENARIOS[scenario](raw), "log": raw.log}
    print(json.dumps(result))


# ----- the tests ----------------------------------------------------------------------------------

NATIVES = sorted(p for p in BUILD.glob("*.fmu") if p.stem in (*build.NATIVE_FMUS, build.ROAD_FMU))
FMI3 = [BUILD / "fmi3" / p.name for p in NATIVES]
PYTHON = sorted(p for p in BUILD.glob("*.fmu") if p.stem in build.fmu_sources())
ALL = [*NATIVES, *FMI3, *PYTHON]
IDS = [f"{p.parent.name}/{p.stem}" if p.parent.name == "fmi3" else p.stem for p in ALL]


def run(fmu: Path, scenario: str) -> tuple[dict, str]:
    """The scenario in a child process: (its JSON, its stderr); a crash fails here."""
    if not fmu.is_file():
        pytest.fail(f"no {fmu}: run python build.py")
    done = subprocess.run(
        [sys.executable, __file__, str(fmu), scenario],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert done.returncode == 0, (
        f"{fmu.name} {scenario}: exit {done.returncode}\n{done.stderr[-3000:]}"
    )
    return json.loads(done.stdout.splitlines()[-1]), done.stderr


def test_every_build_is_checked():
    assert len(NATIVES) == 6 and all(p.is_file() for p in FMI3) and PYTHON, BUILD


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_every_call_after_free_is_refused_without_a_crash(fmu):
    """Before: fmi3DoStep after fmi3FreeInstance segfaulted in all six FMI 3.0 builds, and get
    and terminate after free in both semitrailers."""
    result, stderr = run(fmu, "after_free")
    first, *after = result["statuses"]
    assert first == OK
    assert after and all(s == ERROR for s in after), after
    face = "fmi3" if fmu.parent.name == "fmi3" else "fmi2"
    lines = stderr.splitlines()
    assert lines and all(" is not a live instance of this FMU" in line for line in lines), stderr
    assert lines[-1].startswith(f"{face}FreeInstance: "), lines[-1]
    assert lines[0].startswith(f"{face}DoStep: "), lines[0]


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_null_arrays_are_refused_without_a_crash(fmu):
    """Before: fmi3GetFloat64 with a NULL values pointer segfaulted in all six FMI 3.0 builds."""
    result, _ = run(fmu, "null_arrays")
    statuses, log = result["statuses"], result["log"]
    refused = 4 if fmu.parent.name == "fmi3" else 6
    assert statuses == [ERROR] * 4 + [OK] + [ERROR] * (refused - 4) + [OK], (statuses, log)
    assert sum("NULL" in line for line in log) == refused, log


@pytest.mark.parametrize("fmu", ALL, ids=IDS)
def test_a_step_at_no_time_or_not_the_fmus_time_is_refused(fmu):
    """Before: doStep(nan) was OK with NaN outputs (RoadProfile, the FMI 3.0 vehicles' time),
    and doStep(5.0) after a step to 0.002 s was OK in every build."""
    result, _ = run(fmu, "times")
    statuses, log, before = result["statuses"]
    assert math.isfinite(before)
    assert statuses[:6] == [ERROR] * 5 + [OK], log
    assert statuses[6:10] == [ERROR] * 4, log
    assert statuses[10:610] == [OK] * 600, [s for s in statuses[10:610] if s != OK][:3]
    start = 2 if fmu.parent.name == "fmi3" else 3
    assert statuses[610:] == [OK] * start + [ERROR, OK, OK], log
    face = "fmi3" if fmu.parent.name == "fmi3" else "fmi2"
    assert (
        log[0]
        == f"{face}DoStep: ValueError: current communication point must be a finite number, got nan"
    )
    assert log[3] == (
        f"{face}DoStep: ValueError: current communication point 5.0 s is not this FMU's time, 0.0 s"
        " (its start time, or the end of its last step); the step is refused, nothing changed"
    )


if __name__ == "__main__":
    child(*sys.argv[1:3])
