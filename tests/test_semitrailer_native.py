"""TractorSemitrailerNative and Tractor4x2SemitrailerNative: the N-axle vehicles without Python
(fmu_src/native/multiaxle_native.c, C generated from multiaxle_lib by generate.py). Equal to
their pythonfmu twins within 1e-9 of the static load on an IRI 4 road (0 and 5 % crossfall,
eccentric payload, two communication steps) and through lift-off, the same statuses and words
for bad input, the same FMI face, no Python in the binary, the same forces in C++ hosts (the ecos
command line, libcosim) with no Python around, and shipped sources that compile on their own."""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from helpers import STEP_80, HandDriven, run_harness

import build
from harness.road.generator import RoadSpec, generate
from harness.vehicles.fmu_runner import FmuRunner

OK, DISCARD, ERROR = 0, 2, 3
#: pythonfmu vehicle -> its native build
TWINS = {
    "TractorSemitrailer": "TractorSemitrailerNative",
    "Tractor4x2Semitrailer": "Tractor4x2SemitrailerNative",
}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """Both twins of both vehicles, built from this checkout."""
    dest = tmp_path_factory.mktemp("semitrailer_native")
    built = {}
    for python, native in TWINS.items():
        built[python] = build.build(python, build.fmu_sources()[python], dest)
        built[native] = build.build_native(native, dest)
    return built


@pytest.fixture(scope="module")
def runners(fmus) -> dict[str, FmuRunner]:
    return {name: FmuRunner(path) for name, path in fmus.items()}


@pytest.fixture(scope="module")
def iri4():
    return generate(RoadSpec(iri=4.0, seed=2, length_m=120.0))


def wheel_names(runner: FmuRunner) -> list[str]:
    return [n for n in runner.output_names if re.fullmatch(r"Fz_\d+[lr]", n)]


def assert_equal(python: dict, native: dict, wheels: list[str]) -> float:
    """Every output of the native run within 1e-9 of the pythonfmu run's: the wheel forces
    relative to each wheel's static load, the other outputs to their largest magnitude. The
    largest wheel-force difference relative to the static load."""
    assert list(native) == list(python)
    gap = 0.0
    for name, values in python.items():
        difference = float(np.max(np.abs(native[name] - values)))
        scale = abs(values[0]) if name in wheels else float(np.max(np.abs(values)))
        assert difference <= 1e-9 * scale, (name, difference, scale)
        if name in wheels:
            gap = max(gap, difference / scale)
    return gap


@pytest.mark.parametrize("step_s", [STEP_80, 1e-3], ids=["one sample a step", "1 ms"])
@pytest.mark.parametrize("crossfall", [0.0, 0.05])
@pytest.mark.parametrize("vehicle", TWINS)
def test_equal_to_the_pythonfmu_twin_on_an_iri_4_road(runners, iri4, vehicle, crossfall, step_s):
    python, native = runners[vehicle], runners[TWINS[vehicle]]
    set_up = {"crossfall": crossfall, "trailer_payload_e": 0.15}  # eccentric payload
    a = python.run(iri4.left, iri4.right, step_s, set_up).outputs
    b = native.run(iri4.left, iri4.right, step_s, set_up).outputs
    assert_equal(a, b, wheel_names(python))
    assert np.ptp(a["Fz_1l"]) > 0.3 * a["Fz_1l"][0]  # a rough road: the forces do move


