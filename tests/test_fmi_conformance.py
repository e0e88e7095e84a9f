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
  a list that is no list of declared names (a NULL array, a NULL or empty name) refused the same
  way, a name given twice taken; the one C table of categories (fmi2_log_categories.h) what every
  FMU declares, and its answer to a status that is none;
- fmi2Reset leaving nothing of the old run (the last successful time, the start time);
- the speed range, the same on every FMU, and the road's warning of a stop time past its end;
- the info messages (logEvents): static wheel loads at initialisation, lift-off and landing, the
  road's length; sent with logging on, silent with it off.

FMI_CONFORMANCE_BUILD names another folder of FMUs to check (a build of deliberately broken C, say).
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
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
    fmi2LastSuccessfulTime,
    fmi2String,
    fmi2True,
)
from fmpy.logging import addLoggerProxy
from helpers import CATEGORIES

import build

BUILD = Path(os.environ.get("FMI_CONFORMANCE_BUILD", ROOT / "build"))
FMUS = sorted(p for p in BUILD.glob("*.fmu") if p.stem not in build.EXAMPLE_FMUS)
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
#: The one C table of log categories both C faces use (the natives' and the Python bridge's).
LOG_HEADER = ROOT / "fmu_src" / "native" / "fmi2_log_categories.h"
DECLARED = "; this FMU declares " + ", ".join(CATEGORIES)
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
            result = getattr(self.slave, name)(*args)
        except FMICallException as error:
            return error.status
        # fmpy raises for the statuses above fmi2Warning; a call that returns its status (the
        # life cycle, doStep, the setters) gives fmi2Warning back
        return WARNING if type(result) is int and result == WARNING else OK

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


def _c_categories() -> list[str]:
    """The names of the C table LOG_CATEGORIES in fmi2_log_categories.h, in order."""
    table = re.search(
        r"LOG_CATEGORIES\[N_LOG_CATEGORIES\] = \{(.*?)\};", LOG_HEADER.read_text(), re.S
    )
    return re.findall(r'"(\w+)"', table.group(1))


def test_declares_the_log_categories_in_order(fmu):
    """...and they are the C table's: the natives check a list against it, and every FMU's
    messages go under its names."""
    assert [c.name for c in fmu.md.logCategories] == CATEGORIES == _c_categories()


def test_the_c_table_is_the_declared_categories_of_every_model():
    from vehicle_fmi.fmi_xml import LOG_CATEGORIES as VEHICLES

    from harness.toolchain.road_fmu import LOG_CATEGORIES as ROAD

    assert _c_categories() == list(VEHICLES) == list(ROAD) == CATEGORIES


LOG_HEADER_CHECK = r"""
#include "fmi2_log_categories.h"
int main(void)
{
    for (int status = -1; status <= 6; status++)
        printf("%s %d\n", log_category(status), log_status(status));
    return 0;
}
"""


def test_a_status_that_is_none_goes_under_logStatusError(tmp_path):
    """Both faces took the category of a status from their own table, and differed for a number
    that is no status of a message (a slave's, fmi2Pending): logStatusFatal in the natives,
    logStatusError in the bridge. One table now, and such a message is an error, never fatal."""
    source = tmp_path / "check.c"
    source.write_text(LOG_HEADER_CHECK)
    compiler = shutil.which(os.environ.get("CC", "cc"))
    command = [compiler, "-std=c11", "-Wall", "-Wextra", "-Werror", f"-I{LOG_HEADER.parent}"]
    subprocess.run([*command, str(source), "-o", str(tmp_path / "check")], check=True)
    lines = subprocess.run([tmp_path / "check"], capture_output=True, text=True, check=True)
    expected = [f"{CATEGORIES[s]} {s}" if 0 <= s <= 4 else "logStatusError 3" for s in range(-1, 7)]
    assert lines.stdout.splitlines() == expected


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


def _debug_logging(instance: Instance, n: int, names: list[str | None] | None) -> int:
    """fmi2SetDebugLogging(c, fmi2True, n, names) as given: names None is a NULL array, a None
    in it a NULL name."""
    array = None
    if names is not None:
        array = (fmi2String * len(names))(*(None if c is None else c.encode() for c in names))
    return instance.call("fmi2SetDebugLogging", instance.slave.component, fmi2True, n, array)


#: Lists that are no list of names the FMU declares: (nCategories, categories, the refusal).
NO_LIST = {
    "a NULL array": (
        1,
        None,
        "fmi2SetDebugLogging: nCategories = 1 but categories is NULL, no list of names"
        " (nCategories = 0 sets every category)" + DECLARED,
    ),
    "a NULL name": (
        2,
        ["logEvents", None],
        "fmi2SetDebugLogging: categories[1] is NULL, not the name of a log category" + DECLARED,
    ),
    "an empty name": (
        2,
        ["logEvents", ""],
        "fmi2SetDebugLogging: unknown log category ''" + DECLARED,
    ),
}


@pytest.mark.parametrize("case", NO_LIST)
def test_set_debug_logging_refuses_what_is_no_list_of_declared_names(instance, case):
    """fmi2SetDebugLogging(c, fmi2True, 1, NULL) was fmi2OK (every category on) in the
    pythonfmu FMUs and fmi2Error in the natives: an invalid argument, refused by both now, and
    the setting stays as it was."""
    n, names, words = NO_LIST[case]
    assert instance.set_debug_logging(True, ["logStatusError"]) == OK
    assert _debug_logging(instance, n, names) == ERROR
    assert instance.messages() == [(ERROR, "logStatusError", words)]
    instance.to_state("initialization mode")
    assert instance.call("exitInitializationMode") == OK
    assert _info(instance.messages()) == []  # still logStatusError alone: logEvents not taken


