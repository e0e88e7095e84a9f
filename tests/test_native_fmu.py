"""Truck9DoFNative: the truck without Python. Equal to the pythonfmu Truck9DoF on every stored
reference case and through lift-off, the same answers to bad input, no Python symbol in its
binary, and a run in a C++ host (the ecos command-line tool) with no Python around.
QuarterCarNative and PitchPlaneNative (mechanical_native.c) stand the same comparisons with
their pythonfmu twins: every reference case, lift-off, any step, bad input."""

from __future__ import annotations

import json
import math
import os
import shutil
import stat
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from fmpy.validation import validate_fmu
from helpers import HandDriven, run_harness

import build
from harness.reference.traces import held_inputs, load_case, load_manifest
from harness.vehicles.contract import TYRE_FORCES
from harness.vehicles.fmu_runner import FmuRunner

OK, DISCARD, ERROR = 0, 2, 3
#: the two-axle pythonfmu vehicles -> their native builds
TWINS = {
    "Truck9DoF": "Truck9DoFNative",
    "QuarterCar": "QuarterCarNative",
    "PitchPlane": "PitchPlaneNative",
}


@pytest.fixture(scope="module")
def pair(truck_fmu, native_fmu):
    return FmuRunner(truck_fmu), FmuRunner(native_fmu)


@pytest.fixture(scope="module")
def fmus(vehicle_fmus, native_fmus) -> dict[str, Path]:
    """Every twin, built from this checkout (once per session)."""
    return {**{n: vehicle_fmus[n] for n in TWINS}, **{n: native_fmus[n] for n in TWINS.values()}}


@pytest.fixture(scope="module", params=list(TWINS))
def twin(request, fmus) -> tuple[str, FmuRunner, FmuRunner]:
    """(pythonfmu vehicle, its runner, its native build's runner), for each twin."""
    return request.param, FmuRunner(fmus[request.param]), FmuRunner(fmus[TWINS[request.param]])


def _relative_gap(a: dict, b: dict) -> float:
    """The largest tyre-force difference relative to the force (at least 1 kN)."""
    return max(
        float(np.max(np.abs(a[f] - b[f]) / np.maximum(np.abs(a[f]), 1e3))) for f in TYRE_FORCES
    )


@pytest.mark.slow
def test_equal_to_the_pythonfmu_twin_on_every_reference_case(twin):
    vehicle, python, native = twin
    manifest = load_manifest()
    lifted = 0
    for meta in manifest["cases"]:
        case = load_case(meta["name"], manifest=manifest)
        left, right, step = held_inputs(case)
        parameters = {k: case.parameters[k] for k in ("speed", "crossfall")}
        parameters.update(case.meta.get("overrides", {}))
        a = python.run(left, right, step, parameters).outputs
        b = native.run(left, right, step, parameters).outputs
        assert _relative_gap(a, b) < 1e-9, case.name
        assert b["liftoff_time"][-1] == pytest.approx(a["liftoff_time"][-1], abs=1e-12)
        lifted += a["liftoff_time"][-1] > 0
    # IRI 10 cases leave the road: lift-off is compared too
    assert lifted >= (2 if vehicle == "Truck9DoF" else 1)


def test_equal_through_lift_off_on_a_kerb(twin):
    _, python, native = twin
    left = np.where((np.arange(4000) > 500) & (np.arange(4000) < 530), 0.15, 0.0)
    a = python.run(left, np.zeros(4000), 4.5e-4, {"crossfall": 0.05}).outputs
    b = native.run(left, np.zeros(4000), 4.5e-4, {"crossfall": 0.05}).outputs
    assert a["liftoff_time"][-1] > 0.005
    assert _relative_gap(a, b) < 1e-9
    assert b["liftoff_time"][-1] == pytest.approx(a["liftoff_time"][-1], abs=1e-12)