@pytest.mark.parametrize("step_s", [STEP_80, 1e-3], ids=["one sample a step", "1 ms"])
@pytest.mark.parametrize("vehicle", TWINS)
def test_equal_through_lift_off_on_a_large_bump(runners, vehicle, step_s):
    """At 1 ms the delayed axles switch inside every step: the RK4 sub-steps run over the pieces
    between all their switch points."""
    python, native = runners[vehicle], runners[TWINS[vehicle]]
    n = int(1.2 / step_s)
    left = np.zeros(n)
    left[int(0.045 / step_s) : int(0.0585 / step_s)] = 0.15  # 15 cm, 0.3 m long at 80 km/h
    set_up = {"crossfall": 0.05}
    a = python.run(left, np.zeros(n), step_s, set_up).outputs
    b = native.run(left, np.zeros(n), step_s, set_up).outputs
    assert a["liftoff_time"][-1] > 0.05
    assert min(float(np.min(a[w])) for w in wheel_names(python)) == 0.0  # a wheel left the road
    assert_equal(a, b, wheel_names(python))
    assert b["liftoff_time"][-1] == pytest.approx(a["liftoff_time"][-1], abs=1e-12)


def test_an_empty_trailer_takes_the_python_branch_for_a_payload_of_no_mass(runners, iri4):
    """combine() ignores a payload of 0 kg, its inertias included; so does the generated C."""
    python, native = runners["TractorSemitrailer"], runners["TractorSemitrailerNative"]
    set_up = {"trailer_payload_m": 0.0, "crossfall": 0.02}
    a = python.run(iri4.left[:2000], iri4.right[:2000], STEP_80, set_up).outputs
    b = native.run(iri4.left[:2000], iri4.right[:2000], STEP_80, set_up).outputs
    assert_equal(a, b, wheel_names(python))
    full = python.run(np.zeros(2), np.zeros(2), STEP_80, {"crossfall": 0.02}).outputs
    assert sum(full[w][0] - a[w][0] for w in wheel_names(python)) == pytest.approx(
        6400.0 * 9.81 * math.cos(math.atan(0.02)), rel=1e-9
    )


#: (label, set-up, road set before the first step, what the pythonfmu vehicle's log says)
BAD_CALLS = [
    ("negative mass", {"tractor_m": -1.0}, None, "parameter 'tractor_m' must be > 0 kg, got -1.0"),
    ("tyre of no stiffness", {"axle4_k_t": 0.0}, None, "'axle4_k_t' must be > 0 N/m"),
    ("crossfall 0.5", {"crossfall": 0.5}, None, "'crossfall' = 0.5 is beyond"),
    ("axles out of order", {"x_axle_3": 4.0}, None, "'x_axle_3' = 4.0 m must lie behind axle 2"),
    ("first axle not at 0", {"x_axle_1": 0.5}, None, "'x_axle_1' = 0.5 m must be 0"),
    ("roll centre below the wheels", {"axle2_h_rc": 0.3}, None, "must lie above the axle's"),
    (
        "three problems",
        {"crossfall": 0.5, "x_axle_3": 4.0, "axle2_h_rc": 0.3},
        None,
        "beyond .*; parameter 'x_axle_3' .*; parameter 'axle2_h_rc'",
    ),
    ("load sharing 1.5", {"group1_load_sharing": 1.5}, None, "'group1_load_sharing' = 1.5 1 is"),
    ("not finite", {"coupling_k_roll": math.nan}, None, "'coupling_k_roll' must be finite"),
    ("offset 1e300", {"trailer_payload_e": 1e300}, None, "outside -1000 to 1000 m"),
    (
        "rolls over",
        {"trailer_payload_m": 20000.0, "trailer_payload_h": 12.0},
        None,
        "eigenvalue test finds a growing mode",
    ),
    ("cannot stand", {"trailer_payload_e": 5.0}, None, "the set-up cannot stand: .* wheel Fz_"),
    (
        "cannot stand on the initial road",
        {"road_left": 0.5, "road_right": -0.5},
        None,
        r"the initial road \(0.5, -0.5\) m cannot stand",
    ),
    ("initial road NaN", {"road_left": math.nan}, None, "initial road_left = nan m is not a"),
    ("road NaN in a step", {}, ("road_left", math.nan), "road_left = nan, road_right = 0.0;"),
    ("road inf in a step", {}, ("road_right", math.inf), "road_right = inf; finite and"),
    ("road 1e300 in a step", {}, ("road_right", 1e300), r"road_right = 1e\+300;"),
    (
        "diverging lift-off",
        {"axle1_m": 10.0, "axle1_c": 1e6},
        ("road_left", -0.3),
        "Fz_1l = .* N after the step to t = 0.001 s is beyond",
    ),
]


