"""The family of vehicle FMUs under one contract: QuarterCar and PitchPlane beside Truck9DoF.

Statics against Tables E.1-E.3 for all three; each new model against its closed-form
frequency response on a sinusoidal road; PitchPlane against Truck9DoF where the two must agree;
FMI compliance and bad input as for Truck9DoF.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from helpers import HandDriven, appendix_e, published_static_loads

from harness.vehicles.contract import TYRE_FORCES, check_contract
from harness.vehicles.fmu_runner import FmuRunner, FmuSetupError

MODELS = ("Truck9DoF", "QuarterCar", "PitchPlane")
SPEED = 80 / 3.6
STEP = 0.01 / SPEED


@pytest.fixture(scope="module")
def runners(vehicle_fmus):
    return {name: FmuRunner(vehicle_fmus[name]) for name in MODELS}


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("crossfall_pct", [0, 2, 5])
def test_static_loads_are_those_of_tables_e1_to_e3(runners, model, crossfall_pct):
    out = runners[model].run(np.zeros(50), np.zeros(50), STEP, {"crossfall": crossfall_pct / 100})
    ours = [out.outputs[name][-1] for name in TYRE_FORCES]
    assert ours == pytest.approx(published_static_loads(crossfall_pct), rel=1e-3)
    if crossfall_pct:  # Eq. 35, Table E.3
        rows = appendix_e("E.3")
        rows = rows[(rows.crossfall_pct == crossfall_pct) & (rows.iri == 0.5)]
        for axle, (left, right) in (("front", ours[:2]), ("rear", ours[2:])):
            ours_pd = 100 * (left - right) / ((left + right) / 2)
            assert ours_pd == pytest.approx(rows[rows.group == axle].value.median(), abs=0.1)


def _amplitude(signal: np.ndarray, time_s: np.ndarray, frequency_hz: float) -> complex:
    """Complex amplitude of signal at frequency_hz, by least squares over whole periods."""
    omega = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.cos(omega * time_s), np.sin(omega * time_s), np.ones_like(time_s)])
    (cos, sin, _), *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return complex(cos, -sin)


def _sinusoid_response(runner, frequency_hz: float, parameters=None, amplitude_m: float = 0.002):
    """Drive the left track with a sinusoid; the steady-state complex amplitudes of Fz_fl and
    Fz_rl, the road read at the start of each step (FMI holds it over the step); parameters:
    the FMU's, beside its defaults."""
    seconds = 20.0
    n = int(round(seconds / STEP))
    time_s = np.arange(n) * STEP
    left = amplitude_m * np.sin(2 * np.pi * frequency_hz * time_s)
    out = runner.run(left, np.zeros(n), STEP, parameters).outputs
    t = np.arange(n + 1) * STEP
    keep = t > 14.0  # past the transient: the body mode (1.3 Hz, damping ratio 0.1) decays in 1 s
    # A sin(w t) has the complex amplitude -i A; held over each step it lags half a step.
    # (An output read at the end of a step carries the road term k_t u of the input held
    # over that step, half a step later again: END_OF_STEP in the expected values.)
    road = -1j * amplitude_m * np.exp(-1j * 2 * np.pi * frequency_hz * STEP / 2)
    return {
        name: _amplitude(out[name][keep], t[keep], frequency_hz) / road
        for name in ("Fz_fl", "Fz_rl")
    }


@pytest.mark.parametrize("frequency_hz", [1.2, 3.0, 10.5])
def test_quarter_car_tyre_force_matches_its_two_dof_transfer_function(runners, frequency_hz):
    """m_s z_s'' = -k (z_s - z_u) - c (z_s' - z_u'); m_u z_u'' = -(that) + k_t (z_r - z_u):
    the front left corner's dynamic tyre force per metre of road, closed form."""
    p = runners["QuarterCar"].defaults()
    m_s = p["m_s"] * p["b"] / (p["a"] + p["b"]) / 2
    m_u, k, c, k_t = p["m_uf"] / 2, p["k_f"], p["c_f"], p["k_t_f"]
    s = 2j * np.pi * frequency_hz
    suspension = k + c * s
    body = suspension / (m_s * s**2 + suspension)  # z_s / z_u
    wheel = k_t / (m_u * s**2 + suspension * (1 - body) + k_t)  # z_u / z_r
    expected = k_t * (_end_of_step(s) - wheel)
    response = _sinusoid_response(runners["QuarterCar"], frequency_hz)
    assert abs(response["Fz_fl"]) == pytest.approx(abs(expected), rel=2e-3)
    assert np.angle(response["Fz_fl"] / expected) == pytest.approx(0.0, abs=0.01)
    # The rear left corner sees the same road a wheelbase later: same gain, delayed phase.
    delay = (p["a"] + p["b"]) / SPEED
    rear_expected = _quarter_car_rear(p, s) * np.exp(-s * delay)
    assert abs(response["Fz_rl"]) == pytest.approx(abs(rear_expected), rel=2e-3)
    assert np.angle(response["Fz_rl"] / rear_expected) == pytest.approx(0.0, abs=0.01)


