"""TractorSemitrailer and its variants (fmu_src/multiaxle_lib, docs/semitrailer.md): statics
against hand calculations and global balances, the equaliser, the rigid truck against
Truck9DoF, exact stepping, lift-off, bad input, and the FMUs through fmpy."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import tomllib
from conftest import ROOT
from helpers import HandDriven
from multiaxle_lib.equations import PartsForces, VehicleEquations
from multiaxle_lib.model import vehicle_equations, vehicle_stepper
from multiaxle_lib.vehicle import vehicle_file
from vehicle_fmi.parameters import ParameterError

SIX, FIVE, RIGID = "tractor_semitrailer", "tractor4x2_semitrailer", "rigid_4x2_table_c1"
OK, DISCARD, ERROR = 0, 2, 3
SPEED = 80 / 3.6
STEP = 0.01 / SPEED


def equations(name: str, **overrides):
    vehicle = vehicle_file(name)
    return vehicle_equations(vehicle, dict(vehicle.defaults, **overrides))


def raw(name: str) -> dict:
    """The parameter file as tomllib reads it: the hand calculations use it, not the model."""
    with open(ROOT / "fmu_src" / "multiaxle_lib" / "vehicles" / f"{name}.toml", "rb") as f:
        return tomllib.load(f)


def total_mass(data: dict) -> float:
    bodies = sum(b["m"] + b.get("payload", {}).get("m", 0.0) for b in data["bodies"].values())
    return bodies + sum(a["m"] for a in data["axles"])


def per_axle(fz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return fz[0::2], fz[1::2]


# ----- statics ------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", [SIX, FIVE, RIGID])
@pytest.mark.parametrize("crossfall", [0.0, 0.02, 0.05])
def test_wheel_loads_sum_to_the_normal_weight_and_lateral_reactions_to_its_lateral_part(
    name, crossfall
):
    eq = equations(name, crossfall=crossfall)
    weight = total_mass(raw(name)) * 9.81
    psi = math.atan(crossfall)
    assert eq.static_wheel_loads().sum() == pytest.approx(weight * math.cos(psi), rel=1e-9)
    lateral = sum(eq.static_lateral_reaction(i) for i in range(eq.n_axles))
    assert lateral == pytest.approx(-weight * math.sin(psi), rel=1e-9, abs=1e-6)


def trailer_by_hand(data: dict) -> tuple[float, float, float]:
    """(trailer weight [N], its CoG station, axle-group centre station) from the file."""
    body = data["bodies"]["trailer"]
    payload = body["payload"]
    mass = body["m"] + payload["m"]
    x = (body["m"] * body["x"] + payload["m"] * payload["x"]) / mass
    stations = [a["x"] for a in data["axles"] if a["body"] == "trailer"]
    return mass * 9.81, x, sum(stations) / len(stations)


@pytest.mark.parametrize("name", [SIX, FIVE])
def test_fifth_wheel_load_is_the_trailer_moment_balance_about_its_ideal_equaliser(name):
    """With an ideal equaliser the tridem's resultant acts at its centre, so the kingpin load is
    W (x_group - x_cog) / (x_group - x_kingpin), computed here from the file alone."""
    data = raw(name)
    weight, x_cog, x_group = trailer_by_hand(data)
    x_kingpin = data["coupling"]["x"]
    expected = weight * (x_group - x_cog) / (x_group - x_kingpin)
    group = len(data["groups"])  # the tridem is the last group
    eq = equations(name, **{f"group{group}_load_sharing": 1.0})
    assert eq.coupling_load == pytest.approx(expected, rel=1e-9)
    # ... and the tractor's axles carry its own weight plus that load, by moment balance too.
    left, right = per_axle(eq.static_wheel_loads())
    tractor = [i for i, a in enumerate(data["axles"]) if a["body"] == "tractor"]
    tractor_weight = data["bodies"]["tractor"]["m"] + sum(data["axles"][i]["m"] for i in tractor)
    carried = sum(left[i] + right[i] for i in tractor)
    assert carried == pytest.approx(tractor_weight * 9.81 + expected, rel=1e-9)


def test_without_sharing_the_trailer_is_in_vertical_and_moment_equilibrium():
    data = raw(SIX)
    eq = equations(SIX)
    weight, x_cog, _ = trailer_by_hand(data)
    trailer = [i for i, a in enumerate(data["axles"]) if a["body"] == "trailer"]
    springs = [eq.axle_spring_load(i) for i in trailer]
    stations = [data["axles"][i]["x"] for i in trailer]
    x_kingpin = data["coupling"]["x"]
    assert eq.coupling_load + sum(springs) == pytest.approx(weight, rel=1e-12)
    moment = eq.coupling_load * (x_kingpin - x_cog) + sum(
        f * (x - x_cog) for f, x in zip(springs, stations)
    )
    assert abs(moment) < 1e-9 * weight * 10.0


def global_roll_balance(eq) -> tuple[float, float]:
    """Both sides of the roll-moment balance of the whole vehicle at rest, about the
    centreline at ground level: sum y_t F_t over the wheels = sum m (g_n y_m + g_y h_m) over
    the masses, with the lateral positions y of the deformed configuration (wheel centres and
    CoGs) taken from the static state. An independent check of the overturning terms: their
    sign or size wrong, and the tyre forces no longer balance gravity's moment."""
    parts, rows = eq.parts, eq.rows
    x = eq.static_state(np.zeros(2 * eq.n_axles))
    q = np.zeros(eq.n_q)
    q[list(eq.position_index)] = x[: len(eq.position_index)]
    fz = eq.static_wheel_loads()
    lhs = 0.0
    for i, (axle, ax) in enumerate(zip(parts.axles, rows["axles"])):
        y_centre = ax["Y"] @ q  # axle CoG = wheel-centre line
        lhs += axle.half_track * (fz[2 * i] - fz[2 * i + 1]) + y_centre * (
            fz[2 * i] + fz[2 * i + 1]
        )
        # the couple within each dual pair (its tyres spread about the pair's centre)
        lhs += -eq.dual_roll_stiffness(i) * (ax["roll"] @ q)
    g_n, g_y = eq.g_normal, eq.g_lateral
    rhs = 0.0
    for body, y in zip(parts.bodies, rows["Y"]):
        rhs += body.m * (g_n * (y @ q + body.e) + g_y * body.h)
    for axle, ax in zip(parts.axles, rows["axles"]):
        rhs += axle.m * (g_n * (ax["Y"] @ q) + g_y * axle.h_u)
    return lhs, rhs


