"""Bad input to Truck9DoF: FMI statuses a host can trust, messages naming the culprit, no NaN
out with an OK status, and the instance (and process) survive."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
from conftest import ROOT
from helpers import STEP_80, HandDriven
from truck9dof_lib.model import truck_stepper
from truck9dof_lib.parameters import DEFAULTS, PARAMETERS, ParameterError
from vehicle_fmi.stepper import StepError

from harness.vehicles.fmu_runner import FmuSetupError, RunInputError

POSITIVE = [p.name for p in PARAMETERS if p.must_be_positive]
OK, DISCARD, ERROR, FATAL = 0, 2, 3, 4


@pytest.fixture
def truck(truck_fmu):
    instance = HandDriven(truck_fmu)
    yield instance
    instance.free()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e300, -2e4])
@pytest.mark.parametrize("track", ["road_left", "road_right"])
def test_a_road_that_is_no_height_is_discarded_and_outputs_hold(truck, bad, track):
    assert truck.initialise() == OK
    assert truck.status("doStep", 0.0, 1e-3) == OK
    before = truck.get("Fz_fl", "Fz_rr", "roll_s")
    truck.set(**{track: bad})
    assert truck.status("doStep", 1e-3, 1e-3) == DISCARD
    assert "is not a road height" in truck.log[-1] and track in truck.log[-1]
    assert truck.get("Fz_fl", "Fz_rr", "roll_s") == before
    truck.set(**{track: 0.0})
    assert truck.status("doStep", 1e-3, 1e-3) == OK  # still usable
    assert all(math.isfinite(v) for v in truck.get("Fz_fl", "Fz_rr"))


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e300])
def test_the_runner_refuses_such_a_road_before_it_starts(truck_runner, bad):
    road = np.zeros(500)
    road[200] = bad
    with pytest.raises(RunInputError, match="road_right sample 200 is .* road heights must be"):
        truck_runner.run(np.zeros(500), road, STEP_80)


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_parameter_fails_initialisation_naming_it(truck_runner, name, value):
    with pytest.raises(
        FmuSetupError, match=rf"rejected its set-up.*parameter '{name}' must be > 0"
    ):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, {name: value})


def test_a_refused_set_up_is_fmi2error_not_fatal_and_names_the_parameter(truck):
    assert truck.initialise(m_s=-1.0) == ERROR
    assert "parameter 'm_s' must be > 0 kg, got -1.0" in truck.log[-1]
    assert not any("unknown error" in line or "[fatal]" in line for line in truck.log)
    assert truck.status("doStep", 0.0, 1e-3) == ERROR  # no stepping without a set-up


@pytest.mark.parametrize("crossfall", [0.151, -0.2, 1.0])
def test_crossfall_beyond_15_percent_is_refused(truck_runner, crossfall):
    with pytest.raises(FmuSetupError, match="parameter 'crossfall'.*beyond"):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, {"crossfall": crossfall})


@pytest.mark.parametrize(
    "overrides",
    [{"h_s": 4.0}, {"k_f": 2e4, "k_r": 4e4}, {"spring_track_f": 0.4, "spring_track_r": 0.4}],
)
def test_roll_unstable_set_up_is_refused(truck_runner, overrides):
    with pytest.raises(FmuSetupError, match="roll-unstable set-up.*overturning stiffness"):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, overrides)


@pytest.mark.parametrize("eccentricity", [0.9, -0.9, 300.0])
def test_a_set_up_with_a_wheel_at_or_below_zero_newton_is_refused(truck, eccentricity):
    """0.9 m of eccentric load used to start with two wheels at 0 N and 169 kN on the others
    (139 kN of weight); 300 (mm typed as m) gave NaN outputs with doStep OK."""
    assert truck.initialise(eccentricity=eccentricity) == ERROR
    assert "cannot stand" in truck.log[-1] and "'eccentricity'" in truck.log[-1]


def test_the_study_s_largest_eccentricity_still_stands(truck_runner):
    """150 mm to the left (section 3.2): loads stay positive and the weight is carried."""
    out = truck_runner.run(np.zeros(20), np.zeros(20), STEP_80, {"eccentricity": 0.15}).outputs
    forces = [out[name][-1] for name in ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")]
    assert min(forces) > 0
    weight = (DEFAULTS["m_s"] + DEFAULTS["m_uf"] + DEFAULTS["m_ur"]) * DEFAULTS["g"]
    assert sum(forces) == pytest.approx(weight, rel=1e-6)


def test_the_static_check_is_about_loads_not_a_limit_on_eccentricity():
    with pytest.raises(ParameterError, match="rear right tyre"):
        truck_stepper({**DEFAULTS, "eccentricity": 0.9})
    truck_stepper({**DEFAULTS, "eccentricity": 0.3})  # 300 mm: lightly loaded, standing


def test_a_step_that_would_not_be_finite_leaves_the_state_as_it_was():
    sim = truck_stepper(DEFAULTS)
    sim.start(0.0, 0.0)
    sim.step(0.0, 1e-3, 0.0, 0.0)
    before, state = list(sim.outputs), sim._z.copy()
    sim._z[3] = np.inf  # what an overflow would leave
    with pytest.raises(StepError, match="not finite"), np.errstate(all="ignore"):
        sim.step(1e-3, 1e-3, 0.0, 0.0)
    assert sim.outputs == before
    assert np.isinf(sim._z[3]) and np.array_equal(sim._z[4:], state[4:])


def test_extreme_admitted_roads_give_finite_outputs_and_no_numpy_warnings(truck_runner):
    """A 10 km step under one wheel: absurd, but admitted; the host sees no RuntimeWarning."""
    left = np.where(np.arange(400) > 100, 1e4, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = truck_runner.run(left, -left, STEP_80).outputs
    assert all(np.isfinite(out[name]).all() for name in out)
    assert out["liftoff_time"][-1] > 0


def test_a_fixed_parameter_set_after_initialisation_is_fmi2error_and_the_instance_goes_on(truck):
    assert truck.initialise() == OK
    assert truck.status("doStep", 0.0, 1e-3) == OK
    assert truck.set(speed=10.0) == ERROR
    assert "parameter 'speed' is fixed" in truck.log[-1]
    assert truck.get("speed") == [pytest.approx(80 / 3.6)]
    for k in range(1, 4):
        assert truck.status("doStep", k * 1e-3, 1e-3) == OK
    assert truck.get("Fz_fl")[0] == pytest.approx(30615.6, abs=0.1)


def test_outputs_cannot_be_set(truck):
    assert truck.set(Fz_fl=1.0) == ERROR
    assert "'Fz_fl' is an output" in truck.log[-1]


def test_process_survives_many_failed_initialisations(truck_fmu):
    """pythonfmu 0.7's binary released a failed slave twice; ours releases it once."""
    script = textwrap.dedent(f"""
        import gc, numpy as np
        from harness.vehicles.fmu_runner import FmuRunner, FmuRunError
        runner = FmuRunner({str(truck_fmu)!r})
        for i in range(30):
            try:
                runner.run(np.zeros(5), np.zeros(5), 1e-3, {{"m_s": -1.0}})
            except FmuRunError:
                pass
            gc.collect()
        out = runner.run(np.zeros(2000), np.zeros(2000), 1e-3).outputs
        print("alive", round(out["Fz_fl"][-1]))
    """)
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "alive 30616" in done.stdout