def _end_of_step(s: complex) -> complex:
    """The road term of an output read at the end of its step, against the held input."""
    return np.exp(-s * STEP / 2)


def _quarter_car_rear(p, s):
    m_s = p["m_s"] * p["a"] / (p["a"] + p["b"]) / 2
    m_u, k, c, k_t = p["m_ur"] / 2, p["k_r"], p["c_r"], p["k_t_r"]
    suspension = k + c * s
    body = suspension / (m_s * s**2 + suspension)
    return k_t * (_end_of_step(s) - k_t / (m_u * s**2 + suspension * (1 - body) + k_t))


@pytest.mark.parametrize("frequency_hz", [1.2, 3.0, 10.5])
@pytest.mark.parametrize("half_car", ["project", "textbook"])
def test_pitch_plane_tyre_forces_match_the_half_car_frequency_response(
    runners, frequency_hz, half_car
):
    """The left path as a 4-DoF half-car (bounce, pitch, two axle halves), its rear input
    delayed by L/V: (K - w^2 M + i w C) q = f, solved at one frequency. The project's pitches
    about the pitch axis with the gravity term of docs/model.md section 10; the textbook one
    (half_car = 1) about the CoG with I_sp/2 and no gravity term."""
    p = runners["PitchPlane"].defaults()
    a, b = p["a"], p["b"]
    h_pitch = (b * p["h_rc_f"] + a * p["h_rc_r"]) / (a + b)
    arm = p["h_s"] - h_pitch if half_car == "project" else 0.0
    mass = np.diag(
        [p["m_s"] / 2, (p["I_sp"] + p["m_s"] * arm**2) / 2, p["m_uf"] / 2, p["m_ur"] / 2]
    )
    stiffness, damping = np.zeros((4, 4)), np.zeros((4, 4))
    stiffness[1, 1] = -p["m_s"] / 2 * p["g"] * arm
    for x, k, c, k_t, wheel in (
        (a, p["k_f"], p["c_f"], p["k_t_f"], 2),
        (-b, p["k_r"], p["c_r"], p["k_t_r"], 3),
    ):
        lever = np.zeros(4)
        lever[[0, 1, wheel]] = 1.0, -x, -1.0
        stiffness += k * np.outer(lever, lever)
        damping += c * np.outer(lever, lever)
        stiffness[wheel, wheel] += k_t
    s = 2j * np.pi * frequency_hz
    road = np.array([1.0, np.exp(-s * (a + b) / SPEED)])  # front, rear heights per metre
    force = np.zeros(4, complex)
    force[2], force[3] = p["k_t_f"] * road[0], p["k_t_r"] * road[1]
    q = np.linalg.solve(stiffness + s * damping + s**2 * mass, force)
    direct = road * _end_of_step(s)
    expected = {"Fz_fl": p["k_t_f"] * (direct[0] - q[2]), "Fz_rl": p["k_t_r"] * (direct[1] - q[3])}
    response = _sinusoid_response(
        runners["PitchPlane"], frequency_hz, {"half_car": float(half_car == "textbook")}
    )
    for name in expected:
        assert abs(response[name]) == pytest.approx(abs(expected[name]), rel=2e-3), name
        assert np.angle(response[name] / expected[name]) == pytest.approx(0.0, abs=0.01), name


