"""The vehicle FMUs' road geometry inputs, road_crossfall and road_curvature (docs/model.md,
section 11), checked against rigid-body statics and against the crossfall parameter.

Every model of the project is driven through the harness's FmuRunner, as a user's run is.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import SPEED_80

from harness.vehicles.fmu_runner import FmuRunError, FmuRunner, FmuSetupError, RunInputError

G = 9.81
SPACING_M = 0.25
STEP_S = SPACING_M / SPEED_80
MODELS = ("Truck9DoF", "QuarterCar", "PitchPlane", "TractorSemitrailer", "Tractor4x2Semitrailer")
ROLLING = ("Truck9DoF", "TractorSemitrailer", "Tractor4x2Semitrailer")  # models with roll


@pytest.fixture(scope="module")
def runners(vehicle_fmus) -> dict[str, FmuRunner]:
    return {name: FmuRunner(vehicle_fmus[name]) for name in MODELS}


def rough_road(samples: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A random-walk dual track, rough enough to excite every mode [m]."""
    rng = np.random.default_rng(seed)
    left = np.cumsum(rng.normal(0.0, 0.002, samples))
    return left, left + rng.normal(0.0, 0.002, samples)


def transfer(forces: dict[str, np.ndarray]) -> np.ndarray:
    """Sum over axles of the left minus the right wheel force, per sample [N]."""
    labels = list(forces)
    return sum(forces[left] - forces[right] for left, right in zip(labels[::2], labels[1::2]))


def total(forces: dict[str, np.ndarray]) -> np.ndarray:
    return sum(forces.values())


@pytest.mark.parametrize("model", MODELS)
def test_every_model_declares_the_geometry_inputs(runners, model):
    runner = runners[model]
    assert runner.layout.geometry_inputs == ("road_crossfall", "road_curvature")
    units = {runner.variables[n].unit for n in runner.layout.geometry_inputs}
    assert units == {"1", "1/m"}


@pytest.mark.parametrize("model", MODELS)
def test_a_constant_road_crossfall_is_the_crossfall_parameter(runners, model):
    """The operating point is the crossfall at the start: a constant input is that parameter."""
    runner = runners[model]
    left, right = rough_road(3000)
    by_parameter = runner.drive(left, right, STEP_S, SPEED_80, 0.04)
    geometry = (np.full(left.size, 0.04), np.zeros(left.size))
    by_input = runner.drive(left, right, STEP_S, SPEED_80, 0.0, geometry=geometry)
    for label, force in by_parameter.forces.items():
        np.testing.assert_allclose(by_input.forces[label], force, rtol=1e-12, atol=0)


@pytest.mark.parametrize("model", MODELS)
def test_zero_geometry_is_the_run_without_it(runners, model):
    runner = runners[model]
    left, right = rough_road(2000, seed=1)
    plain = runner.drive(left, right, STEP_S, SPEED_80, 0.02)
    zeros = (np.zeros(left.size), np.zeros(left.size))
    with_zero = runner.drive(left, right, STEP_S, SPEED_80, 0.02, geometry=zeros)
    for label, force in plain.forces.items():
        assert np.array_equal(with_zero.forces[label], force)


def steady_curve(runner, crossfall, curvature_1_m, speed_m_s, seconds=6.0):
    """Forces at the end of a run on a flat road with a constant curvature from the start."""
    n = int(seconds * speed_m_s / SPACING_M)
    step = SPACING_M / speed_m_s
    geometry = (np.zeros(n), np.full(n, curvature_1_m))
    result = runner.drive(np.zeros(n), np.zeros(n), step, speed_m_s, crossfall, geometry=geometry)
    return {label: force[-1] for label, force in result.forces.items()}