# ----- parameters beyond physical sense, messages that say which test refused ---------------------
def test_every_default_study_and_reference_set_up_is_inside_the_plausible_ranges():
    """The ranges refuse slips of a digit or of the units, never a set-up the project runs."""
    from harness.reference.cases import CASES
    from harness.study.design import PARAMETER_STUDIES

    set_ups = [DEFAULTS] + [case.parameters() for case in CASES]
    set_ups += [overrides for variants in PARAMETER_STUDIES.values() for _, overrides in variants]
    for values in set_ups:
        for spec in PARAMETERS:
            if spec.plausible and spec.name in values:
                assert spec.plausible.low <= values[spec.name] <= spec.plausible.high, spec.name


@pytest.mark.parametrize(
    "name, value, words",
    [
        ("k_t_f", 1e15, "1000000000000000.0 N/m is outside 100 to 1e+08 N/m"),  # gave 5.9e287 N
        ("c_f", 1e300, "1e+300 N.s/m is outside 0 to 1e+06 N.s/m"),
        ("k_f", 1e-300, "1e-300 N/m is outside 100 to 1e+08 N/m"),
        ("m_s", 1.25e7, "12500000.0 kg is outside 1 to 100000 kg"),  # t typed as kg: 1000 x
        ("h_s", 2000.0, "2000.0 m is outside 0.01 to 20 m"),  # mm typed as m
        ("I_sp", 1e-9, "1e-09 kg.m2 is outside 1 to 1e+06 kg.m2"),
        ("speed", 80.0 * 3.6, "288.0 m/s is outside 0.1 to 100 m/s"),  # km/h converted twice
        ("eccentricity", 1e300, "1e+300 m is outside -1000 to 1000 m"),  # numpy overflowed
        ("g", 981.0, "981.0 m/s2 is outside 1 to 30 m/s2"),  # cm/s2
    ],
)
def test_a_parameter_beyond_physical_sense_is_refused_naming_its_range(truck, name, value, words):
    assert truck.initialise(**{name: value}) == ERROR
    assert f"parameter '{name}' = {words}, the range the model admits for" in truck.log[-1]


