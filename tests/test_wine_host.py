"""The native FMUs' win64 DLLs, run: a small FMI 2.0 and 3.0 host in C
(tests/hosts/fmi_win_host.c), compiled with MinGW, loads each DLL under wine and runs a
reference case; fmpy runs the same case on the FMU's linux64 binary. Outputs, statuses and log
messages must agree.

Every native FMU in build/ is covered (`build/*Native.fmu` and RoadProfile.fmu), and so is
every FMI 3.0 build in build/fmi3/ (its x86_64-windows DLL against its x86_64-linux binary,
through fmpy's FMU3Slave). All of them run in one wine process: wine's start-up (seconds, more
when it creates its prefix) is paid once. The prefix is kept in the user's cache folder between
runs. Skipped only where wine or MinGW cannot be installed (not Linux x86-64 with apt-get);
where `make` could install them, a missing one fails the test.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import math
import os
import platform
import shutil
import struct
import subprocess
import sys
import time
import urllib.parse
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy

import build

BUILD = ROOT / "build"
HOST_SOURCE = ROOT / "tests" / "hosts" / "fmi_win_host.c"
DISCARD = 2
#: Largest output difference allowed between the DLL under wine and the linux64 binary, relative
#: to the output's largest magnitude over the run (at least 1, for angles). Both binaries are the
#: same C from gcc (MinGW's for win64) at -O2: no -ffast-math, no FMA on baseline x86-64, SSE2
#: and not x87. What may differ is libm: the models call pow (x^-1/2 of the crossfall) and log2,
#: from glibc on linux64 and from mingw-w64's runtime (linked into the DLL) on win64, either
#: of which may round a last bit differently. Measured: no difference at all, for every output of
#: every FMU here (and at 41 crossfalls from -15 % to 15 %); 1e-12 leaves room for that last bit.
RELATIVE_TOLERANCE = 1e-12


def _native_fmus() -> list[Path]:
    found = sorted(BUILD.glob("*Native.fmu"))
    if (BUILD / "RoadProfile.fmu").is_file():
        found.append(BUILD / "RoadProfile.fmu")
    return found


FMUS = _native_fmus()
FMU_PARAMS = [pytest.param(p, id=p.stem) for p in FMUS] or [pytest.param(None, id="none-built")]
#: The FMI 3.0 builds: build/fmi3/<Name>.fmu, x86_64-windows DLL and x86_64-linux binary.
FMI3_FMUS = sorted((BUILD / "fmi3").glob("*.fmu"))
FMI3_PARAMS = [pytest.param(p, id=f"fmi3-{p.stem}") for p in FMI3_FMUS] or [
    pytest.param(None, id="fmi3-none-built")
]


def _fmi(fmu: Path) -> int:
    """2 for build/<Name>.fmu, 3 for build/fmi3/<Name>.fmu."""
    return 3 if fmu.parent.name == "fmi3" else 2


def _label(fmu: Path, what: str) -> str:
    return f"{'fmi3/' if _fmi(fmu) == 3 else ''}{fmu.stem}:{what}"


def _dll(folder: Path, fmi: int, identifier: str) -> Path:
    return folder / "binaries" / ("x86_64-windows" if fmi == 3 else "win64") / f"{identifier}.dll"


# --- the tools ------------------------------------------------------------------------------


def _installable() -> str | None:
    """Why make cannot install wine and MinGW here, or None where it can."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        return f"not Linux x86-64 ({sys.platform}, {platform.machine()})"
    if shutil.which("apt-get") is None:
        return "no apt-get: make installs OS packages with apt-get"
    return None


def _need(tool: str | None, what: str, package: str) -> str:
    if tool is not None:
        return tool
    why = _installable()
    if why is not None:
        pytest.skip(f"{what} cannot be installed here ({why}): the win64 DLLs are not run")
    pytest.fail(f"{what} is missing: `make os-packages` installs it (apt-get install {package})")


def _wine() -> str | None:
    """Debian's wine64 puts its loader in /usr/lib/wine; other systems have wine64 or wine."""
    for candidate in (shutil.which("wine64"), "/usr/lib/wine/wine64", shutil.which("wine")):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


