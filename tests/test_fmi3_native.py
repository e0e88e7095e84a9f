"""The FMI 3.0 builds of the native FMUs (build/fmi3/<Name>.fmu, build.build_fmi3): each passes
fmpy's FMI 3.0 validation, declares the FMI 2.0 build's variables (names, value references, units,
starts, ranges; Float64 for Real, and the independent variable time), and run in fmpy (FMU3Slave
against FMU2Slave) on a short case with a road step and lift-off equals its FMI 2.0 build within
1e-12, with the same statuses, categories and words (fmi3 call names, "step mode"). The C is the
same: the FMI 2.0 build's sources/, compiled with the FMI 3.0 face (docs/toolchains.md, FMI 3.0).

FMI3_BUILD names another build folder to check (FMUs in <it>/ and <it>/fmi3/).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import re
import shutil
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, fromstring

import numpy as np
import pytest
from conftest import ROOT
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

import build

BUILD = Path(os.environ.get("FMI3_BUILD", ROOT / "build"))
NATIVES = sorted(
    p
    for p in BUILD.glob("*.fmu")
    if p.stem in (*build.NATIVE_FMUS, build.ROAD_FMU) or p.stem.endswith("Native")
)
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
STEP = 4.5e-4  # one 10 mm road sample at 80 km/h
#: The short case: 700 steps, a 15 cm kerb of 30 samples under the left wheels at 5 % crossfall.
KERB = np.where((np.arange(700) > 100) & (np.arange(700) < 130), 0.15, 0.0)

_RECORDS: list[tuple[int, str, str]] = []  # fmpy's FMI 2.0 logger proxy: one logger


def _record2(environment, instance, status, category, message) -> None:
    _RECORDS.append((status, category.decode(), message.decode()))


_LOGGER2 = fmi2CallbackLoggerTYPE(_record2)


def _record3(environment, status, category, message) -> None:
    _RECORDS.append((status, category.decode(), message.decode()))


def test_every_native_fmu_has_its_fmi3_build():
    assert NATIVES, f"no native FMU in {BUILD}: run python build.py"
    missing = [p.stem for p in NATIVES if not (BUILD / "fmi3" / p.name).is_file()]
    assert not missing, f"no FMI 3.0 build of {missing}: run python build.py"


class Driven:
    """One instance of an FMI 2.0 or 3.0 FMU through fmpy, called by FMI-neutral names."""

    def __init__(self, path: Path, where: Path) -> None:
        self.folder = extract(str(path), unzipdir=str(where))
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        arguments = dict(
            guid=self.md.guid,
            unzipDirectory=self.folder,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="fmi3-check",
        )
        _RECORDS.clear()
        if self.fmi3:
            self.slave = FMU3Slave(**arguments)
            self.slave.instantiate(loggingOn=True, logMessage=_record3)
        else:
            self.slave = FMU2Slave(**arguments)
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = _LOGGER2
            addLoggerProxy(ctypes.byref(self.callbacks))
            self.slave.instantiate(callbacks=self.callbacks, loggingOn=True)

    def call(self, name: str, *args):
        """The status of slave.name(*args) (fmpy raises for statuses above warning; a call that
        returns its status, as the fmi2*/fmi3* functions do, gives a warning back)."""
        try:
            result = getattr(self.slave, name)(*args)
        except FMICallException as error:
            return error.status
        return WARNING if type(result) is int and result == WARNING else OK

    def initialise(self, **parameters: float) -> int:
        if self.fmi3:
            self.slave.enterInitializationMode(startTime=0.0)
        else:
            self.slave.setupExperiment(startTime=0.0)
            self.slave.enterInitializationMode()
        if parameters:
            assert self.set(**parameters) == OK
        return self.call("exitInitializationMode")

    def set(self, **values: float) -> int:
        name = "setFloat64" if self.fmi3 else "setReal"
        return self.call(name, [self.vr[n] for n in values], list(values.values()))

    def get(self, names: list[str]) -> list[float]:
        getter = self.slave.getFloat64 if self.fmi3 else self.slave.getReal
        return getter([self.vr[n] for n in names])

    def step(self, time: float) -> int:
        return self.call("doStep", time, STEP)

    def log(self) -> list[tuple[int, str, str]]:
        taken = list(_RECORDS)
        _RECORDS.clear()
        return taken

    def free(self) -> None:
        self.slave.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


@pytest.fixture(params=NATIVES, ids=[p.stem for p in NATIVES])
def pair(request, tmp_path) -> tuple[Path, Path]:
    """(FMI 2.0 build, FMI 3.0 build) of one native FMU."""
    fmi3 = BUILD / "fmi3" / request.param.name
    if not fmi3.is_file():
        pytest.fail(f"no {fmi3}: run python build.py")
    return request.param, fmi3


def test_passes_fmpy_validation(pair):
    _, fmi3 = pair
    assert validate_fmu(str(fmi3)) == []
    md = read_model_description(str(fmi3), validate=True)
    assert md.fmiVersion == "3.0" and md.coSimulation is not None and md.modelExchange is None
    with zipfile.ZipFile(fmi3) as archive:
        names = archive.namelist()
        guid_header = archive.read("sources/model_guid.h").decode()
    assert f"binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so" in names
    assert f'#define MODEL_GUID "{md.instantiationToken}"' in guid_header


def test_declares_the_fmi2_builds_variables(pair):
    fmi2, fmi3 = (read_model_description(str(p)) for p in pair)
    (time,) = [v for v in fmi3.modelVariables if v.causality == "independent"]
    assert (time.name, time.type, time.unit) == ("time", "Float64", "s")
    assert time.valueReference == 1 + max(v.valueReference for v in fmi2.modelVariables)
    types = {"Real": "Float64", "String": "String"}
    kept = ("name", "valueReference", "description", "causality", "variability", "initial")
    kept += ("unit", "min", "max")
    two = [(*(getattr(v, k) for k in kept), types[v.type], v.start) for v in fmi2.modelVariables]
    variables = [v for v in fmi3.modelVariables if v is not time]
    three = [(*(getattr(v, k) for k in kept), v.type, v.start) for v in variables]
    assert three == two
    assert [c.name for c in fmi3.logCategories] == [c.name for c in fmi2.logCategories]
    experiment = ("startTime", "stopTime", "stepSize")
    assert [getattr(fmi3.defaultExperiment, k) for k in experiment] == [
        getattr(fmi2.defaultExperiment, k) for k in experiment
    ]
    for section in ("outputs", "initialUnknowns"):
        assert [u.variable.name for u in getattr(fmi3, section)] == [
            u.variable.name for u in getattr(fmi2, section)
        ]
    assert all(u.dependencies == [] for u in fmi3.outputs)


def _short_case(path: Path, where: Path):
    """Every output after every step of the short case, the time, and the log."""
    fmu = Driven(path, where)
    try:
        road = fmu.md.coSimulation.modelIdentifier == build.ROAD_FMU
        outputs = [v.name for v in fmu.md.modelVariables if v.causality == "output"]
        assert fmu.initialise(**({} if road else {"crossfall": 0.05})) == OK, fmu.log()
        rows = [fmu.get(outputs)]
        for k, height in enumerate(KERB):
            if not road:
                assert fmu.set(road_left=float(height)) == OK
            assert fmu.step(k * STEP) == OK, fmu.log()
            rows.append(fmu.get(outputs))
        times = fmu.get(["time"]) if fmu.fmi3 else None
        assert fmu.call("terminate") == OK
        return dict(zip(outputs, np.array(rows).T)), times, fmu.log()
    finally:
        fmu.free()


def test_equals_the_fmi2_build_on_a_kerb(pair, tmp_path):
    (two, _, log2), (three, time, log3) = (
        _short_case(p, tmp_path / str(k)) for k, p in enumerate(pair)
    )
    assert list(three) == list(two)
    gaps = {
        n: float(np.max(np.abs(three[n] - two[n]) / np.maximum(np.abs(two[n]), 1.0))) for n in two
    }
    assert max(gaps.values()) <= 1e-12, gaps
    if "liftoff_time" in two:
        assert two["liftoff_time"][-1] > 0  # the case lifts a wheel
        assert any(m.startswith("lift-off") for _, _, m in log2)
    assert time == [(len(KERB) - 1) * STEP + STEP]  # the independent variable: the time reached
    # the same messages, statuses and categories, with FMI 3.0's call names
    assert [(s, c, re.sub(r"\bfmi2", "fmi3", m)) for s, c, m in log2] == log3 != []


def test_the_state_machine_in_fmi3_words(pair, tmp_path):
    fmu = Driven(pair[1], tmp_path)
    try:
        vehicle = fmu.md.coSimulation.modelIdentifier != build.ROAD_FMU
        output = next(v.name for v in fmu.md.modelVariables if v.causality == "output")
        assert fmu.call("doStep", 0.0, STEP) == ERROR
        refusal = (
            "fmi3DoStep: CallOrderError: fmi3DoStep is not allowed in the state 'instantiated'"
        )
        assert fmu.log() == [(ERROR, "logStatusError", refusal)]
        assert fmu.call("getFloat64", [fmu.vr[output]]) == ERROR
        assert fmu.initialise() == OK
        fmu.log()
        assert fmu.call("enterInitializationMode") == ERROR
        assert fmu.log()[-1][2] == (
            "fmi3EnterInitializationMode: CallOrderError: fmi3EnterInitializationMode is not"
            " allowed in the state 'step mode'"
        )
        if vehicle:  # a discarded step, under its own category
            assert fmu.set(road_left=float("nan")) == OK
            assert fmu.step(0.0) == DISCARD
            ((status, category, message),) = fmu.log()
            assert (status, category) == (DISCARD, "logStatusDiscard")
            assert message.endswith("step discarded, outputs hold their last values")
            assert fmu.set(road_left=0.0) == OK
        assert fmu.step(0.0) == OK
        assert fmu.get(["time"]) == [STEP]
        assert fmu.set(time=1.0) == ERROR
        assert fmu.log()[-1] == (
            ERROR,
            "logStatusError",
            "fmi3SetFloat64: ValueError: 'time' is the independent variable and cannot be set",
        )
        final = fmu.get([output])
        assert fmu.call("terminate") == OK
        assert fmu.step(STEP) == ERROR
        assert fmu.log()[-1][2].endswith("fmi3DoStep is not allowed in the state 'terminated'")
        assert fmu.get([output]) == final  # getters after terminate
        names = (ctypes.c_char_p * 1)(b"logAll")
        status = fmu.call("fmi3SetDebugLogging", fmu.slave.component, True, 1, names)
        assert status == ERROR
        assert fmu.log()[-1][2].startswith(
            "fmi3SetDebugLogging: unknown log category 'logAll'; this FMU declares logEvents,"
        )
        assert fmu.call("reset") == OK
        assert fmu.initialise() == OK, fmu.log()
    finally:
        fmu.free()


def test_the_road_warns_of_a_stop_time_past_its_end_in_fmi3_words(pair, tmp_path):
    """FMI 3.0 takes the experiment with fmi3EnterInitializationMode: the same warning at
    fmi3ExitInitializationMode as FMI 2.0's, under logStatusWarning, and the same refused step."""
    if pair[0].stem != build.ROAD_FMU:
        pytest.skip("only the road has a stop time to warn of")
    logs = []
    for k, path in enumerate(pair):
        fmu = Driven(path, tmp_path / str(k))
        try:
            speed = float(next(v for v in fmu.md.modelVariables if v.name == "speed").start)
            stop = float(fmu.md.defaultExperiment.stopTime) + 1.0  # a second past the road
            if fmu.fmi3:
                fmu.slave.enterInitializationMode(startTime=0.0, stopTime=stop)
            else:
                fmu.slave.setupExperiment(startTime=0.0, stopTime=stop)
                fmu.slave.enterInitializationMode()
            exit = f"fmi{3 if fmu.fmi3 else 2}ExitInitializationMode"  # returns the status
            assert fmu.call(exit, fmu.slave.component) == WARNING
            assert fmu.step(0.0) == OK
            assert fmu.call("doStep", STEP, stop - 1.0) == ERROR  # the step past the end
            logs.append(fmu.log())
        finally:
            fmu.free()
    two, three = logs
    assert [(s, c) for s, c, _ in three if s] == [
        (WARNING, "logStatusWarning"),
        (ERROR, "logStatusError"),
    ]
    assert f"the experiment's stop time {stop!r} s is past the end of the road" in three[-2][2]
    assert f"at speed = {speed!r} m/s; steps beyond it are refused" in three[-2][2]
    assert three[-1][2].startswith("fmi3DoStep: the step to t = ")
    assert [(s, c, re.sub(r"\bfmi2", "fmi3", m)) for s, c, m in two] == three


