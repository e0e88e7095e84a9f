"""Every FMU of build/ to the letter of FMI 2.0 (docs/fmi.md, "The state machine and the log"):
the native FMUs (*Native, RoadProfile) and the pythonfmu ones (Truck9DoF, QuarterCar, PitchPlane,
TractorSemitrailer, Tractor4x2Semitrailer; the example FMUs of examples/ are left out: their words
are their authors'), each driven call by call through fmpy with a logger that keeps every message's
(status, category, message):

- the state machine: each call only in its states (fmi2_states.h), a call out of state refused
  with fmi2Error and "<call>: CallOrderError: <call> is not allowed in the state '<state>'",
  the state left as it was; getters after fmi2Terminate; fmi2Reset from any state;
- the log categories declared in order, each message under its status's (a discarded step:
  fmi2Discard under logStatusDiscard), warnings and worse sent with logging off;
- fmi2SetDebugLogging honouring its list and refusing an unknown category, the setting unchanged;
- the info messages (logEvents): static wheel loads at initialisation, lift-off and landing, the
  road's length; sent with logging on, silent with it off.

FMI_CONFORMANCE_BUILD names another folder of FMUs to check (a build of deliberately broken C, say).
"""

from __future__ import annotations

import ctypes
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2False,
    fmi2String,
    fmi2True,
)
from fmpy.logging import addLoggerProxy

import build

BUILD = Path(os.environ.get("FMI_CONFORMANCE_BUILD", ROOT / "build"))
FMUS = sorted(p for p in BUILD.glob("*.fmu") if p.stem not in build.EXAMPLE_FMUS)
CATEGORIES = [
    "logEvents",
    "logStatusWarning",
    "logStatusDiscard",
    "logStatusError",
    "logStatusFatal",
]
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
STEP = 4.5e-4  # one 10 mm road sample at 80 km/h
STATES = ("instantiated", "initialization mode", "step complete", "terminated")

# fmpy's logger proxy (which formats the printf-style messages) keeps one pointer to the last
# Python logger handed to it: one logger for the module's life, filing into _RECORDS.
_RECORDS: list[tuple[int, str, str]] = []


def _record(environment, instance, status, category, message) -> None:
    _RECORDS.append((status, category.decode(), message.decode()))


_LOGGER = fmi2CallbackLoggerTYPE(_record)


def test_there_are_fmus_to_check():
    names = {p.stem for p in FMUS}
    wanted = {*build.NATIVE_FMUS, build.ROAD_FMU, *build.fmu_sources()}
    assert wanted <= names, f"build/ lacks {sorted(wanted - names)}: run python build.py"


class Unzipped:
    """An FMU unpacked once, with its model description."""

    def __init__(self, path: Path, where: Path) -> None:
        self.path = path
        self.folder = extract(str(path), unzipdir=str(where))
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.is_road = "road_left" in self.vr and self.variable("road_left").causality == "output"
        outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.output = outputs[0]
        self.tyre_forces = [n for n in outputs if n.startswith("Fz_")]

    def variable(self, name: str):
        return next(v for v in self.md.modelVariables if v.name == name)


class Instance:
    """One instance driven call by call: call() returns the status instead of raising, and
    messages() the log since the last messages()."""

    def __init__(self, fmu: Unzipped, logging_on: bool = True) -> None:
        self.fmu = fmu
        self.slave = FMU2Slave(
            guid=fmu.md.guid,
            unzipDirectory=fmu.folder,
            modelIdentifier=fmu.md.coSimulation.modelIdentifier,
            instanceName="conformance",
        )
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = _LOGGER
        addLoggerProxy(ctypes.byref(self.callbacks))
        _RECORDS.clear()
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def call(self, name: str, *args) -> int:
        try:
            getattr(self.slave, name)(*args)
        except FMICallException as error:
            return error.status
        return OK

    def messages(self) -> list[tuple[int, str, str]]:
        taken = list(_RECORDS)
        _RECORDS.clear()
        return taken

    def set_debug_logging(self, on: bool, categories: list[str]) -> int:
        names = (fmi2String * len(categories))(*(c.encode() for c in categories))
        on_ = fmi2True if on else fmi2False
        return self.call("fmi2SetDebugLogging", self.slave.component, on_, len(categories), names)

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.fmu.vr[n] for n in names])

    def set(self, **values: float) -> int:
        return self.call("setReal", [self.fmu.vr[n] for n in values], list(values.values()))

    def to_state(self, state: str) -> None:
        """Reset, then the calls that bring a fresh instance into `state`."""
        assert self.call("reset") == OK
        steps = ("setupExperiment", "enterInitializationMode", "exitInitializationMode")
        for call in steps[: STATES.index(state) + (state != "instantiated")]:
            assert self.call(call) == OK, self.messages()
        if state == "terminated":
            assert self.call("doStep", 0.0, STEP) == OK, self.messages()
            assert self.call("terminate") == OK, self.messages()
        self.messages()

    def free(self) -> None:
        self.slave.freeInstance()