def _wine_prefix(fallback: Path) -> Path:
    """A wine prefix of our own, kept between runs in the user's cache folder (creating one
    costs seconds and 700 MB); in `fallback` where that folder cannot be written."""
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = cache / "truck-road-damage"
    with contextlib.suppress(OSError):
        folder.mkdir(parents=True, exist_ok=True)
    return (folder if os.access(folder, os.W_OK) else fallback) / "wine64-prefix"


def _windows_path(path: Path) -> str:
    """A Unix path as wine sees it: drive Z: is the root of the file system."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


def _bits(value: float) -> str:
    return f"{struct.unpack('<Q', struct.pack('<d', value))[0]:016x}"


# --- the cases ------------------------------------------------------------------------------


@dataclass
class Case:
    """One run: parameters and initial inputs set in initialisation mode (in order), then
    `steps` steps of `step` s with input changes `at` (step index, name, value)."""

    label: str
    fmu: Path
    folder: Path
    fmi: int
    step: float
    steps: int
    set: list[tuple[str, float]]
    at: list[tuple[int, str, float]]
    outputs: list[str]


@dataclass
class Answer:
    """What a host got: outputs at t = 0 and after every step, the FMU's log as (status,
    category, message), and the first call that failed (call, step, status), or ("done", N, 0)."""

    time: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    log: list[tuple[int, str, str]] = field(default_factory=list)
    status: tuple[str, int, int] | None = None


def _cases(fmu: Path, folder: Path) -> list[Case]:
    """For a vehicle: 2 s at 1 ms on 2 % crossfall, a 10 mm step under the left track at
    0.5 s, a 250 m bend from 1 s where the vehicle takes road curvature; and the same set-up
    with a NaN left road height from 1 s (discarded). For the road: 2 s at 1 ms (between its
    stations: interpolated), and a NaN speed (refused)."""
    md = read_model_description(str(folder), validate=False)
    names = {v.name: v for v in md.modelVariables}
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    real = ("Real", "Float64")
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type in real]
    common = {"fmu": fmu, "folder": folder, "fmi": _fmi(fmu), "step": 1e-3, "steps": 2000}
    common["outputs"] = outputs
    if not inputs:  # RoadProfile: a source
        speed = float(names["speed"].start)
        return [
            Case(_label(fmu, "reference"), set=[("speed", speed)], at=[], **common),
            Case(_label(fmu, "nan speed"), set=[("speed", math.nan)], at=[], **common),
        ]
    change = [(500, "road_left", 0.01)]
    if "road_curvature" in inputs:
        change.append((1000, "road_curvature", 1 / 250))
    set_up = [("crossfall", 0.02), ("road_left", 0.0), ("road_right", 0.0)]
    return [
        Case(_label(fmu, "reference"), set=set_up, at=change, **common),
        Case(_label(fmu, "nan road"), set=set_up, at=[(1000, "road_left", math.nan)], **common),
    ]


def _cases_file(cases: list[Case]) -> str:
    lines = []
    for case in cases:
        md = read_model_description(str(case.folder), validate=False)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        identifier = md.coSimulation.modelIdentifier
        if case.fmi == 3:  # a path, ending in a separator
            resources = _windows_path(case.folder / "resources") + "\\"
        else:
            resources = "file:///Z:" + urllib.parse.quote(
                str((case.folder / "resources").resolve())
            )
        lines += [
            f"case {case.label}",
            f"fmi {case.fmi}",
            f"dll {_windows_path(_dll(case.folder, case.fmi, identifier))}",
            f"guid {md.guid}",
            f"resources {resources}",
            f"instance {identifier}",
            f"step {_bits(case.step)}",
            f"steps {case.steps}",
            *(f"set {vr[name]} {_bits(value)}" for name, value in case.set),
            *(f"at {k} {vr[name]} {_bits(value)}" for k, name, value in sorted(case.at)),
            *(f"output {vr[name]} {name}" for name in case.outputs),
            "run",
        ]
    return "\n".join(lines) + "\n"


def _parse(stdout: str) -> dict[str, Answer]:
    answers: dict[str, Answer] = {}
    answer = None
    for line in stdout.splitlines():
        kind, _, rest = line.partition(",")
        if kind == "case":
            answer = answers[rest] = Answer()
        elif kind in ("time", "end"):
            pass
        elif kind == "log":
            status, category, message = rest.split(",", 2)
            answer.log.append((int(status), category, message))
        elif kind == "status":
            call, k, status = rest.rsplit(",", 2)
            answer.status = (call, int(k), int(status))
        else:
            row = [float(x) for x in line.split(",")]
            answer.time.append(row[0])
            answer.rows.append(row[1:])
    return answers


# --- the two hosts --------------------------------------------------------------------------

# One logger for the life of the process, as in harness/vehicles/fmu_runner.py: fmpy's logger
# proxy keeps one global pointer to the last Python logger it was given.
_LINES: list | None = None


def _collect(environment, instance, status, category, message) -> None:
    if _LINES is None:
        printLogMessage(environment, instance, status, category, message)
        return
    text = message.decode("utf-8", errors="replace").replace("\r", "").replace("\n", "\\n")
    _LINES.append((int(status), category.decode() if category else "", text))


_LOGGER = fmi2CallbackLoggerTYPE(_collect)


def _collect3(environment, status, category, message) -> None:
    """The FMI 3.0 logger: no instance name, the message formatted."""
    _collect(environment, None, status, category, message)


@dataclass(frozen=True)
class _Calls:
    """The host's calls in one FMI version: (FMI name, fmpy method, keyword arguments) into
    initialisation mode, and the FMI and fmpy names of the instantiate, set, get and terminate
    calls."""

    instantiate: str
    enter: tuple[tuple[str, str, dict], ...]
    set: tuple[str, str]
    get: tuple[str, str]
    prefix: str


_CALLS = {
    2: _Calls(
        "fmi2Instantiate",
        (
            ("fmi2SetupExperiment", "setupExperiment", {"startTime": 0.0}),
            ("fmi2EnterInitializationMode", "enterInitializationMode", {}),
        ),
        ("fmi2SetReal", "setReal"),
        ("fmi2GetReal", "getReal"),
        "fmi2",
    ),
    # FMI 3.0 has no setupExperiment: enterInitializationMode takes the start time.
    3: _Calls(
        "fmi3InstantiateCoSimulation",
        (("fmi3EnterInitializationMode", "enterInitializationMode", {"startTime": 0.0}),),
        ("fmi3SetFloat64", "setFloat64"),
        ("fmi3GetFloat64", "getFloat64"),
        "fmi3",
    ),
}


def _instantiated(case: Case, md, identifier: str):
    """fmpy's instance of the case's FMU with the collecting logger, or None if refused."""
    if case.fmi == 3:
        fmu = FMU3Slave(
            guid=md.guid,
            unzipDirectory=str(case.folder),
            modelIdentifier=identifier,
            instanceName=identifier,
        )
        arguments = {"loggingOn": True, "logMessage": _collect3}  # fmpy keeps the callback
    else:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _LOGGER
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))
        fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(case.folder),
            modelIdentifier=identifier,
            instanceName=identifier,
        )
        arguments = {"callbacks": callbacks, "loggingOn": True}  # fmpy keeps the callbacks
    try:
        fmu.instantiate(**arguments)
    except Exception:
        fmu.freeLibrary()
        return None
    return fmu


def run_linux64(case: Case) -> Answer:
    """The host's sequence of calls, through fmpy on the linux binary (FMU2Slave on linux64,
    FMU3Slave on x86_64-linux)."""
    global _LINES
    calls = _CALLS[case.fmi]
    md = read_model_description(str(case.folder), validate=False)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    out = [vr[name] for name in case.outputs]
    identifier = md.coSimulation.modelIdentifier
    answer = Answer()
    _LINES = answer.log
    try:
        fmu = _instantiated(case, md, identifier)
        if fmu is None:
            answer.status = (calls.instantiate, 0, -1)
            return answer
        set_reals, get_reals = getattr(fmu, calls.set[1]), getattr(fmu, calls.get[1])
        initialised, k, where = False, 0, 0
        try:
            for name, method, arguments in calls.enter:
                where = (name, 0)
                getattr(fmu, method)(**arguments)
            for name, value in case.set:
                where = (calls.set[0], 0)
                set_reals([vr[name]], [value])
            where = (f"{calls.prefix}ExitInitializationMode", 0)
            fmu.exitInitializationMode()
            initialised = True
            where = (calls.get[0], 0)
            answer.time.append(0.0)
            answer.rows.append(get_reals(out))
            changes = sorted(case.at)
            for k in range(case.steps):
                while changes and changes[0][0] == k:
                    _, name, value = changes.pop(0)
                    where = (calls.set[0], k)
                    set_reals([vr[name]], [value])
                where = (f"{calls.prefix}DoStep", k)
                fmu.doStep(k * case.step, case.step)
                where = (calls.get[0], k + 1)
                values = get_reals(out)
                answer.time.append((k + 1) * case.step)
                answer.rows.append(values)
        except FMICallException as failure:
            answer.status = (*where, failure.status)
        if initialised:
            try:
                fmu.terminate()
            except FMICallException as failure:
                answer.status = answer.status or (f"{calls.prefix}Terminate", k, failure.status)
        fmu.freeInstance()
    finally:
        _LINES = None
    answer.status = answer.status or ("done", case.steps, 0)
    return answer


@dataclass
class WineRun:
    answers: dict[str, Answer]
    cases: dict[str, Case]
    seconds: float


@contextlib.contextmanager
def _locked(path: Path):
    """One wine at a time in our prefix: the first creates it, the others wait for that."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="module")