@pytest.mark.parametrize("step_s", [2.5e-4, 1e-3, 3.7e-3])
def test_equal_at_any_communication_step(twin, step_s):
    _, python, native = twin
    rng = np.random.default_rng(4)
    left, right = rng.normal(0, 0.004, (2, 600))
    a = python.run(left, right, step_s, {"crossfall": 0.02, "eccentricity": 0.1}).outputs
    b = native.run(left, right, step_s, {"crossfall": 0.02, "eccentricity": 0.1}).outputs
    assert _relative_gap(a, b) < 1e-9


BAD_CALLS = [
    ("m_s negative", {"m_s": -1.0}, None),
    ("crossfall 20 %", {"crossfall": 0.2}, None),
    ("roll-unstable", {"h_s": 5.0, "k_f": 1e3}, None),
    ("cannot stand", {"eccentricity": 0.9}, None),
    ("NaN initial road", {"road_left": math.nan}, None),
    ("NaN road in a step", {}, ("road_left", math.nan)),
    ("absurd road in a step", {}, ("road_right", 1e300)),
    ("damper 1e300", {"c_f": 1e300}, None),
    ("spring 1e-300", {"k_f": 1e-300}, None),
    ("tyre 1e15", {"k_t_f": 1e15}, None),
    ("load offset 1e300", {"eccentricity": 1e300}, None),
    ("pitches over", {"a": 0.3, "b": 0.3}, None),
    ("diverging lift-off", {"m_uf": 10.0, "c_f": 1e6}, ("road_left", -0.3)),
]


@pytest.mark.parametrize("label, set_up, in_step", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_answers_to_bad_input(fmus, vehicle, label, set_up, in_step):
    """Status and message of every call are those of the pythonfmu twin."""
    answers = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        truck = HandDriven(fmu)
        statuses = [truck.initialise(**set_up)]
        if in_step:
            truck.set(**{in_step[0]: in_step[1]})
        statuses.append(truck.status("doStep", 0.0, 1e-3))
        statuses.append(truck.set(speed=5.0))
        answers.append((statuses, [line.replace(TWINS[vehicle], vehicle) for line in truck.log]))
        truck.free()
    (python_status, python_log), (native_status, native_log) = answers
    assert native_status == python_status, (label, python_log, native_log)
    assert native_log == python_log


@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_answers_to_an_output_set_and_an_unknown_value_reference(fmus, vehicle):
    answers = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        statuses = [instance.initialise(), instance.set(Fz_rl=1.0), instance.set(road_left=0.01)]
        statuses.append(instance.status("setReal", [9999], [0.0]))
        statuses.append(instance.status("doStep", 0.0, 1e-3))
        log = [line.replace(TWINS[vehicle], vehicle) for line in instance.log]
        answers.append((statuses, log, instance.get("Fz_fl", "Fz_rl", "liftoff_time")))
        instance.free()
    (statuses, log, forces), (native_statuses, native_log, native_forces) = answers
    assert statuses == [OK, ERROR, OK, ERROR, OK]
    assert "fmi2SetReal: ValueError: 'Fz_rl' is an output and cannot be set" in log[-2]
    assert log[-1].endswith("KeyError: 'no variable with value reference 9999'")
    assert native_statuses == statuses and native_log == log
    assert native_forces == pytest.approx(forces, rel=1e-9)


@pytest.mark.parametrize("vehicle", ["QuarterCar", "Truck9DoF"])
def test_the_same_answers_to_an_unknown_value_reference_read(fmus, vehicle):
    """Both faces word it as fmi2SetReal does."""
    logs = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        assert instance.initialise() == OK
        assert instance.status("getReal", [9999]) == ERROR
        logs.append(instance.log[-1].replace(TWINS[vehicle], vehicle))
        instance.free()
    assert logs[1] == logs[0]
    assert logs[0].endswith("fmi2GetReal: KeyError: 'no variable with value reference 9999'")


STEP_SIZES = textwrap.dedent("""
    import json, math, sys
    from helpers import HandDriven
    truck = HandDriven(sys.argv[1])
    statuses = [truck.initialise()]
    for step in (math.inf, math.nan, -math.inf, -1e-3, 0.0, 20.0, 10.0):
        statuses.append(truck.status("doStep", 0.0, step))
    print(json.dumps([statuses, truck.log, truck.get("Fz_fl")]))
    truck.free()
""")


def test_the_same_answers_to_a_step_size_that_is_no_step_and_no_numpy_warning(
    truck_fmu, native_fmu
):
    """A step of inf was fmi2Error in Python, with numpy RuntimeWarnings on the host's console,
    and fmi2Discard in C. FMI 2.0 requires a step > 0: one that is not a finite number > 0 is an
    invalid argument, fmi2Error (as the FMI reference FMUs answer), before numpy sees it; a step
    beyond 10 s is discarded (a master may take shorter ones); the instance goes on."""
    answers = []
    for fmu in (truck_fmu, native_fmu):
        done = subprocess.run(
            [sys.executable, "-c", STEP_SIZES, str(fmu)],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "PYTHONPATH": f"{build.ROOT}:{build.ROOT / 'tests'}"},
        )
        assert done.returncode == 0 and done.stderr == "", done.stderr[-2000:]
        statuses, log, force = json.loads(done.stdout)
        assert statuses == [OK, ERROR, ERROR, ERROR, ERROR, ERROR, DISCARD, OK]
        assert math.isfinite(force[0])
        answers.append([line.replace("Truck9DoFNative", "Truck9DoF") for line in log])
    assert answers[0] == answers[1]
    assert answers[0][0].endswith("communication step must be a finite number > 0 s, got inf")
    assert "longer than the 10 s this FMU takes at once" in answers[0][-1]


