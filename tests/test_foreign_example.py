"""examples/foreign_vehicle: ForeignTruck.fmu, Truck9DoF's physics behind names and units of its
own (zr_* [mm] per wheel in, Ftz_* [kN, negative in compression] out, vx [km/h]), driven here
through fmpy directly, and its vehicle file."""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from conftest import ROOT
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu
from truck9dof_lib.model import static_tyre_loads
from truck9dof_lib.parameters import DEFAULTS

import build
from harness.road.generator import RoadSpec, generate

ROADS = ("zr_FL", "zr_FR", "zr_RL", "zr_RR")
FORCES = ("Ftz_FL", "Ftz_FR", "Ftz_RL", "Ftz_RR")
TRUCK_FORCES = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")
STEP_80 = 0.01 / (80 / 3.6)  # one 10 mm road sample per step at 80 km/h
DELAY_SAMPLES = 350  # the 3.5 m wheelbase in 10 mm samples
OK, DISCARD, ERROR = 0, 2, 3

# fmpy's logger proxy forwards every FMU's messages to the last Python logger handed to
# addLoggerProxy: this one lives as long as the process, so it never dangles (docs/fmi.md).
_MESSAGES: list[str] = []


def _collect(environment, instance, status, category, message) -> None:
    _MESSAGES.append(f"[{status}] {message.decode('utf-8', errors='replace')}")


_LOGGER = fmi2CallbackLoggerTYPE(_collect)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


@pytest.fixture(scope="session")
def foreign_fmu(tmp_path_factory):
    """ForeignTruck.fmu built by build.py from this checkout, its vehicle file beside it."""
    return build.build_example("ForeignTruck", tmp_path_factory.mktemp("foreign"))


class Driven:
    """One FMU instance through fmpy, left in initialisation mode with the parameters set."""

    def __init__(self, fmu, **parameters: float) -> None:
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzip_dir = extract(str(fmu))
        callbacks = fmi2CallbackFunctions()
        callbacks.logger, callbacks.allocateMemory, callbacks.freeMemory = _LOGGER, _ALLOCATE, _FREE
        addLoggerProxy(ctypes.byref(callbacks))
        self._first_message = len(_MESSAGES)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="test",
        )
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        if parameters:
            assert self.set(**parameters) == OK, self.log

    @property
    def log(self) -> str:
        return " ".join(_MESSAGES[self._first_message :])

    def status(self, call: str, *args) -> int:
        try:
            getattr(self.fmu, call)(*args)
        except FMICallException as error:
            return error.status
        return OK

    def set(self, **values: float) -> int:
        return self.status("setReal", [self.vr[k] for k in values], list(values.values()))

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[k] for k in names])

    def run(self, inputs: dict[str, np.ndarray], outputs, step_s: float) -> np.ndarray:
        """Sample k of each input held over [k, k + 1] steps; rows: outputs at every step."""
        names = list(inputs)
        road = np.ascontiguousarray(np.column_stack([inputs[n] for n in names]), dtype=float)
        assert self.set(**dict(zip(names, road[0].tolist()))) == OK, self.log
        assert self.status("exitInitializationMode") == OK, self.log
        rows = np.empty((len(road) + 1, len(outputs)))
        rows[0] = self.get(*outputs)
        # Raw calls on ctypes values of the exact C types: fmpy's own wrappers convert every
        # argument, which would be most of the time measured.
        dll, component = self.fmu.dll, ctypes.c_void_p(self.fmu.component)
        set_real, do_step, get_real = (dll[f"fmi2{f}"] for f in ("SetReal", "DoStep", "GetReal"))
        in_vr = (ctypes.c_uint * len(names))(*[self.vr[n] for n in names])
        out_vr = (ctypes.c_uint * len(outputs))(*[self.vr[n] for n in outputs])
        n_in, n_out = ctypes.c_size_t(len(names)), ctypes.c_size_t(len(outputs))
        road_c, rows_c = ctypes.c_double.from_buffer(road), ctypes.c_double.from_buffer(rows)
        step, byref, time_s = ctypes.c_double(step_s), ctypes.byref, ctypes.c_double
        in_bytes, out_bytes = 8 * len(names), 8 * len(outputs)
        for k in range(len(road)):
            status = set_real(component, in_vr, n_in, byref(road_c, in_bytes * k))
            status |= do_step(component, time_s(k * step_s), step, 1)
            status |= get_real(component, out_vr, n_out, byref(rows_c, out_bytes * (k + 1)))
            assert status == OK, f"step {k}: {self.log}"
        return rows

    def free(self) -> None:
        self.status("terminate")
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip_dir, ignore_errors=True)