@pytest.mark.parametrize("name", [SIX, FIVE, RIGID])
@pytest.mark.parametrize("case", [{"crossfall": 0.001}, {"crossfall": 0.05}, {"eccentricity": 0.1}])
def test_tyre_forces_balance_the_roll_moment_of_gravity_on_the_deformed_vehicle(name, case):
    overrides = {"crossfall": case.get("crossfall", 0.0)}
    if "eccentricity" in case:
        key = "truck_e" if name == RIGID else "trailer_payload_e"
        overrides[key] = case["eccentricity"]
    eq = equations(name, **overrides)
    lhs, rhs = global_roll_balance(eq)
    # first order exact: the residual is second order in the small angles (<< 1e-4 of it)
    assert lhs == pytest.approx(rhs, rel=2e-4 if overrides["crossfall"] > 0.01 else 1e-5)
    assert abs(rhs) > 100.0


@pytest.mark.parametrize("name", [SIX, FIVE])
def test_crossfall_moves_load_to_the_low_side_monotonically_keeping_axle_sums(name):
    transfers, sums = [], []
    for crossfall in (0.0, 0.01, 0.02, 0.03, 0.05):
        left, right = per_axle(equations(name, crossfall=crossfall).static_wheel_loads())
        transfers.append(left - right)
        sums.append((left + right) / math.cos(math.atan(crossfall)))
    transfers = np.array(transfers)
    assert np.all(np.abs(transfers[0]) < 1e-6)
    assert np.all(np.diff(transfers, axis=0) > 0.0)  # positive crossfall: left side lower
    # per-axle sums scale with cos(psi); what is left is the pitch coupling of the crossfall's
    # overturning terms, second order in psi
    assert np.max(np.abs(np.array(sums) / sums[0] - 1.0)) < 1e-4