def test_static_loads_in_initialisation_mode_and_a_usable_instance_after_errors(native_fmu):
    truck = HandDriven(native_fmu)
    truck.fmu.setupExperiment(startTime=0.0)
    truck.fmu.enterInitializationMode()
    truck.set(crossfall=0.02)
    assert truck.get(*TYRE_FORCES) == pytest.approx([32077, 29142, 41579, 36535], abs=1)
    assert truck.status("exitInitializationMode") == OK
    assert truck.set(crossfall=0.05) == ERROR and "is fixed" in truck.log[-1]
    assert truck.set(Fz_fl=1.0) == ERROR
    for k in range(5):
        assert truck.status("doStep", k * 1e-3, 1e-3) == OK
    assert truck.status("reset") == OK
    truck.free()


def test_compliant_with_fmi_2(native_fmu):
    assert validate_fmu(str(native_fmu)) == []
    fmutool = shutil.which("fmutool") or str(Path(build.ROOT) / ".venv" / "bin" / "fmutool")
    done = subprocess.run(
        [fmutool, "-input", str(native_fmu), "-check"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0 and "compliant with FMI-2.0" in done.stdout + done.stderr


def test_the_binary_needs_no_python(native_fmu, tmp_path):
    with zipfile.ZipFile(native_fmu) as archive:
        archive.extract("binaries/linux64/Truck9DoFNative.so", tmp_path)
        names = archive.namelist()
    binary = tmp_path / "binaries" / "linux64" / "Truck9DoFNative.so"
    undefined = subprocess.run(
        ["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True, check=True
    ).stdout.split()
    assert not [s for s in undefined if s.startswith(("Py", "_Py"))]
    needed = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True).stdout
    assert "libpython" not in needed
    assert not [n for n in names if n.startswith("resources/")]  # no Python sources shipped
    assert {"sources/truck9dof_native.c", "sources/truck9dof_model.h"} <= set(names)


@pytest.mark.parametrize("which", ["truck", "road"])
def test_the_win64_dll_exports_what_the_linux_binary_does_and_needs_only_the_c_runtime(
    native_fmu, road_fmu, tmp_path, which
):
    """make installs the MinGW cross compiler; the DLL is built, not run (no Windows here)."""
    fmu, name = (native_fmu, "Truck9DoFNative") if which == "truck" else (road_fmu, "RoadProfile")
    assert shutil.which(build.WINDOWS_COMPILER), "make installs gcc-mingw-w64-x86-64-win32"
    with zipfile.ZipFile(fmu) as archive:
        dll = archive.read(f"binaries/win64/{name}.dll")
        archive.extract(f"binaries/linux64/{name}.so", tmp_path)
    header = int.from_bytes(dll[0x3C:0x40], "little")
    assert dll[:2] == b"MZ" and dll[header : header + 6] == b"PE\0\0\x64\x86"  # x86-64 PE
    (tmp_path / "x.dll").write_bytes(dll)
    objdump = build.WINDOWS_COMPILER.replace("gcc", "objdump")
    table = subprocess.run(
        [objdump, "-p", str(tmp_path / "x.dll")], capture_output=True, text=True, check=True
    ).stdout
    linux = subprocess.run(
        ["nm", "-D", "--defined-only", str(tmp_path / "binaries" / "linux64" / f"{name}.so")],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    exported = {word for word in linux.split() if word.startswith("fmi2")}
    assert len(exported) == 34 and all(f"] {symbol}\n" in table for symbol in exported)
    imports = {line.split(":")[1].strip() for line in table.splitlines() if "DLL Name" in line}
    assert imports == {"KERNEL32.dll", "msvcrt.dll"}


def test_the_build_is_reproducible_and_the_generated_c_follows_the_equations(native_fmu, tmp_path):
    again = build.build_native("Truck9DoFNative", tmp_path)
    assert build.sha256(again) == build.sha256(native_fmu)
    with zipfile.ZipFile(native_fmu) as archive:
        header = archive.read("sources/truck9dof_model.h").decode()
    assert "Generated by fmu_src/native/generate.py" in header
    assert '{"k_arb_f", 0.0, "N.m/rad", 0, 1, 0, NULL}' in header  # the parameter table


def _ecos(tmp_path: Path) -> Path:
    """The ecos command-line tool of the ecospy wheel (a dev dependency), made executable."""
    ecospy = pytest.importorskip("ecospy")
    source = Path(ecospy.__file__).parent / "binaries" / "ecos"
    target = tmp_path / "ecos"
    shutil.copy(source, target)
    target.chmod(target.stat().st_mode | stat.S_IXUSR)
    return target


@pytest.mark.slow
def test_runs_in_the_ecos_command_line_tool_without_python(native_fmu, pair, tmp_path):
    ecos = _ecos(tmp_path)
    clean = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}  # no LD_PRELOAD, no PYTHON*
    assert not any(k.startswith(("PYTHON", "LD_")) for k in clean)
    done = subprocess.run(
        [str(ecos), "simulate", "--path", str(native_fmu), "--stepSize", "0.001"]
        + ["--stopTime", "0.5", "--noParallel"],
        cwd=tmp_path,
        env=clean,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    table = pd.read_csv(tmp_path / "Truck9DoFNative.csv", skipinitialspace=True)
    table.columns = [c.split("::")[-1].split("[")[0] for c in table.columns]
    expected = pair[1].run(np.zeros(500), np.zeros(500), 1e-3).outputs
    for name in TYRE_FORCES:
        assert table[name].iloc[-1] == pytest.approx(expected[name][-1], rel=1e-6)


@pytest.mark.slow
def test_validate_passes_with_it(native_fmu, tmp_path):
    """(reproduce --quick runs on it in tests/test_reproduce.py: the command's default.)"""
    done = run_harness("validate", "--fmu", native_fmu, "--out", tmp_path / "v", timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert os.environ.get("LD_PRELOAD") is None