@pytest.fixture(scope="module", params=FMUS, ids=[p.stem for p in FMUS])
def fmu(request, tmp_path_factory) -> Unzipped:
    unzipped = Unzipped(request.param, tmp_path_factory.mktemp(request.param.stem))
    yield unzipped
    shutil.rmtree(unzipped.folder, ignore_errors=True)


@pytest.fixture
def instance(fmu):
    made = Instance(fmu)
    yield made
    made.free()


def _refusal(call: str, state: str) -> tuple[int, str, str]:
    return (
        ERROR,
        "logStatusError",
        f"{call}: CallOrderError: {call} is not allowed in the state '{state}'",
    )


# ----- the state machine ----------------------------------------------------------------------


def _calls(fmu: Unzipped):
    """(FMI function, how to call it, the states it is allowed in, whether it changes the state)."""
    # an input for a vehicle; the road has none (its parameters are fixed in step complete)
    vr_set = [] if fmu.is_road else [fmu.vr["road_left"]]
    vr_get = fmu.vr[fmu.output]
    every = set(STATES) - {"instantiated"}
    calls = [
        ("fmi2SetupExperiment", lambda i: i.call("setupExperiment"), {"instantiated"}, False),
        ("fmi2DoStep", lambda i: i.call("doStep", 0.0, STEP), {"step complete"}, False),
        (
            "fmi2SetReal",
            lambda i: i.call("setReal", vr_set, [0.0] * len(vr_set)),
            set(STATES) - {"terminated"},
            False,
        ),
        ("fmi2GetReal", lambda i: i.call("getReal", [vr_get]), every, False),
        ("fmi2GetInteger", lambda i: i.call("getInteger", []), every, False),
        (
            "fmi2SetInteger",
            lambda i: i.call("setInteger", [], []),
            set(STATES) - {"terminated"},
            False,
        ),
        ("fmi2GetBoolean", lambda i: i.call("getBoolean", []), every, False),
        (
            "fmi2SetBoolean",
            lambda i: i.call("setBoolean", [], []),
            set(STATES) - {"terminated"},
            False,
        ),
        ("fmi2GetString", lambda i: i.call("getString", []), every, False),
        (
            "fmi2SetString",
            lambda i: i.call("setString", [], []),
            set(STATES) - {"terminated"},
            False,
        ),
        ("fmi2SetDebugLogging", lambda i: i.set_debug_logging(True, []), set(STATES), False),
        (
            "fmi2EnterInitializationMode",
            lambda i: i.call("enterInitializationMode"),
            {"instantiated"},
            True,
        ),
        (
            "fmi2ExitInitializationMode",
            lambda i: i.call("exitInitializationMode"),
            {"initialization mode"},
            True,
        ),
        ("fmi2Terminate", lambda i: i.call("terminate"), {"step complete"}, True),
        ("fmi2Reset", lambda i: i.call("reset"), set(STATES), True),
    ]
    if fmu.is_road:  # its String variables
        profile = fmu.vr["profile"]
        calls.append(("fmi2GetString", lambda i: i.call("getString", [profile]), every, False))
    return calls