def test_set_debug_logging_takes_a_name_twice_and_no_list_as_every_category(fmu):
    made = Instance(fmu, logging_on=False)
    try:
        for n, names in ((2, ["logEvents", "logEvents"]), (0, None)):
            assert made.set_debug_logging(True, ["logStatusError"]) == OK
            assert _debug_logging(made, n, names) == OK, made.messages()
            made.to_state("initialization mode")
            assert made.call("exitInitializationMode") == OK
            assert len(_info(made.messages())) == 1, (n, names)  # logEvents on
    finally:
        made.free()


# ----- reset, the speed range, the experiment -------------------------------------------------


def test_reset_leaves_nothing_of_the_old_run(instance, fmu):
    """fmi2GetRealStatus(fmi2LastSuccessfulTime) gave the old run's time after fmi2Reset, and
    the road kept the old start time (its front axle then started behind the road)."""
    start = 5.0
    assert instance.call("setupExperiment", None, start) == OK
    assert instance.call("enterInitializationMode") == OK
    assert instance.call("exitInitializationMode") == OK
    assert instance.call("doStep", start, STEP) == OK
    assert instance.slave.getRealStatus(fmi2LastSuccessfulTime) == start + STEP
    assert instance.call("reset") == OK
    assert instance.slave.getRealStatus(fmi2LastSuccessfulTime) == 0.0
    assert instance.call("enterInitializationMode") == OK  # no experiment: from t = 0
    assert instance.call("exitInitializationMode") == OK
    x0 = instance.get("x_front")[0] if fmu.is_road else None
    assert instance.call("doStep", 0.0, STEP) == OK, instance.messages()
    assert instance.slave.getRealStatus(fmi2LastSuccessfulTime) == STEP
    if fmu.is_road:
        speed = float(fmu.variable("speed").start)
        assert instance.get("x_front") == [pytest.approx(x0 + speed * STEP, rel=1e-12)]


def test_every_fmu_refuses_a_speed_outside_the_same_range_in_the_same_words(instance, fmu):
    """The road refused only a speed <= 0 (its min the smallest double); the vehicles refuse
    one outside 0.1 to 100 m/s. The road has their range and words now (harness/toolchain/
    road_fmu.py), both bounds declared and kept."""
    speed = fmu.variable("speed")
    assert (float(speed.min), float(speed.max)) == (0.1, 100.0)
    for value, accepted in ((0.1, True), (100.0, True), (0.0999, False), (100.5, False)):
        instance.to_state("initialization mode")
        assert instance.set(speed=value) == OK
        status, log = instance.call("exitInitializationMode"), instance.messages()
        if accepted:
            assert status == OK and not [m for m in log if m[0] >= WARNING], (value, log)
        else:
            assert status == ERROR
            (message,) = [m for s, _, m in log if s == ERROR]
            assert message.startswith("fmi2ExitInitializationMode: ParameterError: ")
            assert (
                f"parameter 'speed' = {value!r} m/s is outside 0.1 to 100 m/s, the range the model"
                " admits for speeds"
            ) in message


def _road_end(fmu: Unzipped) -> tuple[float, float]:
    """(the time the front axle reaches the end of the shipped road at the default speed, it)."""
    shipped = Path(fmu.folder) / "resources" / "profile.csv"
    x = np.loadtxt(shipped, delimiter=",", skiprows=1, usecols=0)
    speed = float(fmu.variable("speed").start)
    return float((x[-1] - x[0]) / speed), speed


def test_a_stop_time_past_the_end_of_the_road_is_warned_of(instance, fmu):
    """logStatusWarning was declared and never sent. The road has a warning to give: an
    experiment to stop after its end, where every step is refused; known once the speed is, at
    fmi2ExitInitializationMode. A vehicle takes any stop time."""
    if not fmu.is_road:
        assert instance.call("setupExperiment", None, 0.0, 1e6) == OK
        assert instance.call("enterInitializationMode") == OK
        assert instance.call("exitInitializationMode") == OK
        assert [m for m in instance.messages() if m[0] >= WARNING] == []
        return
    end, speed = _road_end(fmu)
    past = (
        "past the end of the road, which the front axle reaches at"
        f" t = {end!r} s at speed = {speed!r} m/s"
    )
    assert instance.call("setupExperiment", None, 0.0, end + 1.0) == OK
    assert instance.call("enterInitializationMode") == OK
    assert instance.call("exitInitializationMode") == WARNING
    assert instance.messages()[-1] == (
        WARNING,
        "logStatusWarning",
        f"fmi2ExitInitializationMode: the experiment's stop time {end + 1.0!r} s is {past}; steps"
        " beyond it are refused",
    )
    assert instance.call("doStep", 0.0, STEP) == OK  # in step complete all the same
    long_step = end - STEP / 2  # from t = STEP, to half a step past the end
    assert instance.call("doStep", STEP, long_step) == ERROR  # in the words of the warning
    ((status, category, message),) = instance.messages()
    assert (status, category) == (ERROR, "logStatusError")
    assert message.startswith(f"fmi2DoStep: the step to t = {STEP + long_step!r} s is {past} (")
    assert message.endswith("); the step is refused, outputs hold their last values")
    for stop in (end, None):  # at the end itself, or no stop time: no warning
        instance.call("reset")
        assert instance.call("setupExperiment", None, 0.0, stop) == OK
        assert instance.call("enterInitializationMode") == OK
        assert instance.call("exitInitializationMode") == OK
        assert [m for m in instance.messages() if m[0] >= WARNING] == []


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