def tyre_roll_moment(eq) -> float:
    """Roll moment of the tyre forces about each axle's centreline: the wheel stations'
    forces at +-T and the couple within each dual pair."""
    x = eq.static_state(np.zeros(2 * eq.n_axles))
    q = np.zeros(eq.n_q)
    q[list(eq.position_index)] = x[: len(eq.position_index)]
    left, right = per_axle(eq.static_wheel_loads())
    moment = 0.0
    for i, (axle, ax) in enumerate(zip(eq.parts.axles, eq.rows["axles"])):
        moment += axle.half_track * (left[i] - right[i])
        moment += -eq.dual_roll_stiffness(i) * (ax["roll"] @ q)
    return moment


@pytest.mark.parametrize("name", [SIX, FIVE])
def test_with_rigid_suspension_tyres_and_coupling_the_transfer_is_the_rigid_body_value(name):
    """Stiffen springs, tyres and the fifth wheel 1000-fold: the sum of the axles' roll moments
    tends to the rigid-body value sum m g sin(psi) h, the lateral shifts of the CoGs vanishing."""
    data = raw(name)
    crossfall = 0.05
    stiff = {"crossfall": crossfall, "coupling_k_roll": 1e9}
    for i in range(1, len(data["axles"]) + 1):
        stiff[f"axle{i}_k"] = 1e3 * data["axles"][i - 1]["k"]
        stiff[f"axle{i}_k_t"] = 1e3 * data["axles"][i - 1]["k_t"]
    vehicle = vehicle_file(name)
    values = dict(vehicle.defaults, **stiff)  # beyond the admitted ranges on purpose
    eq = VehicleEquations(vehicle.parts(values), values)
    g_y = 9.81 * math.sin(math.atan(crossfall))
    rigid = sum(b.m * g_y * b.h for b in eq.parts.bodies) + sum(
        a.m * g_y * a.h_u for a in eq.parts.axles
    )
    assert tyre_roll_moment(eq) == pytest.approx(rigid, rel=2e-3)
    soft_moment = tyre_roll_moment(equations(name, crossfall=crossfall))
    assert soft_moment > rigid * 1.02  # the compliant vehicle leans toward the low side


def test_the_rigid_truck_from_parts_is_truck9dof():
    """The element assembly against the hand-derived Truck9DoF (docs/model.md): the same
    matrices from the Table C.1 parameter file."""
    from truck9dof_lib.equations import TruckEquations
    from truck9dof_lib.parameters import DEFAULTS

    for crossfall, ecc in ((0.0, 0.0), (0.0, 0.12)):
        eq = equations(RIGID, crossfall=crossfall, truck_e=ecc)
        truck = TruckEquations(dict(DEFAULTS, crossfall=crossfall, eccentricity=ecc))
        for name in ("A", "B", "c", "Cz", "Dz", "fz0", "tyre_force_input"):
            ours, theirs = getattr(eq, name), getattr(truck, name)
            assert ours.shape == theirs.shape
            np.testing.assert_allclose(
                ours, theirs, rtol=0, atol=1e-9 * max(np.abs(theirs).max(), 1.0)
            )
    # On crossfall the overturning terms here carry the normal load W cos(psi), Truck9DoF's
    # roll terms the design load W: 0.12 % of them at 5 %, a few newtons of transfer.
    eq = equations(RIGID, crossfall=0.05)
    truck = TruckEquations(dict(DEFAULTS, crossfall=0.05))
    ours = eq.static_wheel_loads()
    theirs = truck.Cz @ truck.static_state(np.zeros(4)) + truck.fz0
    np.testing.assert_allclose(ours, theirs, rtol=5e-4)