@pytest.mark.parametrize("state", STATES)
def test_each_call_only_in_its_states(instance, fmu, state):
    """Refused calls first: the state is unchanged after them, so the allowed ones that keep the
    state still succeed, and a call that changes it comes last."""
    instance.to_state(state)
    calls = sorted(_calls(fmu), key=lambda c: (state in c[2], c[3]))
    wrong = []
    for name, make, allowed, _ in calls:
        status, log = make(instance), instance.messages()
        if state not in allowed:
            if (status, log) != (ERROR, [_refusal(name, state)]):
                wrong.append(f"{name} in {state}: expected the CallOrderError, got {status} {log}")
        elif status != OK or any(m[0] >= WARNING for m in log):
            wrong.append(f"{name} in {state}: allowed, got {status} {log}")
    assert not wrong, "\n".join(wrong)


def test_the_life_cycle_and_the_final_values(instance, fmu):
    """doStep before initialisation and after terminate is refused; getters after terminate
    give the final values; reset makes an instance that runs again."""
    assert instance.call("doStep", 0.0, STEP) == ERROR
    assert instance.messages() == [_refusal("fmi2DoStep", "instantiated")]
    instance.to_state("step complete")
    assert instance.call("doStep", 0.0, STEP) == OK
    final = instance.get(fmu.output)
    assert instance.call("terminate") == OK
    assert instance.call("doStep", STEP, STEP) == ERROR
    assert instance.messages()[-1] == _refusal("fmi2DoStep", "terminated")
    settable = "speed" if fmu.is_road else "road_left"
    assert instance.set(**{settable: 0.0}) == ERROR
    assert instance.messages() == [_refusal("fmi2SetReal", "terminated")]
    assert instance.get(fmu.output) == final  # FMI 2.0 allows getters after terminate
    instance.to_state("step complete")  # reset from terminated
    assert instance.call("doStep", 0.0, STEP) == OK
    assert instance.get(fmu.output) == final


# ----- categories and statuses ----------------------------------------------------------------


def test_declares_the_log_categories_in_order(fmu):
    assert [c.name for c in fmu.md.logCategories] == CATEGORIES


def test_an_error_goes_under_logStatusError(instance, fmu):
    instance.to_state("initialization mode")
    assert instance.set(**{fmu.output: 1.0}) == ERROR  # an output
    ((status, category, message),) = instance.messages()
    assert (status, category) == (ERROR, "logStatusError")
    assert message.startswith("fmi2SetReal: ")


def test_a_discarded_step_goes_under_logStatusDiscard(instance, fmu):
    if fmu.is_road:
        pytest.skip("the road has no step to discard (past its end is fmi2Error)")
    instance.to_state("step complete")
    assert instance.set(road_left=float("nan")) == OK
    assert instance.call("doStep", 0.0, STEP) == DISCARD
    ((status, category, message),) = instance.messages()
    assert (status, category) == (DISCARD, "logStatusDiscard")
    assert message.startswith("road input at t = 0.0 s is not a road height (road_left = nan")
    assert message.endswith("step discarded, outputs hold their last values")
    assert instance.set(road_left=0.0) == OK  # the instance goes on
    assert instance.call("doStep", 0.0, STEP) == OK


def _initialised(fmu: Unzipped, logging_on: bool, categories: list[str] | None = None):
    """A fresh instance with logging_on (and then fmi2SetDebugLogging(True, categories)),
    initialised: its log."""
    made = Instance(fmu, logging_on)
    try:
        if categories is not None:
            assert made.set_debug_logging(True, categories) == OK, made.messages()
        made.to_state("initialization mode")
        assert made.call("exitInitializationMode") == OK
        assert made.call("enterInitializationMode") == ERROR  # out of state: refused, logged
        return made.messages()
    finally:
        made.free()


def _info(log) -> list[str]:
    assert all(category == CATEGORIES[status] for status, category, _ in log), log
    return [message for status, _, message in log if status == OK]


def test_logevents_with_logging_on_and_silent_with_it_off(fmu):
    on = _initialised(fmu, True)
    assert len(_info(on)) == 1, on  # the static loads, or the road's length
    off = _initialised(fmu, False)
    assert _info(off) == []
    # warnings and worse are sent whatever the setting: the refused terminate
    assert [m for m in off if m[0] >= WARNING] == [m for m in on if m[0] >= WARNING] != []