@pytest.mark.parametrize("label, set_up, in_step, words", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_answers_to_bad_input(fmus, vehicle, label, set_up, in_step, words):
    """Status and message of every call are the pythonfmu twin's: a refused set-up, a road that
    is no height, a step that diverges, then a parameter set after initialisation and a step."""
    answers = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        statuses = [instance.initialise(**set_up)]
        if in_step:
            instance.set(**{in_step[0]: in_step[1]})
        statuses.append(instance.status("doStep", 0.0, 1e-3))
        statuses.append(instance.set(trailer_payload_h=2.5))
        statuses.append(instance.status("doStep", 1e-3, 1e-3))
        answers.append((statuses, instance.log))
        instance.free()
    (python_status, python_log), (native_status, native_log) = answers
    assert re.search(words, python_log[0]), python_log  # the case tests what it says
    assert native_status == python_status, (label, python_log, native_log)
    assert native_log == python_log


@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_answers_to_steps_that_are_no_step_and_to_a_fixed_parameter(fmus, vehicle):
    answers = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        statuses = [instance.initialise()]
        for step in (0.0, math.inf, math.nan, -1e-3, 20.0, 1e-3):
            statuses.append(instance.status("doStep", 0.0, step))
        statuses.append(instance.set(trailer_payload_h=2.5))
        statuses.append(instance.set(Fz_1l=1.0))
        statuses.append(instance.status("doStep", 1e-3, 1e-3))
        answers.append((statuses, instance.log, instance.get("Fz_1l", "liftoff_time")))
        instance.free()
    (statuses, log, forces), (native_statuses, native_log, native_forces) = answers
    assert statuses == [OK, ERROR, ERROR, ERROR, ERROR, DISCARD, OK, ERROR, ERROR, OK]
    assert native_statuses == statuses and native_log == log
    assert log[0].endswith("communication step must be a finite number > 0 s, got 0.0")
    assert "parameter 'trailer_payload_h' is fixed" in log[-2]
    assert native_forces == pytest.approx(forces, rel=1e-9)


@pytest.mark.parametrize("vehicle", TWINS)
def test_the_fmi_face_is_the_pythonfmu_twins_and_compliant(fmus, vehicle):
    python, native = (read_model_description(str(fmus[n])) for n in (vehicle, TWINS[vehicle]))

    def face(md):
        return [
            (v.name, v.valueReference, v.causality, v.variability, v.start, v.unit)
            for v in md.modelVariables
        ]

    assert face(native) == face(python)
    assert native.coSimulation.modelIdentifier == TWINS[vehicle]
    assert not native.coSimulation.needsExecutionTool
    assert validate_fmu(str(fmus[TWINS[vehicle]])) == []
    fmutool = shutil.which("fmutool") or str(Path(build.ROOT) / ".venv" / "bin" / "fmutool")
    done = subprocess.run(
        [fmutool, "-input", str(fmus[TWINS[vehicle]]), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0 and "compliant with FMI-2.0" in done.stdout + done.stderr


@pytest.mark.parametrize("vehicle", TWINS.values())
def test_the_binaries_need_no_python_and_the_sources_compile_on_their_own(fmus, vehicle, tmp_path):
    with zipfile.ZipFile(fmus[vehicle]) as archive:
        names = archive.namelist()
        archive.extractall(tmp_path)
    assert not [n for n in names if n.startswith("resources/")]  # no Python, no vehicle file
    binary = tmp_path / "binaries" / "linux64" / f"{vehicle}.so"
    undefined = subprocess.run(
        ["nm", "-D", "--undefined-only", str(binary)], capture_output=True, text=True, check=True
    ).stdout.split()
    assert not [s for s in undefined if s.startswith(("Py", "_Py"))]
    sources = tmp_path / "sources"
    assert (sources / "multiaxle_native.c").is_file()
    header = (sources / "multiaxle_model.h").read_text()
    assert "Generated by fmu_src/native/generate.py" in header
    # the sources' own build: tests/test_source_fmus.py
    if shutil.which(build.WINDOWS_COMPILER):  # built, not run (no Windows here)
        dll = tmp_path / "binaries" / "win64" / f"{vehicle}.dll"
        start = int.from_bytes(dll.read_bytes()[0x3C:0x40], "little")
        assert dll.read_bytes()[start : start + 6] == b"PE\0\0\x64\x86"  # x86-64 PE
        table = subprocess.run(
            [build.WINDOWS_COMPILER.replace("gcc", "objdump"), "-p", str(dll)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        defined = subprocess.run(
            ["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True, check=True
        ).stdout
        exported = {word for word in defined.split() if word.startswith("fmi2")}
        assert len(exported) == 34 and all(f"] {symbol}\n" in table for symbol in exported)
        imports = {line.split(":")[1].strip() for line in table.splitlines() if "DLL Name" in line}
        assert imports == {"KERNEL32.dll", "msvcrt.dll"}


@pytest.mark.slow
def test_the_build_is_reproducible(fmus, tmp_path):
    again = build.build_native("TractorSemitrailerNative", tmp_path)
    assert build.sha256(again) == build.sha256(fmus["TractorSemitrailerNative"])


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_forces_in_ecos_and_libcosim_without_python(fmus, road_fmu, vehicle, tmp_path):
    """The road FMU driving the native vehicle as an SSP system (`harness ssp`) in the ecos
    command line (a clean environment: no Python) and in libcosim, against the pythonfmu twin
    in the same system under fmpy."""
    from harness.toolchain import ssp_check
    from harness.toolchain.ssp import read_system

    packages = {}
    for name in (vehicle, TWINS[vehicle]):
        out = tmp_path / f"{name}.ssp"
        done = run_harness(
            "ssp", "--iri", "4", "--seed", "1", "--length", "40", "--speed", "80",
            "--crossfall", "5", "--fmu", fmus[name], "--road-fmu", road_fmu, "--out", out,
            timeout=120,
        )  # fmt: skip
        assert done.returncode == 0, done.stderr
        layout = FmuRunner(fmus[name]).layout
        packages[name] = dataclasses.replace(
            read_system(out), force_outputs=layout.force_outputs, labels=layout.labels
        )
    traces = {}
    with tempfile.TemporaryDirectory() as folder:
        traces["ecos"] = ssp_check.run_ecos(packages[TWINS[vehicle]], Path(folder))
        assert "LD_PRELOAD" not in ssp_check.ecos_environment(packages[TWINS[vehicle]])
    with tempfile.TemporaryDirectory() as folder:
        traces["libcosim"] = ssp_check.run_libcosim(packages[TWINS[vehicle]], Path(folder))
    with tempfile.TemporaryDirectory() as folder:
        python = ssp_check.run_fmpy(packages[vehicle], Path(folder))
    steps = min(len(python.time_s), *(len(t.time_s) for t in traces.values()))
    assert steps >= round(packages[vehicle].stop_time_s / packages[vehicle].step_s) - 2
    for host, trace in traces.items():
        np.testing.assert_allclose(trace.time_s[:steps], python.time_s[:steps], rtol=1e-9)
        for name, expected in python.forces.items():
            expected = expected[:steps]
            assert np.ptp(expected) > 1e3  # the road moves every wheel
            # ecos writes 6 decimals; libcosim hands out the doubles
            tolerance = 1e-6 if host == "ecos" else 1e-9 * float(np.max(expected))
            assert np.max(np.abs(trace.forces[name][:steps] - expected)) <= tolerance, (host, name)