@pytest.mark.parametrize("model", ROLLING)
@pytest.mark.parametrize("crossfall", [0.02, 0.06, -0.04])
def test_the_balance_speed_of_a_superelevated_curve_has_no_load_transfer(runners, model, crossfall):
    """Rigid-body statics: at v^2 kappa = g e the centripetal need is gravity's lateral pull, so
    no wheel path is loaded more; faster, the outer (right on a left curve) wheels carry more."""
    runner = runners[model]
    radius_m = 250.0
    curvature = math.copysign(1.0 / radius_m, crossfall)  # tilted into the curve
    balance = math.sqrt(G * abs(crossfall) * radius_m)
    at_balance = steady_curve(runner, crossfall, curvature, balance)
    weight = sum(at_balance.values())
    assert abs(transfer({k: np.array(v) for k, v in at_balance.items()})) < 1e-6 * weight
    for label, force in at_balance.items():  # each axle, not only the sum
        pair = label[:-1] + ("r" if label.endswith("l") else "l")
        assert abs(force - at_balance[pair]) < 1e-6 * weight
    faster = steady_curve(runner, crossfall, curvature, 1.3 * balance)
    slower = steady_curve(runner, crossfall, curvature, 0.7 * balance)
    outer_heavier = transfer({k: np.array(v) for k, v in faster.items()})
    inner_heavier = transfer({k: np.array(v) for k, v in slower.items()})
    sign = math.copysign(1.0, curvature)  # a left curve's outer wheels are the right ones
    assert sign * outer_heavier < -0.01 * weight
    assert sign * inner_heavier > 0.01 * weight


@pytest.mark.parametrize("model", MODELS)
def test_a_flat_curve_loads_the_outer_wheels_as_the_opposite_crossfall(runners, model):
    """On a level road the curve's lateral acceleration V^2 kappa acts as a crossfall of
    -V^2 kappa / g on the load transfer (to the small-angle difference g sin(atan c) ~ g c);
    unlike a crossfall it takes nothing off the normal load."""
    runner = runners[model]
    kappa = 1.0 / 1000.0
    equivalent = -(SPEED_80**2) * kappa / G  # about -0.05
    curve = steady_curve(runner, 0.0, kappa, SPEED_80)
    tilted = steady_curve(runner, equivalent, 0.0, SPEED_80)
    straight = steady_curve(runner, 0.0, 0.0, SPEED_80)
    labels = list(curve)
    for left, right in zip(labels[::2], labels[1::2]):
        difference = curve[left] - curve[right]
        assert difference < 0  # the right (outer) side carries more
        assert difference == pytest.approx(tilted[left] - tilted[right], rel=3e-3)
    assert sum(curve.values()) == pytest.approx(sum(straight.values()), rel=1e-12)


RAMP = ([100.0, 200.0], [0.02, 0.06])  # crossfall 2 % -> 6 % over x = 100-200 m
#: The transfer may lag the road by this much travel [m]: the roll of the bodies drags the
#: tyres' lateral relaxation (length 1 m) along, a lag of about 2.4 m in every model here.
LAG_M = 5.0


def ramp_transfer(runner, speed_m_s: float) -> tuple[np.ndarray, float]:
    """(summed left-right transfer per station of the first axle, the vehicle's half length)
    on a flat road with the RAMP."""
    x = np.arange(0.0, 420.0, SPACING_M)
    geometry = (np.interp(x, *RAMP) - 0.02, np.zeros(x.size))
    flat = np.zeros(x.size)
    result = runner.drive(flat, flat, SPACING_M / speed_m_s, speed_m_s, 0.02, geometry=geometry)
    positions = runner.layout.axle_positions({**runner.defaults(), "speed": speed_m_s})
    return transfer({k: v[1:] for k, v in result.forces.items()}), positions[-1] / 2.0


def static_transfer(runner, speed_m_s: float, x_m: float) -> float:
    """The FMU's rest-state transfer for the crossfall parameter the ramp has at x_m."""
    rest = runner.check_setup(speed_m_s, float(np.interp(x_m, *RAMP))).forces
    return transfer({label: force[:1] for label, force in rest.items()})[0]


@pytest.mark.parametrize("model", ROLLING)
@pytest.mark.parametrize("speed_kmh", [30.0, 80.0])
def test_a_crossfall_ramp_gives_the_quasi_static_load_transfer_along_it(runners, model, speed_kmh):
    """Along the ramp the transfer is the static one at the crossfall under the vehicle's
    middle, at most LAG_M of travel late. At 80 km/h the ramp (4.5 s) is not much longer than
    the slowest mode (lateral sway with the tyres' relaxation, 0.33 Hz, 17 % damping in
    Truck9DoF), which overshoots by up to 4 %. Once on the 6 % plateau and settled, it is the
    static one at 6 % (to the linearisation about 2 %, docs/model.md section 11)."""
    runner, speed = runners[model], speed_kmh / 3.6
    along, middle_m = ramp_transfer(runner, speed)
    for station in (130.0, 160.0, 190.0):
        k = int(round(station / SPACING_M))
        here = station + SPACING_M - middle_m
        early = static_transfer(runner, speed, here)
        if speed_kmh > 40:  # the sway mode overshoots after the ramp's start (a few percent)
            assert along[k] == pytest.approx(early, rel=0.06), station
            continue
        late = static_transfer(runner, speed, here - LAG_M)
        assert late < along[k] <= early * 1.001, (station, late, along[k], early)
    settled = along[int(round(415.0 / SPACING_M))]
    assert settled == pytest.approx(static_transfer(runner, speed, 300.0), rel=0.005)
    assert settled > 2.5 * along[int(round(90.0 / SPACING_M))]  # 6 % carries about 3 x 2 %