def test_pitch_plane_is_the_truck_where_nothing_rolls(runners):
    """Identical tracks, no crossfall, no eccentric load: Truck9DoF does not roll, and its
    pitch-plane motion is PitchPlane's, to round-off."""
    from harness.road.generator import RoadSpec, generate

    road = generate(RoadSpec(iri=4.0, seed=5, length_m=150.0))
    truck = runners["Truck9DoF"].run(road.left, road.left, STEP).outputs
    plane = runners["PitchPlane"].run(road.left, road.left, STEP).outputs
    for name in (*TYRE_FORCES, "pitch_s"):
        scale = np.max(np.abs(truck[name])) or 1.0
        assert np.max(np.abs(truck[name] - plane[name])) < 1e-9 * scale, name
    assert np.std(truck["Fz_fl"]) > 500  # a real test: the road excites the truck


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_the_result_does_not_depend_on_the_communication_step(runners, model):
    """Exact stepping: a staircase road sampled at 0.25 ms or held in 1 ms steps, same forces."""
    rng = np.random.default_rng(3)
    coarse = rng.normal(0, 0.003, (2, 400))  # held over 1 ms steps
    fine = np.repeat(coarse, 4, axis=1)  # the same staircase in 0.25 ms steps
    a = runners[model].run(coarse[0], coarse[1], 1e-3).outputs
    b = runners[model].run(fine[0], fine[1], 2.5e-4).outputs
    for name in TYRE_FORCES:
        assert a[name] == pytest.approx(b[name][::4], abs=1e-6), name


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_a_wheel_that_leaves_the_road_carries_0_newton(runners, model):
    left = np.where((np.arange(3000) > 300) & (np.arange(3000) < 320), 0.12, 0.0)  # a kerb
    out = runners[model].run(left, np.zeros(3000), STEP).outputs
    assert np.min(out["Fz_fl"]) == 0.0 and out["liftoff_time"][-1] > 0
    assert np.all(np.isfinite(out["Fz_fl"]))


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_fmi_validators_and_the_contract(vehicle_fmus, model):
    fmu = vehicle_fmus[model]
    assert validate_fmu(str(fmu)) == []
    check = check_contract(read_model_description(str(fmu)), fmu.name)
    assert check.has_liftoff and len(check.diagnostics) == 8
    md = read_model_description(str(fmu))
    truck = read_model_description(str(vehicle_fmus["Truck9DoF"])).modelVariables
    own = {"static_loads", "Fz_given_fl", "Fz_given_fr", "Fz_given_rl", "Fz_given_rr"}
    own |= {"half_car"} if model == "PitchPlane" else set()
    assert {v.name for v in md.modelVariables if v.causality == "parameter"} == own | {
        v.name for v in truck if v.causality == "parameter"
    }
    absent = {v.name: v.description for v in md.modelVariables}["roll_s"]
    assert absent.startswith("0: ")  # a diagnostic without physics says so
    fmutool = shutil.which("fmutool") or str(ROOT / ".venv" / "bin" / "fmutool")
    done = subprocess.run(
        [fmutool, "-input", str(fmu), "-check"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0 and "compliant with FMI-2.0" in done.stdout + done.stderr


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_bad_input_as_for_the_truck(vehicle_fmus, model):
    truck = HandDriven(vehicle_fmus[model])
    assert truck.initialise(m_s=-1.0) == 3
    assert "parameter 'm_s' must be > 0" in truck.log[-1]
    truck.free()
    truck = HandDriven(vehicle_fmus[model])
    truck.fmu.setupExperiment(startTime=0.0)
    truck.fmu.enterInitializationMode()
    assert truck.get(*TYRE_FORCES) == pytest.approx(published_static_loads(0), rel=1e-3)
    assert truck.status("exitInitializationMode") == 0
    assert truck.set(speed=10.0) == 3 and "is fixed" in truck.log[-1]
    truck.set(road_left=math.nan)
    assert truck.status("doStep", 0.0, 1e-3) == 2
    truck.set(road_left=0.0)
    assert truck.status("doStep", 0.0, 1e-3) == 0
    truck.free()
    with pytest.raises(FmuSetupError, match="cannot stand"):
        FmuRunner(vehicle_fmus[model]).run(np.zeros(5), np.zeros(5), 1e-3, {"eccentricity": 0.9})


@pytest.mark.slow
@pytest.mark.parametrize("model", MODELS)
def test_runs_under_libcosim_like_under_fmpy(vehicle_fmus, runners, model):
    """The README's libcosim example gives the forces fmpy gives for the same scenario."""
    done = subprocess.run(
        [
            sys.executable,
            str(ROOT / "docs" / "examples" / "run_with_libcosim.py"),
            str(vehicle_fmus[model]),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    cosim = [float(v) for v in done.stdout.split(":")[-1].split()]
    left = np.where(np.arange(2000) >= 200, 0.01, 0.0)
    out = runners[model].run(left, np.zeros(2000), 5e-4, {"crossfall": 0.02}).outputs
    # libcosim applies the override at the step it was made, fmpy one step later at most.
    assert cosim == pytest.approx([out[f][-1] for f in TYRE_FORCES], rel=2e-3)
    assert cosim[0] > cosim[1]