def test_a_mode_that_grows_is_refused_by_the_eigenvalue_test_in_words_that_say_so(truck):
    """A 0.6 m wheelbase under a 2 m CoG pitches the body over although it is roll-stable:
    refused with the eigenvalue test's own message (it used to say that an overturning
    stiffness 1.717e+05 'exceeds' the roll stiffness 3.861e+05), and the growth rate it names
    is the inverted pendulum's, sqrt((m_s g h' - K_pitch) / I_pitch), within 5 %."""
    from truck9dof_lib.equations import TruckEquations

    values = {**DEFAULTS, "a": 0.3, "b": 0.3}
    roll_stiffness, overturning = TruckEquations(values).roll_stability_margin()
    assert overturning < roll_stiffness  # the roll test passes
    assert truck.initialise(a=0.3, b=0.3) == ERROR
    message = truck.log[-1]
    assert "unstable set-up: the eigenvalue test finds a growing mode" in message
    assert "exceeds" not in message
    rate = float(re.search(r"real part (\S+) 1/s > 0", message)[1])
    arm = values["h_s"] - values["h_rc_f"]  # above the pitch axis (both roll centres 0.6 m)
    pitch_stiffness = 0.0
    for axle, lever in (("f", values["a"]), ("r", values["b"])):
        springs, tyres = (2 * values[k] * lever**2 for k in (f"k_{axle}", f"k_t_{axle}"))
        pitch_stiffness += springs * tyres / (springs + tyres)  # in series
    inertia = values["I_sp"] + values["m_s"] * arm**2
    pendulum = math.sqrt((values["m_s"] * values["g"] * arm - pitch_stiffness) / inertia)
    assert rate == pytest.approx(pendulum, rel=0.05)


def test_a_step_that_diverges_is_discarded_and_no_force_beyond_any_tyre_comes_back(truck):
    """A 10 kg axle on a 1 MN s/m damper is admitted, and its lift-off sub-steps diverge: the
    step came back OK with 1.9e36 N under the front left tyre. Now it is discarded."""
    assert truck.initialise(m_uf=10.0, c_f=1e6) == OK
    before = truck.get("Fz_fl", "Fz_fr", "Fy_f")
    truck.set(road_left=-0.3)  # a 30 cm pothole: the front left wheel drops
    assert truck.status("doStep", 0.0, 1e-3) == DISCARD
    assert "is beyond +-1e+13 N, more than any tyre can carry: the step diverged" in truck.log[-1]
    assert truck.get("Fz_fl", "Fz_fr", "Fy_f") == before


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_the_other_vehicles_refuse_the_same_parameters_and_step_sizes(vehicle_fmus, model):
    vehicle = HandDriven(vehicle_fmus[model])
    assert vehicle.initialise(k_t_f=1e15) == ERROR
    assert "parameter 'k_t_f' = 1000000000000000.0 N/m is outside 100" in vehicle.log[-1]
    vehicle.free()
    vehicle = HandDriven(vehicle_fmus[model])
    assert vehicle.initialise() == OK
    assert vehicle.status("doStep", 0.0, math.inf) == ERROR
    assert "communication step must be a finite number > 0 s, got inf" in vehicle.log[-1]
    assert vehicle.status("doStep", 0.0, 1e-3) == OK
    vehicle.free()


@pytest.mark.parametrize("which", ["python", "native"])
def test_a_refused_step_quotes_why_not_the_events_the_fmu_reports(truck_fmu, native_fmu, which):
    """With logging on an FMU reports events (the static loads, a lift-off) as fmi2OK
    messages; the run's error quotes what made the step fail, not those."""
    from harness.vehicles.fmu_runner import FmuRunError, FmuRunner

    runner = FmuRunner(truck_fmu if which == "python" else native_fmu)
    with pytest.raises(FmuRunError) as failure:
        runner.run(np.zeros(3), np.zeros(3), 11.0)  # beyond the longest step taken, 10 s
    assert "10" in str(failure.value) and "[discard]" in str(failure.value)
    assert "static wheel loads" not in str(failure.value) and "[ok]" not in str(failure.value)