def test_set_debug_logging_honours_its_categories(fmu):
    assert _info(_initialised(fmu, False, ["logEvents"])) != []
    assert _info(_initialised(fmu, False, [])) != []  # none listed: all
    errors_only = _initialised(fmu, True, ["logStatusError", "logStatusDiscard"])
    assert _info(errors_only) == [] and errors_only != []  # errors are sent all the same


def test_set_debug_logging_refuses_an_unknown_category(instance, fmu):
    assert instance.set_debug_logging(True, ["logStatusError"]) == OK
    assert instance.set_debug_logging(True, ["logEvents", "logAll"]) == ERROR
    assert instance.messages() == [
        (
            ERROR,
            "logStatusError",
            "fmi2SetDebugLogging: unknown log category 'logAll'; this FMU declares logEvents,"
            " logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal",
        )
    ]
    instance.to_state("initialization mode")
    assert instance.call("exitInitializationMode") == OK
    assert _info(instance.messages()) == []  # still logStatusError alone: logEvents was not taken


# ----- the info messages ----------------------------------------------------------------------


def test_the_static_wheel_loads_or_the_road_at_initialisation(instance, fmu):
    instance.to_state("initialization mode")
    assert instance.call("exitInitializationMode") == OK
    (message,) = _info(instance.messages())
    if fmu.is_road:
        shipped = Path(fmu.folder) / "resources" / "profile.csv"
        x = np.loadtxt(shipped, delimiter=",", skiprows=1, usecols=0).tolist()
        speed = float(fmu.variable("speed").start)
        assert message == (
            f"road: the shipped profile resources/profile.csv, {len(x)} samples from"
            f" x = {x[0]!r} m to {x[-1]!r} m; at speed = {speed!r} m/s the front axle reaches its"
            f" end at t = {(x[-1] - x[0]) / speed!r} s"
        )
    else:
        loads = instance.get(*fmu.tyre_forces)
        listed = ", ".join(f"{n} = {f!r} N" for n, f in zip(fmu.tyre_forces, loads))
        assert message == f"static wheel loads: {listed}"


def _kerb(instance: Instance) -> list[float]:
    """A 15 cm kerb of 30 samples under the left wheels at 5 % crossfall, which throws a wheel
    off the road: liftoff_time after initialisation and after every step."""
    instance.to_state("initialization mode")
    assert instance.set(crossfall=0.05) == OK
    assert instance.call("exitInitializationMode") == OK
    liftoff = instance.get("liftoff_time")
    for k, height in enumerate(
        np.where((np.arange(1200) > 100) & (np.arange(1200) < 130), 0.15, 0.0)
    ):
        assert instance.set(road_left=height) == OK
        assert instance.call("doStep", k * STEP, STEP) == OK, instance.messages()
        liftoff += instance.get("liftoff_time")
    return liftoff


def test_lift_off_and_landing(instance, fmu):
    """The messages follow liftoff_time: lift-off where it starts growing, landing where it
    stops."""
    if fmu.is_road:
        pytest.skip("a road has no wheels")
    grew = np.diff(_kerb(instance)) > 0
    expected = []
    for k in range(grew.size):
        before = k > 0 and grew[k - 1]
        if grew[k] and not before:
            expected.append(
                "lift-off: a wheel left the road in the step from"
                f" t = {k * STEP!r} s to {k * STEP + STEP!r} s"
            )
        elif before and not grew[k]:
            expected.append(
                f"landing: every wheel is on the road again by t = {k * STEP + STEP!r} s"
            )
    assert any(m.startswith("lift-off") for m in expected)
    assert any(m.startswith("landing") for m in expected)
    log = instance.messages()
    assert _info(log[1:]) == expected  # after the static loads
    assert _info(log[:1])[0].startswith("static wheel loads: ")


def test_no_lift_off_message_with_logging_off(fmu):
    if fmu.is_road:
        pytest.skip("a road has no wheels")
    quiet = Instance(fmu, logging_on=False)
    try:
        assert _kerb(quiet)[-1] > 0  # a wheel left the road
        assert quiet.messages() == []
    finally:
        quiet.free()