def relative_difference(got: np.ndarray, expected: np.ndarray) -> float:
    return float(np.max(np.abs(got - expected) / np.abs(expected)))


def wheel_roads(left_m: np.ndarray, right_m: np.ndarray) -> dict[str, np.ndarray]:
    """ForeignTruck's four inputs [mm] for a front road [m]: the rear wheels get it 3.5 m
    (350 samples) later, the initial height before that (as Truck9DoF's own delay)."""
    rear = np.maximum(np.arange(left_m.size) - DELAY_SAMPLES, 0)
    return {
        "zr_FL": 1e3 * left_m,
        "zr_FR": 1e3 * right_m,
        "zr_RL": 1e3 * left_m[rear],
        "zr_RR": 1e3 * right_m[rear],
    }


# ----- the archive and its modelDescription -----------------------------------------------------
def test_the_model_description_declares_its_names_units_and_causality(foreign_fmu):
    assert validate_fmu(str(foreign_fmu)) == []
    md = read_model_description(
        str(foreign_fmu), validate=True, validate_variable_names=True, validate_model_structure=True
    )
    units = {u.name: u for u in md.unitDefinitions}
    for name, exponents, factor in (
        ("km/h", {"m": 1, "s": -1}, 1 / 3.6),
        ("mm", {"m": 1}, 1e-3),
        ("kN", {"kg": 1, "m": 1, "s": -2}, 1e3),
        ("m", {"m": 1}, 1.0),
        ("kg", {"kg": 1}, 1.0),
    ):
        base = units.pop(name).baseUnit
        assert {k: getattr(base, k) for k in exponents} == exponents, name
        assert math.isclose(base.factor, factor, rel_tol=1e-15), name
    assert not units
    variables = {v.name: v for v in md.modelVariables}
    expected = {
        **{n: ("parameter", "km/h") for n in ("vx",)},
        **{n: ("parameter", "m") for n in ("wheelbase", "l_front", "track_front", "track_rear")},
        "m_body": ("parameter", "kg"),
        "l_rear": ("calculatedParameter", "m"),
        **{n: ("input", "mm") for n in ROADS},
        **{n: ("output", "kN") for n in FORCES},
    }
    assert {n: (v.causality, v.unit) for n, v in variables.items()} == expected
    fixed = [n for n, (causality, _) in expected.items() if "arameter" in causality]
    assert {variables[n].variability for n in fixed} == {"fixed"}
    assert all(v.description for v in md.modelVariables)
    assert float(variables["vx"].start) == 80.0
    assert float(variables["wheelbase"].start) == DEFAULTS["a"] + DEFAULTS["b"] == 3.5
    assert float(variables["l_front"].start) == DEFAULTS["a"]
    assert [u.variable.name for u in md.outputs] == list(FORCES)
    assert all(u.dependencies == [] for u in md.outputs)  # computed from the state
    assert [u.variable.name for u in md.initialUnknowns] == ["l_rear", *FORCES]
    assert md.coSimulation.modelIdentifier == "ForeignTruck"
    assert not ({"speed", "crossfall", "road_left", "Fz_fl"} & set(variables))


def test_the_build_is_reproducible_and_ships_the_truck_physics(foreign_fmu, tmp_path):
    again = build.build_example("ForeignTruck", tmp_path)
    assert build.sha256(again) == build.sha256(foreign_fmu)
    md = read_model_description(str(foreign_fmu))
    assert md.guid == read_model_description(str(again)).guid
    assert md.generationDateAndTime is None
    names = zipfile.ZipFile(foreign_fmu).namelist()
    assert "binaries/linux64/ForeignTruck.so" in names
    for package in build.EXAMPLE_LIBRARIES:
        shipped = {n.split("/", 2)[2] for n in names if n.startswith(f"resources/{package}_")}
        assert shipped == {p.name for p in (ROOT / "fmu_src" / package).glob("*.py")}, package