def wine_run(tmp_path_factory) -> WineRun:
    """Every case of every native FMU in build/ and of every FMI 3.0 build in build/fmi3/,
    through the host under one wine process."""
    compiler = _need(shutil.which(build.WINDOWS_COMPILER), "MinGW", "gcc-mingw-w64-x86-64-win32")
    wine = _need(_wine(), "wine", "wine64")
    if not FMUS:
        pytest.fail("build/ holds no native FMU: run `python build.py` (make test does)")
    work = tmp_path_factory.mktemp("wine")
    cases = []
    for fmu in FMUS + FMI3_FMUS:
        fmi = _fmi(fmu)
        folder = work / (f"fmi3-{fmu.stem}" if fmi == 3 else fmu.stem)
        with zipfile.ZipFile(fmu) as archive:
            archive.extractall(folder)
        md = read_model_description(str(folder), validate=False)
        dll = _dll(folder, fmi, md.coSimulation.modelIdentifier)
        assert dll.is_file(), f"{fmu} has no {dll.parent.name} DLL: rebuild it (python build.py)"
        cases += _cases(fmu, folder)
    (work / "cases.txt").write_text(_cases_file(cases))
    host = work / "fmi_win_host.exe"
    headers = Path(build._fmi_headers())
    subprocess.run(
        [compiler, "-std=gnu11", "-O2", "-Wall", "-Wextra", "-Werror"]
        + ["-D__USE_MINGW_ANSI_STDIO=1", f"-I{headers}", str(HOST_SOURCE), "-o", str(host)],
        check=True,
        capture_output=True,
        text=True,
    )
    prefix = _wine_prefix(work)
    env = {
        **os.environ,
        "WINEPREFIX": str(prefix),
        "WINEDEBUG": "-all",
        "WINEDLLOVERRIDES": "mscoree,mshtml=",  # no Mono or Gecko installer at prefix creation
    }
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(name, None)
    with _locked(prefix.parent / "wine64-prefix.lock"):
        start = time.perf_counter()
        done = subprocess.run(
            [wine, _windows_path(host), _windows_path(work / "cases.txt")],
            cwd=work,
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        seconds = time.perf_counter() - start
    assert done.returncode == 0, (done.returncode, done.stderr[-3000:])
    answers = _parse(done.stdout)
    assert sorted(answers) == sorted(c.label for c in cases), done.stderr[-3000:]
    return WineRun(answers, {c.label: c for c in cases}, seconds)


def _compare(wine: Answer, linux: Answer, case: Case) -> dict[str, float]:
    """Largest absolute difference per output, after checking what must be equal."""
    assert wine.status == linux.status, case.label
    assert wine.log == linux.log, case.label
    assert wine.time == linux.time, case.label
    shape = (len(linux.time), len(case.outputs))
    a, b = (np.array(x.rows, dtype=float).reshape(-1, shape[1]) for x in (wine, linux))
    assert a.shape == b.shape == shape, case.label
    if not shape[0]:
        return dict.fromkeys(case.outputs, 0.0)
    scale = np.maximum(np.max(np.abs(b), axis=0), 1.0)
    gap = np.max(np.abs(a - b), axis=0)
    relative = gap / scale
    worst = int(np.argmax(relative))
    assert relative[worst] <= RELATIVE_TOLERANCE, (case.label, case.outputs[worst], gap[worst])
    return dict(zip(case.outputs, gap))


@pytest.mark.parametrize("fmu", FMU_PARAMS)
def test_the_win64_dll_under_wine_gives_what_linux64_gives(wine_run, fmu):
    """The reference case: every output at every step, the log and the statuses."""
    case = wine_run.cases[f"{fmu.stem}:reference"]
    wine, linux = wine_run.answers[case.label], run_linux64(case)
    assert linux.status == ("done", case.steps, 0), linux.log
    gaps = _compare(wine, linux, case)
    rows = np.array(linux.rows)
    assert np.ptp(rows, axis=0).max() > 0, "the case moved nothing"  # a case that tests
    forces = [name for name in case.outputs if name.startswith("Fz_")]
    assert bool(forces) == (fmu.stem != "RoadProfile")
    print(f"{fmu.stem}: largest difference {max(gaps.values()):.3g}", end=" ")
    print(f"(forces {max((gaps[f] for f in forces), default=0.0):.3g} N)")


@pytest.mark.parametrize("fmu", FMU_PARAMS)
def test_bad_input_under_wine_gets_the_linux64_answer(wine_run, fmu):
    """A NaN road height is discarded (fmi2Discard, the step and the words of linux64); the
    road refuses a NaN speed as linux64 does."""
    label = f"{fmu.stem}:nan speed" if fmu.stem == "RoadProfile" else f"{fmu.stem}:nan road"
    case = wine_run.cases[label]
    wine, linux = wine_run.answers[label], run_linux64(case)
    _compare(wine, linux, case)
    assert linux.status[0] != "done" and linux.log, linux
    if fmu.stem != "RoadProfile":
        assert linux.status == ("fmi2DoStep", 1000, DISCARD)
        assert "not a road height" in linux.log[-1][2]


def test_one_wine_process_runs_every_fmu_quickly(wine_run):
    """Start-up included (the prefix created once per machine: several seconds more then)."""
    print(f"wine ran {len(wine_run.cases)} cases in {wine_run.seconds:.2f} s")
    assert {c.fmu for c in wine_run.cases.values()} == set(FMUS) | set(FMI3_FMUS)
    assert wine_run.seconds < 120


def _fmi3_build(fmu: Path | None) -> Path:
    if fmu is None:
        pytest.fail("build/fmi3 holds no FMI 3.0 build: run `python build.py` (make test does)")
    return fmu


@pytest.mark.parametrize("fmu", FMI3_PARAMS)
def test_the_fmi3_x86_64_windows_dll_under_wine_gives_what_x86_64_linux_gives(wine_run, fmu):
    """The FMI 3.0 build's reference case, through the host's FMI 3.0 calls under wine and
    fmpy's FMU3Slave on linux: every output at every step, the log and the statuses."""
    case = wine_run.cases[_label(_fmi3_build(fmu), "reference")]
    wine, linux = wine_run.answers[case.label], run_linux64(case)
    assert linux.status == ("done", case.steps, 0), linux.log
    gaps = _compare(wine, linux, case)
    assert np.ptp(np.array(linux.rows), axis=0).max() > 0, "the case moved nothing"
    forces = [name for name in case.outputs if name.startswith("Fz_")]
    assert bool(forces) == (fmu.stem != "RoadProfile")
    print(f"fmi3/{fmu.stem}: largest difference {max(gaps.values()):.3g}", end=" ")
    print(f"(forces {max((gaps[f] for f in forces), default=0.0):.3g} N)")


@pytest.mark.parametrize("fmu", FMI3_PARAMS)
def test_fmi3_bad_input_under_wine_gets_the_x86_64_linux_answer(wine_run, fmu):
    """A NaN road height is discarded by fmi3DoStep (the step and the words of linux); the road
    refuses a NaN speed as it does on linux."""
    fmu = _fmi3_build(fmu)
    label = _label(fmu, "nan speed" if fmu.stem == "RoadProfile" else "nan road")
    case = wine_run.cases[label]
    wine, linux = wine_run.answers[label], run_linux64(case)
    _compare(wine, linux, case)
    assert linux.status[0] != "done" and linux.log, linux
    if fmu.stem != "RoadProfile":
        assert linux.status == ("fmi3DoStep", 1000, DISCARD)
        assert "not a road height" in linux.log[-1][2]
