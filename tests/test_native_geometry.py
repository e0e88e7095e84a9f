"""The road geometry inputs of the native vehicles (road_crossfall, road_curvature;
fmu_src/native, vehicle_fmi/road_geometry.py): the same variables as the pythonfmu twins', every
output within 1e-9 of the twin's on roads with geometry (a crossfall ramp, a curve entry with
its superelevation, a steady curve at the balance speed, lift-off, a CoG ahead of the first axle,
steps of changing length), a constant road_crossfall equal to the crossfall parameter, the same
statuses and words for geometry that is no geometry, and with zero geometry every output bit for
bit that of the native build before the geometry inputs existed (commit BEFORE)."""

from __future__ import annotations

import importlib.util
import math
import re
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from helpers import SPEED_80, STEP_80, HandDriven

import build
from harness.road.generator import RoadSpec, generate
from harness.vehicles.fmu_runner import FmuRunner

OK, DISCARD, ERROR = 0, 2, 3
G = 9.81
#: The commit before the geometry inputs (972c1e4^): its native FMUs are the reference for zero
#: geometry. Its build reproduces the native FMUs of that time byte for byte.
BEFORE = "8eb6af34c71a64f361d92af5e2cd09329ad2af39"
#: pythonfmu vehicle -> its native build
TWINS = {
    "Truck9DoF": "Truck9DoFNative",
    "TractorSemitrailer": "TractorSemitrailerNative",
    "Tractor4x2Semitrailer": "Tractor4x2SemitrailerNative",
    "QuarterCar": "QuarterCarNative",
    "PitchPlane": "PitchPlaneNative",
}
MULTIAXLE = ("TractorSemitrailer", "Tractor4x2Semitrailer")
#: the native builds that commit BEFORE has (QuarterCar's and PitchPlane's came later)
BEFORE_NATIVES = ("Truck9DoFNative", "TractorSemitrailerNative", "Tractor4x2SemitrailerNative")
#: the generated header of each native build
HEADERS = {"Truck9DoFNative": "truck9dof_model.h"}


@pytest.fixture(scope="module")
def fmus(vehicle_fmus, native_fmus) -> dict[str, Path]:
    """Every twin, built from this checkout (once per session)."""
    return {**{n: vehicle_fmus[n] for n in TWINS}, **{n: native_fmus[n] for n in TWINS.values()}}


@pytest.fixture(scope="module")
def runners(fmus) -> dict[str, FmuRunner]:
    return {name: FmuRunner(path) for name, path in fmus.items()}