def test_the_vehicle_file_beside_the_fmu_names_its_variables(foreign_fmu):
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    beside = foreign_fmu.with_suffix(".toml")
    assert beside.read_bytes() == (ROOT / "examples/foreign_vehicle/ForeignTruck.toml").read_bytes()
    vehicle = tomllib.loads(beside.read_text())
    variables = {v.name: v for v in read_model_description(str(foreign_fmu)).modelVariables}

    def parameter(name: str) -> float:
        assert variables[name].causality == "parameter", name
        return float(variables[name].start)

    assert variables[vehicle["vehicle"]["speed"]].unit == "km/h"
    assert parameter(vehicle["vehicle"]["speed"]) == 80.0
    assert vehicle["vehicle"]["force_sign"] == -1
    assert "crossfall" not in vehicle["vehicle"]  # the harness puts it into the road heights
    front, rear = vehicle["axle"]
    assert front["x"] == 0.0 and parameter(rear["x"]) == 3.5
    assert parameter(front["track"]) == DEFAULTS["track_f"]
    assert parameter(rear["track"]) == DEFAULTS["track_r"]
    wheels = [axle[side] for axle in (front, rear) for side in ("left", "right")]
    assert [w["road"] for w in wheels] == list(ROADS)
    assert [w["force"] for w in wheels] == list(FORCES)
    assert {variables[w["road"]].causality for w in wheels} == {"input"}
    assert {variables[w["force"]].causality for w in wheels} == {"output"}


def test_it_loads_in_a_fresh_process_from_another_folder(foreign_fmu, tmp_path):
    script = (
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(foreign_fmu)!r}, stop_time=0.01, step_size=5e-4,"
        " start_values={'vx': 60.0}, output=['Ftz_FL', 'Ftz_RR'])\n"
        "print(r['time'][-1], r['Ftz_FL'][-1], r['Ftz_RR'][-1])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-c", script],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    end, front, rear = done.stdout.split()
    static = static_tyre_loads(DEFAULTS)
    assert math.isclose(float(end), 0.01)
    assert math.isclose(float(front), -static[0] / 1e3, rel_tol=1e-9)
    assert math.isclose(float(rear), -static[3] / 1e3, rel_tol=1e-9)


# ----- physics ----------------------------------------------------------------------------------
def test_at_rest_on_a_flat_road_it_reports_minus_the_truck_static_loads_in_kn(foreign_fmu):
    expected = -static_tyre_loads(DEFAULTS) / 1e3  # about -30.6 kN front, -39.1 kN rear
    driven = Driven(foreign_fmu)
    try:
        initial = np.array(driven.get(*FORCES))  # initialisation mode: the static loads
        rows = driven.run({n: np.zeros(2000) for n in ROADS}, FORCES, STEP_80)
        assert driven.get("l_rear") == [DEFAULTS["b"]]
    finally:
        driven.free()
    assert relative_difference(initial, expected) < 1e-9
    assert relative_difference(rows, expected) < 1e-9
    assert -31.0 < expected[0] < -30.0 and expected[0] == expected[1]


def test_it_starts_at_rest_on_the_initial_road_heights(foreign_fmu):
    driven = Driven(foreign_fmu, zr_FL=12.0, zr_FR=-5.0, zr_RL=30.0, zr_RR=7.5)
    try:
        roads = {n: np.full(500, v) for n, v in zip(ROADS, (12.0, -5.0, 30.0, 7.5))}
        rows = driven.run(roads, FORCES, STEP_80)
    finally:
        driven.free()
    assert np.max(np.abs(rows - rows[0])) < 1e-9 * np.max(np.abs(rows[0]))
    assert math.isclose(rows[0].sum(), -static_tyre_loads(DEFAULTS).sum() / 1e3, rel_tol=1e-12)