def _fmi3_description():
    """fmu_src/native/fmi3_description.py, as build.py loads it (a module of its own)."""
    path = ROOT / "fmu_src" / "native" / "fmi3_description.py"
    spec = importlib.util.spec_from_file_location("fmi3_description_checked", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _NoTruthValue(Element):
    """An Element whose truth value may not be asked: an Element without children is falsy,
    and testing its truth is deprecated (Python 3.12 warns, later versions change it)."""

    def __bool__(self):
        raise AssertionError("the truth value of an Element was tested")


#: A co-simulation FMI 2.0 modelDescription.xml of one output, with the UnitDefinitions given.
SMALL_FMI2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Small" guid="{{0}}">
  <CoSimulation modelIdentifier="Small"/>{units}
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous"
      initial="calculated"><Real unit="m"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="1"/></InitialUnknowns></ModelStructure>
</fmiModelDescription>
"""
UNIT_DEFINITIONS = {
    "none": "",
    "empty": "<UnitDefinitions/>",
    "m": '<UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>',
}


@pytest.mark.parametrize("units", UNIT_DEFINITIONS)
def test_the_fmi3_description_never_asks_an_elements_truth(units, monkeypatch):
    """`_copy(...) or Element("UnitDefinitions")` took a copy without children for false."""
    description = _fmi3_description()
    monkeypatch.setattr(description, "Element", _NoTruthValue)
    fmi2 = SMALL_FMI2.format(units=UNIT_DEFINITIONS[units]).encode()
    converted = fromstring(description.fmi3_model_description(fmi2))
    declared = [u.get("name") for u in converted.iterfind("UnitDefinitions/Unit")]
    assert declared == (["m", "s"] if units == "m" else ["s"])


def test_the_fmi3_description_of_each_native_fmu_asks_no_truth(pair, monkeypatch):
    description = _fmi3_description()
    monkeypatch.setattr(description, "Element", _NoTruthValue)
    with zipfile.ZipFile(pair[0]) as archive:
        fmi2 = archive.read("modelDescription.xml")
    converted = fromstring(description.fmi3_model_description(fmi2))
    with zipfile.ZipFile(pair[1]) as archive:
        built = fromstring(archive.read("modelDescription.xml"))
    names = [
        [u.get("name") for u in x.iterfind("UnitDefinitions/Unit")] for x in (converted, built)
    ]
    assert names[0] == names[1] and "s" in names[0]