@pytest.mark.parametrize("model", ["QuarterCar", "PitchPlane"])
def test_the_simple_models_stand_on_the_trucks_loads_in_a_curve(runners, model):
    """Each corner at rest carries Truck9DoF's static load for the geometry, exactly."""
    kappa = np.full(1, 1 / 400.0)
    truck = runners["Truck9DoF"].check_setup(SPEED_80, 0.02, geometry=(0.0, kappa[0])).forces
    simple = runners[model].check_setup(SPEED_80, 0.02, geometry=(0.0, kappa[0])).forces
    for label, force in truck.items():
        assert simple[label][0] == pytest.approx(force[0], rel=1e-12, abs=1e-7)


def test_curvature_changes_no_weight_on_a_level_road(runners):
    """On a level road the centripetal acceleration is horizontal: no normal load change."""
    runner = runners["Truck9DoF"]
    curve = steady_curve(runner, 0.0, 1.0 / 200.0, SPEED_80)
    straight = steady_curve(runner, 0.0, 0.0, SPEED_80)
    assert sum(curve.values()) == pytest.approx(sum(straight.values()), rel=1e-12)


def test_bad_geometry_discards_the_step_naming_the_input(runners):
    """The FMU itself: a NaN, a crossfall beyond 15 % with the parameter's, a curvature beyond
    1/10 m mid-run are fmi2Discard with a message naming the input."""
    runner = runners["Truck9DoF"]
    inputs = ("road_left", "road_right", "road_crossfall", "road_curvature")
    n = 100

    def late(value: float) -> np.ndarray:
        return np.r_[np.zeros(50), np.full(50, value)]

    for crossfall, curvature, name in (
        (late(np.nan), late(0.0), "road_crossfall = nan"),
        (late(0.12), late(0.0), "road_crossfall = 0.12 with the parameter crossfall = 0.05"),
        (late(0.0), late(0.2), "road_curvature = 0.2 1/m"),
    ):
        road = np.column_stack([np.zeros(n), np.zeros(n), crossfall, curvature])
        with pytest.raises(FmuRunError, match=f"doStep at t = .* returned discard.*{name}"):
            runner.run_inputs(inputs, road, STEP_S, {"crossfall": 0.05}, heights=2)


def test_the_harness_refuses_bad_geometry_before_the_fmu(runners):
    runner = runners["Truck9DoF"]
    n = 100
    with pytest.raises(RunInputError, match="road crossfall sample 50 is nan"):
        geometry = (np.r_[np.zeros(50), np.full(50, np.nan)], np.zeros(n))
        runner.drive(np.zeros(n), np.zeros(n), STEP_S, SPEED_80, 0.0, geometry=geometry)
    with pytest.raises(RunInputError, match="at sample 50 with the set-up's 0.05 is 0.17"):
        geometry = (np.r_[np.zeros(50), np.full(50, 0.12)], np.zeros(n))
        runner.drive(np.zeros(n), np.zeros(n), STEP_S, SPEED_80, 0.05, geometry=geometry)


def test_an_initial_crossfall_beyond_the_range_is_refused_at_set_up(runners):
    runner = runners["Truck9DoF"]
    inputs = ("road_left", "road_right", "road_crossfall", "road_curvature")
    road = np.column_stack([np.zeros(10), np.zeros(10), np.full(10, 0.12), np.zeros(10)])
    with pytest.raises(FmuSetupError, match="road_crossfall = 0.12 with the parameter crossfall"):
        runner.run_inputs(inputs, road, STEP_S, {"crossfall": 0.05}, heights=2)