def test_on_an_iri2_road_its_forces_are_truck9dof_forces_in_minus_kn(foreign_fmu, truck_fmu):
    road = generate(RoadSpec(iri=2, seed=0, length_m=100))
    truck = Driven(truck_fmu, crossfall=0.0)
    try:
        reference = truck.run(
            {"road_left": road.left, "road_right": road.right}, TRUCK_FORCES, STEP_80
        )
    finally:
        truck.free()
    foreign = Driven(foreign_fmu)
    try:
        rows = foreign.run(wheel_roads(road.left, road.right), FORCES, STEP_80)
    finally:
        foreign.free()
    assert reference.min() > 0 and np.ptp(reference[:, 0]) > 5e3  # a road that shakes the truck
    difference = relative_difference(-1e3 * rows, reference)
    print(f"ForeignTruck against Truck9DoF: largest relative difference {difference:.3g}")
    assert difference < 1e-6


def test_steps_are_exact_for_inputs_held_over_them(foreign_fmu):
    """Zero-order hold integrated exactly: one step of 2 h equals two steps of h."""
    step = np.r_[0.0, np.full(400, 10.0)]  # a 10 mm step under every wheel after one step
    results = []
    for repeat, step_s in ((1, 2 * STEP_80), (2, STEP_80)):
        driven = Driven(foreign_fmu)
        try:
            rows = driven.run({n: np.repeat(step, repeat) for n in ROADS}, FORCES, step_s)
        finally:
            driven.free()
        results.append(rows[::repeat])
    coarse, fine = results
    assert np.ptp(fine[:, 0]) > 1.0  # kN: the step moves the truck
    assert np.max(np.abs(coarse - fine)) < 1e-9 * np.max(np.abs(fine))


# ----- what it refuses --------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("parameters", "words"),
    [
        ({"vx": 0.0}, "parameter 'vx' = 0.0 km/h is outside 0 to 360 km/h"),
        ({"vx": math.nan}, "parameter 'vx' = nan"),
        ({"m_body": 1e9}, "parameter 'm_body'"),
        ({"l_front": 3.5}, "l_rear = wheelbase - l_front = 0 m"),
        ({"track_front": 0.1, "track_rear": 0.1}, "roll-unstable"),
    ],
)
def test_a_set_up_it_cannot_run_is_an_error_naming_the_parameter(foreign_fmu, parameters, words):
    driven = Driven(foreign_fmu, **parameters)
    try:
        assert driven.status("exitInitializationMode") == ERROR
        assert words in driven.log
    finally:
        driven.free()


def test_bad_road_heights_and_steps_are_refused_and_the_instance_goes_on(foreign_fmu):
    driven = Driven(foreign_fmu)
    try:
        assert driven.set(zr_FL=math.inf) == OK
        assert driven.status("exitInitializationMode") == ERROR  # no static state on it
        assert "initial zr_FL = inf mm is not a road height" in driven.log
        assert driven.set(zr_FL=0.0) == OK
        assert driven.status("exitInitializationMode") == OK
        assert driven.status("doStep", 0.0, STEP_80) == OK
        good = driven.get(*FORCES)
        for bad in (math.nan, -math.inf, 2e7):  # 2e7 mm = 20 km
            assert driven.set(zr_RR=bad) == OK
            assert driven.status("doStep", STEP_80, STEP_80) == DISCARD
            assert driven.get(*FORCES) == good
        assert "not a road height" in driven.log and "zr_RR = nan" in driven.log
        assert driven.set(zr_RR=0.0) == OK
        for step_s in (0.0, -1e-3, math.nan, math.inf):
            assert driven.status("doStep", STEP_80, step_s) == ERROR
        assert driven.set(vx=60.0) == ERROR  # fixed after initialisation
        assert "parameter 'vx' is fixed" in driven.log
        assert driven.set(Ftz_FL=1.0) == ERROR
        assert driven.status("doStep", STEP_80, STEP_80) == OK
        assert driven.get(*FORCES) == good  # at rest: nothing above disturbed it
    finally:
        driven.free()


def test_a_changed_wheelbase_moves_the_rear_of_the_centre_of_gravity(foreign_fmu):
    driven = Driven(foreign_fmu, wheelbase=4.0)
    try:
        assert driven.get("l_rear") == [4.0 - DEFAULTS["a"]]
        forces = driven.get(*FORCES)
    finally:
        driven.free()
    expected = static_tyre_loads({**DEFAULTS, "b": 4.0 - DEFAULTS["a"]})
    assert relative_difference(-1e3 * np.array(forces), expected) < 1e-9