@pytest.fixture(scope="module")
def before(tmp_path_factory) -> dict[str, Path]:
    """The native FMUs built from commit BEFORE (git archive: the checkout is not touched)."""
    git = shutil.which("git")
    if git is None:
        pytest.skip("git is not installed: no build of the native FMUs before the geometry inputs")
    done = subprocess.run(
        [git, "-C", str(build.ROOT), "archive", BEFORE], capture_output=True, timeout=120
    )
    if done.returncode != 0:
        pytest.skip(f"commit {BEFORE[:12]} is not in this clone: {done.stderr.decode()[-300:]}")
    tree = tmp_path_factory.mktemp("before")
    subprocess.run(["tar", "-x", "-C", str(tree)], input=done.stdout, check=True, timeout=120)
    out = tree / "out"
    done = subprocess.run(
        [sys.executable, "build.py", "--dest", str(out), *BEFORE_NATIVES],
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return {name: out / f"{name}.fmu" for name in BEFORE_NATIVES}


def rough_road(length_m: float = 300.0, spacing_m: float = 0.01, iri: float = 2.0, seed: int = 3):
    profile = generate(RoadSpec(iri=iri, seed=seed, length_m=length_m, spacing_m=spacing_m))
    return profile.left, profile.right


def assert_equal(python, native, wheels) -> float:
    """Every output of the native run within 1e-9 of the twin's: wheel forces relative to each
    wheel's static load, the others to their largest magnitude. The largest relative gap."""
    assert list(native) == list(python)
    gap = 0.0
    for name, values in python.items():
        difference = float(np.max(np.abs(native[name] - values)))
        scale = abs(values[0]) if name in wheels else float(np.max(np.abs(values)))
        assert difference <= 1e-9 * scale, (name, difference, scale)
        gap = max(gap, difference / scale if scale else 0.0)
    return gap


def compare(runners, vehicle, left, right, step_s, speed, crossfall, geometry, set_up=None):
    """Drive both twins the same way; the twin's outputs, after checking the native's."""
    python, native = runners[vehicle], runners[TWINS[vehicle]]
    runs = [
        runner.drive(
            left, right, step_s, speed, crossfall, set_up, runner.output_names, geometry
        ).outputs
        for runner in (python, native)
    ]
    assert_equal(*runs, python.layout.force_outputs)
    return runs[0]


# ----- the FMI face ------------------------------------------------------------------------------
@pytest.mark.parametrize("vehicle", TWINS)
def test_the_geometry_inputs_are_the_twins(fmus, vehicle):
    """Names, value references, causality, units, start values and descriptions: every variable
    of the native build is its twin's, the geometry inputs after all the others."""
    python, native = (read_model_description(str(fmus[n])) for n in (vehicle, TWINS[vehicle]))

    def face(md):
        return [
            (v.name, v.valueReference, v.causality, v.variability, v.start, v.unit, v.description)
            for v in md.modelVariables
        ]

    assert face(native) == face(python)
    inputs = [v for v in native.modelVariables if v.causality == "input"]
    assert [(v.name, v.unit) for v in inputs[2:]] == [
        ("road_crossfall", "1"),
        ("road_curvature", "1/m"),
    ]
    assert min(v.valueReference for v in inputs[2:]) > max(
        v.valueReference for v in native.modelVariables if v.causality != "input"
    )


# ----- zero geometry: bit for bit the build before ------------------------------------------------
ZERO_CASES = {
    "IRI 4, 3 % crossfall, one sample a step": (4.0, 0.03, STEP_80, None),
    "IRI 4, 1 ms": (4.0, 0.0, 1e-3, None),
    "lift-off on a bump, 1 ms": (0.5, 0.05, 1e-3, "bump"),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", ZERO_CASES)
@pytest.mark.parametrize("vehicle", BEFORE_NATIVES)
def test_zero_geometry_is_bit_for_bit_the_build_before_the_inputs(fmus, before, vehicle, case):
    """With no geometry inputs set, and with both set to 0 at every step: every output of every
    step equal, bit for bit, to the native build of commit BEFORE."""
    iri, crossfall, step_s, kind = ZERO_CASES[case]
    left, right = rough_road(120.0, SPEED_80 * step_s, iri)
    if kind == "bump":
        left = left + np.where((np.arange(left.size) > 40) & (np.arange(left.size) < 55), 0.15, 0)
    old, new = FmuRunner(before[vehicle]), FmuRunner(fmus[vehicle])
    zero = (np.zeros(left.size), np.zeros(left.size))
    reference = old.drive(left, right, step_s, SPEED_80, crossfall, None, old.output_names)
    for geometry in (None, zero):
        run = new.drive(left, right, step_s, SPEED_80, crossfall, None, new.output_names, geometry)
        assert list(run.outputs) == list(reference.outputs)
        for name, values in reference.outputs.items():
            assert np.array_equal(run.outputs[name], values), (name, geometry is None)
    if kind == "bump":
        assert reference.outputs["liftoff_time"][-1] > 0.0


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", BEFORE_NATIVES)
def test_the_generated_model_is_the_one_before_with_the_geometry_added(fmus, before, vehicle):
    """Every generated function of the build before is in the new header unchanged (the geometry
    is functions of its own), and the new header adds only the geometry."""
    header = HEADERS.get(vehicle, "multiaxle_model.h")
    texts = []
    for fmu in (before[vehicle], fmus[vehicle]):
        with zipfile.ZipFile(fmu) as archive:
            texts.append(archive.read(f"sources/{header}").decode())
    old, new = texts
    functions = re.findall(r"^static void model_\w+\(.*?^}$", old, re.MULTILINE | re.DOTALL)
    assert len(functions) == (1 if vehicle == "Truck9DoFNative" else 4)
    for function in functions:
        assert function in new

    def names(text: str) -> set[str]:
        return set(re.findall(r"^static void (model_\w+)\(", text, re.MULTILINE))

    added = {"model_geometry"} | ({"model_stations"} if vehicle != "Truck9DoFNative" else set())
    assert names(new) - names(old) == added


# ----- against the pythonfmu twins ---------------------------------------------------------------
@pytest.mark.parametrize("step_s", [STEP_80, 1e-3], ids=["one sample a step", "1 ms"])
@pytest.mark.parametrize("vehicle", TWINS)
def test_a_crossfall_ramp_of_2_to_6_percent_over_100_m(runners, vehicle, step_s):
    spacing = SPEED_80 * step_s
    left, right = rough_road(300.0, spacing)
    x = np.arange(left.size) * spacing
    geometry = (np.interp(x, [100.0, 200.0], [0.0, 0.04]), np.zeros(x.size))
    outputs = compare(runners, vehicle, left, right, step_s, SPEED_80, 0.02, geometry)
    low = outputs[runners[vehicle].layout.force_outputs[0]][1:]  # first axle, left, after step k
    assert np.mean(low[x > 250.0]) > np.mean(low[x < 90.0]) + 500.0  # more on it at 6 %


@pytest.mark.parametrize("step_s", [STEP_80, 1e-3], ids=["one sample a step", "1 ms"])
@pytest.mark.parametrize("vehicle", TWINS)
def test_a_curve_entry_with_its_superelevation(runners, vehicle, step_s):
    """Curvature 0 -> 1/200 m over a 60 m spiral, the crossfall 2 % -> 6 % with it."""
    spacing = SPEED_80 * step_s
    left, right = rough_road(200.0, spacing, seed=5)
    x = np.arange(left.size) * spacing
    spiral = ([50.0, 110.0], [0.0, 1.0])
    share = np.interp(x, *spiral)
    geometry = (0.04 * share, share / 200.0)
    compare(runners, vehicle, left, right, step_s, SPEED_80, 0.02, geometry)


@pytest.mark.parametrize("vehicle", TWINS)
def test_a_steady_curve_at_the_balance_speed(runners, vehicle):
    """5 % superelevation on a 250 m radius at sqrt(g e R): the curvature is there from the
    start (the geometry active from the initial state), the load transfer that of a level
    road."""
    crossfall, radius = 0.05, 250.0
    speed = math.sqrt(G * crossfall * radius)
    step_s = 0.01 / speed
    left, right = rough_road(100.0, 0.01, seed=7)
    geometry = (np.zeros(left.size), np.full(left.size, 1.0 / radius))
    outputs = compare(runners, vehicle, left, right, step_s, speed, crossfall, geometry)
    forces = runners[vehicle].layout.force_outputs
    weight = sum(outputs[f][0] for f in forces)
    transfer = sum(outputs[a][0] - outputs[b][0] for a, b in zip(forces[::2], forces[1::2]))
    assert abs(transfer) < 1e-6 * weight  # at rest on it: no left-right difference


@pytest.mark.parametrize("step_s", [STEP_80, 1e-3], ids=["one sample a step", "1 ms"])
@pytest.mark.parametrize("vehicle", TWINS)
def test_through_lift_off_with_geometry(runners, vehicle, step_s):
    """A 15 cm bump on the left while the crossfall and the curvature change: the RK4 sub-steps
    run over the pieces between the heights' and the geometry's switch points."""
    n = int(1.2 / step_s)
    spacing = SPEED_80 * step_s
    x = np.arange(n) * spacing
    left = np.where((x > 1.0) & (x < 1.3), 0.15, 0.0)
    geometry = (np.interp(x, [0.0, 26.0], [0.0, -0.03]), np.interp(x, [0.5, 20.0], [0.0, 0.01]))
    outputs = compare(runners, vehicle, left, np.zeros(n), step_s, SPEED_80, 0.05, geometry)
    assert outputs["liftoff_time"][-1] > 0.01
    wheels = runners[vehicle].layout.force_outputs
    assert min(float(np.min(outputs[w])) for w in wheels) == 0.0  # a wheel left the road


@pytest.mark.parametrize("vehicle", MULTIAXLE)
def test_a_cog_ahead_of_the_first_axle_takes_the_first_axles_geometry(runners, vehicle):
    """The tractor's CoG 0.5 m ahead of the first axle: its station is clamped to the first axle
    (the FMU cannot look ahead), in the C as in VehicleEquations."""
    left, right = rough_road(120.0, 0.01, seed=9)
    x = np.arange(left.size) * 0.01
    share = np.interp(x, [20.0, 80.0], [0.0, 1.0])
    geometry = (0.03 * share, share / 300.0)
    compare(runners, vehicle, left, right, STEP_80, SPEED_80, 0.0, geometry, {"tractor_x": -0.5})


def drive_by_hand(fmu, set_up: dict, steps: list[float], inputs) -> tuple[list, list]:
    """Steps of the given lengths with inputs(k) set before step k; every output after each."""
    instance = HandDriven(fmu)
    names = [v.name for v in instance.md.modelVariables if v.causality == "output"]
    assert instance.initialise(**set_up, **inputs(0)) == OK
    rows, time_s = [instance.get(*names)], 0.0
    for k, step_s in enumerate(steps):
        instance.set(**inputs(k))
        assert instance.status("doStep", time_s, step_s) == OK, instance.log
        time_s += step_s
        rows.append(instance.get(*names))
    instance.free()
    return names, rows


@pytest.mark.parametrize("vehicle", TWINS)
def test_steps_of_changing_length(fmus, vehicle):
    """Short steps, then long ones, then short: a delayed station's window covers several of
    the earlier steps (more than two pieces), and the fast matrices change with the splits."""
    steps = [2e-4] * 400 + [3.1e-3] * 60 + [7e-4] * 200 + [4.3e-3] * 40
    times = np.cumsum([0.0, *steps])
    rng = np.random.default_rng(11)
    heights = np.cumsum(rng.normal(0.0, 0.002, (len(steps) + 1, 2)), axis=0)

    def inputs(k: int) -> dict:
        share = min(1.0, times[k] / 0.6)
        return {
            "road_left": heights[k, 0],
            "road_right": heights[k, 1],
            "road_crossfall": 0.03 * share,
            "road_curvature": share / 150.0,
        }

    runs = [
        drive_by_hand(fmus[n], {"crossfall": 0.01}, steps, inputs)
        for n in (vehicle, TWINS[vehicle])
    ]
    (names, python), (_, native) = runs
    python, native = np.array(python), np.array(native)
    wheels = [n for n in names if re.fullmatch(r"Fz_\w+", n)]
    assert_equal(dict(zip(names, python.T)), dict(zip(names, native.T)), wheels)


# ----- a constant road_crossfall is the crossfall parameter ---------------------------------------
@pytest.mark.parametrize("parameter, road", [(0.0, 0.04), (0.01, 0.03), (0.06, -0.02)])
@pytest.mark.parametrize("vehicle", TWINS.values())
def test_a_constant_road_crossfall_is_the_crossfall_parameter(runners, vehicle, parameter, road):
    """The initial road_crossfall is folded into the crossfall the model is built for."""
    runner = runners[vehicle]
    left, right = rough_road(60.0, 0.01, iri=4.0, seed=1)
    by_parameter = runner.drive(
        left, right, STEP_80, SPEED_80, parameter + road, None, runner.output_names
    )
    geometry = (np.full(left.size, road), np.zeros(left.size))
    by_input = runner.drive(
        left, right, STEP_80, SPEED_80, parameter, None, runner.output_names, geometry
    )
    for name, values in by_parameter.outputs.items():
        np.testing.assert_allclose(
            by_input.outputs[name], values, rtol=1e-12, atol=1e-12 * np.max(np.abs(values))
        )


# ----- geometry that is no geometry --------------------------------------------------------------
NAN, INF = math.nan, math.inf
#: (label, set-up before leaving initialisation, geometry set before the first step)
BAD_GEOMETRY = [
    ("road_crossfall NaN in a step", {}, {"road_crossfall": NAN}),
    ("road_crossfall inf in a step", {}, {"road_crossfall": INF}),
    ("crossfall and parameter beyond 15 %", {"crossfall": 0.05}, {"road_crossfall": 0.12}),
    (
        "below -15 % from a start on a crossfall",
        {"road_crossfall": -0.1},
        {"road_crossfall": -0.16},
    ),
    ("road_curvature 0.2 1/m in a step", {}, {"road_curvature": 0.2}),
    ("road_curvature -inf in a step", {}, {"road_curvature": -INF}),
    ("road_curvature NaN in a step", {}, {"road_curvature": NAN}),
    ("initial road_crossfall NaN", {"road_crossfall": NAN}, None),
    (
        "initial crossfall beyond with the parameter",
        {"crossfall": 0.05, "road_crossfall": 0.12},
        None,
    ),
    ("initial road_curvature 0.5 1/m", {"road_curvature": 0.5}, None),
    ("the parameter NaN", {"crossfall": NAN}, None),
    ("the parameter NaN with a road_crossfall", {"crossfall": NAN, "road_crossfall": 0.01}, None),
    ("cannot stand in the initial curve", {"road_curvature": 0.1}, None),
    ("the parameter beyond, the sum inside", {"crossfall": 0.2, "road_crossfall": -0.1}, None),
    (
        "the parameter beyond, then a road_crossfall of 0 in a step",
        {"crossfall": 0.2, "road_crossfall": -0.1},
        {"road_crossfall": 0.0},
    ),
    (
        "the limits themselves",
        {"speed": 5.0, "road_crossfall": 0.15, "road_curvature": 0.1},
        None,
    ),
]


@pytest.mark.parametrize("label, set_up, in_step", BAD_GEOMETRY, ids=[c[0] for c in BAD_GEOMETRY])
@pytest.mark.parametrize("vehicle", TWINS)
def test_the_same_answers_to_bad_geometry(fmus, vehicle, label, set_up, in_step):
    """Statuses and words of the twin: fmi2Error at set-up, fmi2Discard in a step (the outputs
    as before it), then the step retried with good geometry, and the outputs after it."""
    answers = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        names = ["liftoff_time", *FmuRunner(fmu).layout.force_outputs]
        statuses = [instance.initialise(**set_up)]
        outputs = [instance.get(*names)] if statuses[0] == OK else []
        if in_step:
            instance.set(**in_step)
        statuses.append(instance.status("doStep", 0.0, 1e-3))
        instance.set(road_crossfall=set_up.get("road_crossfall", 0.0), road_curvature=0.0)
        statuses.append(instance.status("doStep", 0.0, 1e-3))
        if statuses[0] == OK:
            outputs.append(instance.get(*names))
        log = [line.replace(TWINS[vehicle], vehicle) for line in instance.log]
        answers.append((statuses, log, outputs))
        instance.free()
    (statuses, log, outputs), (native_statuses, native_log, native_outputs) = answers
    assert native_statuses == statuses, (label, log, native_log)
    assert native_log == log
    if statuses[0] == OK:
        np.testing.assert_allclose(native_outputs, outputs, rtol=1e-9)
    words = {
        "road_crossfall": "with the parameter crossfall = .* is not a crossfall the model takes",
        "road_curvature": "1/m is not a path curvature the model takes",
    }
    if in_step:  # the case tests what it says
        assert statuses[:2] == [OK, DISCARD]
        assert re.search(
            rf"at t = 0.0 s: {next(iter(in_step))} = .*{words[next(iter(in_step))]}", log[0]
        )
        assert log[0].endswith("step discarded, outputs hold their last values")
    elif "road_c" in label:
        assert re.search(r"fmi2ExitInitializationMode: ValueError: initial road_c", log[0]), log


@pytest.mark.parametrize("vehicle", TWINS)
def test_a_set_up_that_cannot_stand_names_the_crossfall_it_is_built_for(fmus, vehicle):
    """The initial road_crossfall folded into 'crossfall' is what the refusal names."""
    offset = "trailer_payload_e" if vehicle in MULTIAXLE else "eccentricity"
    set_up = {
        "crossfall": 0.05,
        "road_crossfall": 0.09,
        offset: 5.0 if offset != "eccentricity" else 0.9,
    }
    logs = []
    for fmu in (fmus[vehicle], fmus[TWINS[vehicle]]):
        instance = HandDriven(fmu)
        assert instance.initialise(**set_up) == ERROR
        logs.append([line.replace(TWINS[vehicle], vehicle) for line in instance.log])
        instance.free()
    assert logs[1] == logs[0]
    assert "cannot stand" in logs[0][0] and "'crossfall' (= 0.14)" in logs[0][0], logs[0]


# ----- memory -------------------------------------------------------------------------------------
HOST = textwrap.dedent("""\
/* A minimal FMI 2.0 host for valgrind: the native vehicle's life cycle with road geometry. */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
    fmi2String category, fmi2String message, ...)
{
    (void)env, (void)name, (void)category;
    printf("[%d] %s\\n", (int)status, message);
}

#define LOAD(f) f##TYPE *f = (f##TYPE *)dlsym(library, #f); if (f == NULL) return 2

int main(int argc, char **argv)
{
    if (argc != 7) return 2; /* library, GUID, value references of the four inputs */
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) return 2;
    const char *guid = argv[2];
    fmi2ValueReference inputs[4];
    for (int i = 0; i < 4; i++) inputs[i] = (fmi2ValueReference)atoi(argv[3 + i]);
    LOAD(fmi2Instantiate);
    LOAD(fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode);
    LOAD(fmi2SetReal);
    LOAD(fmi2DoStep);
    LOAD(fmi2Reset);
    LOAD(fmi2FreeInstance);
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c =
        fmi2Instantiate("vg", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (c == NULL) return 3;
    int discards = 0;
    for (int round = 0; round < 2; round++) {
        fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 1.0);
        fmi2EnterInitializationMode(c);
        double initial[4] = {0.0, 0.0, round ? 0.02 : 0.0, round ? 0.004 : 0.0};
        fmi2SetReal(c, inputs, 4, initial);
        if (fmi2ExitInitializationMode(c) != fmi2OK) return 4;
        double t = 0.0;
        for (int k = 0; k < 500; k++) {
            double h = k < 150 ? 2e-4 : (k < 250 ? 3.1e-3 : 7e-4);
            double bump = (k > 160 && k < 175) ? 0.15 : 0.0;
            double share = k < 100 ? 0.0 : fmin(1.0, (k - 100) / 200.0);
            double values[4] = {bump, 0.0, 0.03 * share, share / 150.0};
            if (k == 300) values[2] = NAN; /* discarded, then taken again */
            fmi2SetReal(c, inputs, 4, values);
            fmi2Status status = fmi2DoStep(c, t, h, fmi2True);
            if (status == fmi2Discard) {
                discards++;
                values[2] = 0.03 * share;
                fmi2SetReal(c, inputs, 4, values);
                status = fmi2DoStep(c, t, h, fmi2True);
            }
            if (status != fmi2OK) return 5;
            t += h;
        }
        fmi2Reset(c);
    }
    fmi2FreeInstance(c);
    dlclose(library);
    printf("done %d\\n", discards);
    return discards == 2 ? 0 : 6;
}
""")


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
@pytest.mark.parametrize("vehicle", TWINS.values())
def test_no_invalid_memory_access_or_leak_with_geometry(fmus, vehicle, tmp_path):
    """A C host (no Python) through two runs of the life cycle under valgrind: geometry from
    the start and switched on during the run, steps of changing length, lift-off, a discarded
    step taken again, fmi2Reset, fmi2FreeInstance; no invalid access, no definite leak."""
    with zipfile.ZipFile(fmus[vehicle]) as archive:
        archive.extractall(tmp_path / "fmu")
    md = read_model_description(str(tmp_path / "fmu" / "modelDescription.xml"))
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    (tmp_path / "host.c").write_text(HOST)
    done = subprocess.run(
        ["cc", "-std=gnu11", "-Wall", "-Wextra", "-Werror", f"-I{build._fmi_headers()}"]
        + [str(tmp_path / "host.c"), "-o", str(tmp_path / "host"), "-ldl", "-lm"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    library = tmp_path / "fmu" / "binaries" / "linux64" / f"{vehicle}.so"
    done = subprocess.run(
        ["valgrind", "--error-exitcode=9", "--leak-check=full", "--errors-for-leak-kinds=definite"]
        + ["-q", str(tmp_path / "host"), str(library), md.guid, *map(str, inputs)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert done.stdout.splitlines()[-1] == "done 2" and done.stderr == ""


# ----- the generator follows the Python model -----------------------------------------------------
def _generator():
    spec = importlib.util.spec_from_file_location("native_generate", build.NATIVE / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_truck_whose_python_geometry_changed_stops_the_generation(monkeypatch):
    generate = _generator()
    from truck9dof_lib.equations import TruckEquations

    p, blocks, geometry = generate.symbolic_blocks()
    generated = {
        "model_blocks": (blocks, generate._cse(e for _, e in generate.block_entries(blocks))),
        "model_geometry": (geometry, generate._cse(e for _, e in generate.block_entries(geometry))),
    }
    defaults = {spec.name: spec.default for spec in generate.PARAMETERS}
    generate.check_truck_against_python(generated, defaults)  # as it is: passes
    original = TruckEquations._geometry_inputs

    def changed(self):
        b, dz, dy = original(self)
        return b, dz, 1.01 * dy

    monkeypatch.setattr(TruckEquations, "_geometry_inputs", changed)
    with pytest.raises(ValueError, match="generated Dy_geo of Truck9DoF differs"):
        generate.check_truck_against_python(generated, defaults)


@pytest.mark.slow
def test_a_multiaxle_vehicle_whose_python_geometry_changed_stops_the_generation(monkeypatch):
    """Gq and the stations' clamp, each changed in VehicleEquations alone, stop generate.py."""
    generate = _generator()
    import TractorSemitrailer
    from multiaxle_lib.equations import VehicleEquations

    vehicle = TractorSemitrailer.FACE.vehicle
    stages = generate.SymbolicParts(vehicle)
    ahead = generate._cog_ahead(vehicle)
    generate.check_against_python(stages, vehicle, ahead)  # as it is: passes
    original = VehicleEquations.__init__

    def unclamped(self, parts, values):
        original(self, parts, values)
        first = parts.axles[0].x
        self.station_offsets_m = self.axle_offsets_m + tuple(b.x - first for b in parts.bodies)

    monkeypatch.setattr(VehicleEquations, "__init__", unclamped)
    generate.check_against_python(stages, vehicle, dict(vehicle.defaults))  # CoGs behind: same
    with pytest.raises(ValueError, match="generated station_offsets_m of TractorSemitrailer"):
        generate.check_against_python(stages, vehicle, ahead)

    def heavier(self, parts, values):
        original(self, parts, values)
        self.B_geo = 1.001 * self.B_geo

    monkeypatch.setattr(VehicleEquations, "__init__", heavier)
    with pytest.raises(ValueError, match="generated B_geo of TractorSemitrailer differs"):
        generate.check_against_python(stages, vehicle, dict(vehicle.defaults))


def test_a_mechanical_model_whose_python_changed_stops_the_generation(monkeypatch):
    """PitchPlane's static loads, or its composition's geometry mixing, each changed in the
    Python alone, stop generate_mechanical.py (its matrices are generated from the Python)."""
    spec = importlib.util.spec_from_file_location(
        "native_generate_mechanical", build.NATIVE / "generate_mechanical.py"
    )
    generate = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generate)
    import pitchplane_lib.model as pitch_plane

    stages = generate.MechanicalStages("PitchPlane")
    truck_loads = generate._disturbed(stages.specs)
    rigid_loads = dict(truck_loads, static_loads=2.0)  # a closed-form source
    response = generate.static_load_response

    def lighter(values, specs):
        loads, per_geometry = response(values, specs)
        return 0.999 * loads, per_geometry

    for values in (truck_loads, rigid_loads):
        generate.check_against_python(stages, values)  # as it is: passes
        monkeypatch.setattr(generate, "static_load_response", lighter)
        with pytest.raises(ValueError, match="generated loads of PitchPlane differs"):
            generate.check_against_python(stages, values)
        monkeypatch.undo()
    values = truck_loads
    composition = pitch_plane.mechanical_model

    def mixed_otherwise(*arguments):
        model = composition(*arguments)
        model.B_geo = 1.001 * model.B_geo
        return model

    monkeypatch.setattr(pitch_plane, "mechanical_model", mixed_otherwise)
    with pytest.raises(ValueError, match="generated B_geo of PitchPlane differs"):
        generate.check_against_python(stages, values)