# ----- load sharing -------------------------------------------------------------------------------
def test_an_ideal_equaliser_shares_a_bump_under_one_tridem_axle_with_its_neighbours():
    bump = np.zeros(12)
    bump[8:10] = 0.03  # 30 mm under axle 5, both wheels, held
    shared = equations(SIX, group2_load_sharing=1.0)
    apart = equations(SIX, group2_load_sharing=0.0)
    s_left, _ = per_axle(shared.static_wheel_loads(bump))
    a_left, _ = per_axle(apart.static_wheel_loads(bump))
    s0, _ = per_axle(shared.static_wheel_loads())
    # equaliser: the three springs carry equal loads whatever the road, so do the tyres
    # (equal axle masses): the bumped axle's extra load goes to its neighbours
    np.testing.assert_allclose(s_left[3:6], s_left[3:6].mean(), rtol=1e-9)
    np.testing.assert_allclose(s_left[3:6] - s0[3:6], (s_left[3:6] - s0[3:6]).mean(), atol=1e-6)
    # separate springs: the bumped axle takes 2 k_s k_t / (k_s + 2 k_t)-ish of 30 mm more,
    # its neighbours less
    assert a_left[4] - a_left[3] > 5e3 and a_left[4] - a_left[5] > 5e3
    # the group as a whole takes (nearly) the same extra load either way
    assert abs(s_left[3:6].sum() - a_left[3:6].sum()) < 0.1 * (a_left[4] - a_left[3])


def test_partial_sharing_lies_between_and_the_tilting_mode_softens():
    bump = np.zeros(12)
    bump[8:10] = 0.03
    spread = []
    for share in (0.0, 0.5, 1.0):
        left, _ = per_axle(equations(SIX, group2_load_sharing=share).static_wheel_loads(bump))
        spread.append(left[4] - left[3])
    assert spread[0] > spread[1] > spread[2] and abs(spread[2]) < 1e-6


# ----- stability, stepping, lift-off --------------------------------------------------------------
@pytest.mark.parametrize("name", [SIX, FIVE])
def test_the_defaults_are_stable_by_the_eigenvalue_test(name):
    eq = equations(name)
    assert np.max(np.linalg.eigvals(eq.A).real) < -0.1


#: 20 t of payload 12 m up: gravity's overturning stiffness beats the roll stiffness
TOPPLING = {"trailer_payload_m": 20000.0, "trailer_payload_h": 12.0}


def test_a_set_up_that_rolls_over_is_refused():
    with pytest.raises(ParameterError, match="eigenvalue test|cannot stand"):
        vehicle_stepper(vehicle_file(SIX), dict(vehicle_file(SIX).defaults, **TOPPLING))


def drive(stepper, left, right, step_s, every=1):
    stepper.start(left[0], right[0])
    out = [stepper.outputs]
    t = 0.0
    for k in range(1, len(left)):
        stepper.step(t, step_s, left[k - 1], right[k - 1])
        t += step_s
        if k % every == 0:
            out.append(stepper.outputs)
    return np.array(out)


def test_the_step_is_exact_halving_it_changes_nothing():
    vehicle = vehicle_file(SIX)
    rng = np.random.default_rng(3)
    coarse = 2.0e-3
    n = 600
    left, right = rng.normal(0, 0.004, n), rng.normal(0, 0.004, n)
    values = dict(vehicle.defaults, crossfall=0.03, trailer_payload_e=0.1)
    a = drive(vehicle_stepper(vehicle, values), left, right, coarse)
    b = drive(
        vehicle_stepper(vehicle, values),
        np.repeat(left, 2),
        np.repeat(right, 2),
        coarse / 2,
        every=2,
    )
    # the delayed axles' switches fall inside the steps at their exact places in both runs
    assert a.shape == b.shape
    scale = np.abs(a[:, :12]).max()
    np.testing.assert_allclose(b[:, :12], a[:, :12], rtol=0, atol=1e-9 * scale)


def test_a_large_bump_lifts_wheels_without_failing_and_the_vehicle_settles_again():
    vehicle = vehicle_file(SIX)
    stepper = vehicle_stepper(vehicle, dict(vehicle.defaults, crossfall=0.05))
    n = int(20.0 / STEP)  # the slowest mode (lateral drift on the relaxing tyres): 2.7 s
    left = np.zeros(n)
    left[100:130] = 0.15  # a 15 cm kerb-like bump, 0.3 m long, under the left wheels
    out = drive(stepper, left, np.zeros(n), STEP, every=10)
    assert stepper.liftoff_time_s > 0.0 and out[-1, -1] == stepper.liftoff_time_s
    assert np.all(np.isfinite(out)) and np.all(out[:, :12] >= 0.0)
    assert np.min(out[:, :12]) == 0.0  # some wheel was off the road
    rest = vehicle_equations(vehicle, dict(vehicle.defaults, crossfall=0.05)).static_wheel_loads()
    np.testing.assert_allclose(out[-1, :12], rest, rtol=0, atol=0.01 * rest.max())


def test_liftoff_substeps_stay_stable_with_the_stiffest_elements():
    """RK4 sub-steps of 0.1 ms against the fastest mode of the model (no stiff constraint
    elements: the fifth wheel is built into the coordinates)."""
    eq = equations(SIX)
    fastest = np.max(np.abs(np.linalg.eigvals(eq.A)))
    assert fastest * 1e-4 < 2.0  # RK4's real-axis stability limit is 2.78


# ----- the FMUs -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def semitrailer_fmus(tmp_path_factory) -> dict[str, Path]:
    import build

    dest = tmp_path_factory.mktemp("semitrailer")
    return {
        name: build.build(name, build.fmu_sources()[name], dest)
        for name in ("TractorSemitrailer", "Tractor4x2Semitrailer")
    }


def run_fmu(path, left, right, step, parameters=None, unzip_dir=None):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = [v.name for v in md.modelVariables if v.causality == "output"]
    directory = unzip_dir or extract(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=directory,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="t",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for key, value in (parameters or {}).items():
        fmu.setReal([vr[key]], [value])
    fmu.setReal([vr["road_left"], vr["road_right"]], [left[0], right[0]])
    fmu.exitInitializationMode()
    outputs = [vr[n] for n in names]
    rows = [fmu.getReal(outputs)]
    t = 0.0
    for k in range(1, len(left)):
        fmu.setReal([vr["road_left"], vr["road_right"]], [left[k - 1], right[k - 1]])
        fmu.doStep(t, step)
        t += step
        rows.append(fmu.getReal(outputs))
    fmu.terminate()
    fmu.freeInstance()
    if unzip_dir is None:
        shutil.rmtree(directory, ignore_errors=True)
    return names, np.array(rows)


@pytest.mark.parametrize(
    ("fmu", "name"), [("TractorSemitrailer", SIX), ("Tractor4x2Semitrailer", FIVE)]
)
def test_the_fmu_declares_the_axle_layout_ships_its_file_and_runs(semitrailer_fmus, fmu, name):
    from fmpy import read_model_description

    path = semitrailer_fmus[fmu]
    data = raw(name)
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    n = len(data["axles"])
    for i, axle in enumerate(data["axles"], start=1):
        assert float(variables[f"x_axle_{i}"].start) == axle["x"]
        assert variables[f"x_axle_{i}"].variability == "fixed"
    wheels = [f"Fz_{i}{s}" for i in range(1, n + 1) for s in "lr"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs[: 2 * n] == wheels and outputs[-1] == "liftoff_time"
    with zipfile.ZipFile(path) as archive:
        assert any(e.endswith(f"/vehicles/{name}.toml") for e in archive.namelist())
    steps = 400
    names, out = run_fmu(path, np.zeros(steps), np.zeros(steps), STEP, {"crossfall": 0.02})
    rest = equations(name, crossfall=0.02).static_wheel_loads()
    np.testing.assert_allclose(out[:, : 2 * n], np.tile(rest, (steps, 1)), rtol=1e-9)


def test_the_fmu_reads_its_parameter_file_from_its_resources(semitrailer_fmus, tmp_path):
    """Edit the payload in the extracted FMU's copy of the file: the FMU's static loads
    follow (its modules are renamed inside the FMU, so nothing of fmu_src/ is imported)."""
    with zipfile.ZipFile(semitrailer_fmus["TractorSemitrailer"]) as archive:
        archive.extractall(tmp_path)
    (toml,) = tmp_path.glob("resources/multiaxle_lib_*/vehicles/tractor_semitrailer.toml")
    text = toml.read_text()
    assert "m = 6400.0 " in text
    toml.write_text(text.replace("m = 6400.0 ", "m = 9400.0 "))
    # in a process of its own: this one has imported the FMU's modules from another copy
    script = f"""
import sys
sys.path.insert(0, {str(ROOT / "tests")!r})
from test_semitrailer import run_fmu
import numpy as np
_, out = run_fmu({str(semitrailer_fmus["TractorSemitrailer"])!r}, np.zeros(3), np.zeros(3), 1e-3,
                 unzip_dir={str(tmp_path)!r})
print(repr(float(out[0, :12].sum())))
"""
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=ROOT / "tests",
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    heavier = total_mass(raw(SIX)) + 3000.0
    assert float(done.stdout.split()[-1]) == pytest.approx(heavier * 9.81, rel=1e-9)


@pytest.fixture
def semitrailer(semitrailer_fmus):
    instance = HandDriven(semitrailer_fmus["TractorSemitrailer"])
    yield instance
    instance.free()


@pytest.mark.parametrize(
    ("parameters", "words"),
    [
        ({"tractor_m": -1.0}, "parameter 'tractor_m' must be > 0 kg, got -1.0"),
        ({"axle4_k_t": 0.0}, "parameter 'axle4_k_t' must be > 0"),
        ({"crossfall": 0.5}, "parameter 'crossfall' = 0.5 is beyond"),
        ({"x_axle_3": 4.0}, "parameter 'x_axle_3' = 4.0 m must lie behind axle 2"),
        ({"group2_load_sharing": 1.5}, "parameter 'group2_load_sharing' = 1.5"),
        (TOPPLING, "eigenvalue test|cannot stand"),
    ],
)
def test_a_refused_set_up_is_fmi2error_naming_the_parameter(semitrailer, parameters, words):
    import re

    assert semitrailer.initialise(**parameters) == ERROR
    assert re.search(words, semitrailer.log[-1]), semitrailer.log[-1]
    assert semitrailer.status("doStep", 0.0, 1e-3) == ERROR


@pytest.mark.parametrize("bad", [np.nan, np.inf, 1e300])
def test_a_road_that_is_no_height_is_discarded_and_outputs_hold(semitrailer, bad):
    assert semitrailer.initialise() == OK
    assert semitrailer.status("doStep", 0.0, 1e-3) == OK
    before = semitrailer.get("Fz_1l", "Fz_6r", "roll_trailer")
    semitrailer.set(road_left=bad)
    assert semitrailer.status("doStep", 1e-3, 1e-3) == DISCARD
    assert "is not a road height" in semitrailer.log[-1]
    assert semitrailer.get("Fz_1l", "Fz_6r", "roll_trailer") == before
    semitrailer.set(road_left=0.0)
    assert semitrailer.status("doStep", 1e-3, 1e-3) == OK


def test_parameters_are_fixed_after_initialisation(semitrailer):
    assert semitrailer.initialise() == OK
    assert semitrailer.set(trailer_payload_h=2.5) == ERROR
    assert "fixed" in semitrailer.log[-1]


def test_the_element_evaluation_runs_on_sympy_symbols():
    """What a generated C twin would start from (fmu_src/native/generate.py does it for the
    truck): the same matrices with parameters as symbols."""
    import sympy

    vehicle = vehicle_file(SIX)
    symbols = {n: sympy.Symbol(n, real=True) for n in ("crossfall", "trailer_payload_h")}
    symbolic = PartsForces(vehicle.parts(dict(vehicle.defaults, **symbols)), functions=sympy)
    numeric = PartsForces(vehicle.parts(dict(vehicle.defaults, crossfall=0.03)))
    at = {symbols["crossfall"]: 0.03, symbols["trailer_payload_h"]: 2.0}
    for key, matrix in symbolic.matrices().items():
        value = np.array(sympy.Matrix(matrix).subs(at).evalf(), dtype=float).reshape(matrix.shape)
        expected = numeric.matrices()[key]
        np.testing.assert_allclose(value, expected, rtol=0, atol=1e-8 * np.abs(expected).max())
