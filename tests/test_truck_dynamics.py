"""Dynamic behaviour of Truck9DoF: equilibrium start, symmetry, exact stepping, delay, lift-off."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import SPEED_80, STEP_80, flat_road
from scipy.integrate import solve_ivp
from truck9dof_lib.equations import TruckEquations
from truck9dof_lib.parameters import DEFAULTS

FORCES = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")


def sampled(function, step_s: float, seconds: float) -> np.ndarray:
    return np.array([function(k * step_s) for k in range(int(round(seconds / step_s)))])


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"crossfall": 0.05},
        {"eccentricity": 0.3},
        {"crossfall": 0.03, "k_arb_f": 1.7e5, "k_arb_r": 2.9e5},
    ],
)
def test_starts_in_equilibrium_without_drift(truck_runner, overrides):
    left, right = flat_road(5.0)
    out = truck_runner.run(left, right, STEP_80, overrides).outputs
    for name in FORCES + ("roll_s", "pitch_s", "Fy_f"):
        assert np.ptp(out[name]) <= 1e-6 * max(1.0, abs(out[name][0])), name


def test_identical_tracks_give_identical_sides(truck_runner):
    x = np.arange(0, 100, 0.01)
    road = 0.004 * np.sin(2 * np.pi * x / 3.1) + 0.002 * np.sin(2 * np.pi * x / 0.7)
    out = truck_runner.run(road, road, STEP_80).outputs
    assert np.ptp(out["Fz_fl"]) > 1000  # the road does excite the truck
    np.testing.assert_allclose(out["Fz_fl"], out["Fz_fr"], rtol=1e-9)
    np.testing.assert_allclose(out["Fz_rl"], out["Fz_rr"], rtol=1e-9)
    assert np.max(np.abs(out["roll_s"])) < 1e-12


def _independent_solution(values, road, times):
    """Adaptive DOP853 on the element-wise equations; rear = front input delayed by L/V."""
    eq = TruckEquations(values)
    delay = eq.wheelbase / eq.speed

    def rhs(t, x):
        fl, fr = road(t)
        rl, rr = road(t - delay) if t >= delay else road(0.0)
        u = np.array([fl, fr, rl, rr])
        force = eq.tyre_forces(x, u)
        return eq.derivatives(x, u, np.maximum(force, 0.0) - force)

    x0 = eq.static_state(np.array([*road(0.0), *road(0.0)]))
    sol = solve_ivp(
        rhs,
        (0, times[-1]),
        x0,
        method="DOP853",
        t_eval=times,
        rtol=1e-10,
        atol=1e-12,
        max_step=1e-3,
    )
    forces = []
    for t, x in zip(sol.t, sol.y.T):
        # The FMU reports the tyre force at the end of a step with that step's held input:
        # at an input jump that is the value just before it.
        t = t - 1e-9
        fl, fr = road(t)
        rl, rr = road(t - delay) if t >= delay else road(0.0)
        forces.append(np.maximum(eq.tyre_forces(x, np.array([fl, fr, rl, rr])), 0.0))
    return np.array(forces)


def _held(step_s):
    """A road that is piecewise constant on a 5 ms grid: every step size below holds it exactly."""

    def road(t):
        k = np.floor(t / 0.005 + 1e-9)
        return (0.006 * np.sin(0.9 * k) * (k > 20), 0.004 * np.cos(1.7 * k) * (k > 40))

    return road


@pytest.mark.parametrize("step_s", [2.5e-4, 1e-3, 5e-3])
def test_outputs_do_not_depend_on_the_communication_step(truck_runner, step_s):
    """Against an independent adaptive integrator, at every step size up to 5 ms."""
    road = _held(step_s)
    seconds = 1.5
    samples = sampled(road, step_s, seconds)
    out = truck_runner.run(samples[:, 0], samples[:, 1], step_s).outputs
    times = np.arange(0, seconds + 1e-9, 0.005)[1:]
    ours = np.column_stack([out[f][np.round(times / step_s).astype(int)] for f in FORCES])
    reference = _independent_solution(dict(DEFAULTS), road, times)
    assert np.max(np.abs(ours - reference)) < 0.5  # N, out of ~3e4 N and swings of ~1e4 N
    assert np.ptp(reference[:, 0]) > 2000


def test_rear_axle_meets_the_bump_one_wheelbase_later(truck_runner):
    """The rear tyre force peaks L/V after the front one (L = a + b = 3.5 m)."""
    step = STEP_80
    x = np.arange(0, 30, 0.01)
    bump = np.where((x > 5) & (x < 5.3), 0.01 * np.sin(np.pi * (x - 5) / 0.3) ** 2, 0.0)
    out = truck_runner.run(bump, np.zeros_like(x), step).outputs
    t_front = np.argmax(out["Fz_fl"]) * step
    t_rear = np.argmax(out["Fz_rl"]) * step
    assert t_rear - t_front == pytest.approx(3.5 / SPEED_80, abs=0.003)


def test_delay_is_exact_for_steps_that_do_not_divide_it(truck_runner):
    """3.7 ms does not divide L/V = 157.5 ms: the rear still sees the input at the right time."""
    step_s = 3.7e-3
    road = lambda t: (0.01 if t >= 0.05 else 0.0, 0.0)  # noqa: E731
    samples = sampled(road, step_s, 0.6)
    out = truck_runner.run(samples[:, 0], samples[:, 1], step_s).outputs
    times = np.arange(1, len(samples) + 1) * step_s
    reference = _independent_solution(
        dict(DEFAULTS), lambda t: road(np.floor(t / step_s + 1e-9) * step_s), times
    )
    ours = np.column_stack([out[f][1:] for f in FORCES])
    assert np.max(np.abs(ours - reference)) < 0.5


@pytest.mark.parametrize("fmu", ["Truck9DoF", "QuarterCar", "PitchPlane", "Truck9DoFNative"])
def test_a_step_off_by_a_nanosecond_rounding_does_not_move_the_rear_force(
    vehicle_fmus, native_fmu, fmu
):
    """At 70 km/h one 10 mm sample takes 514 285.714 ns; libcosim steps 514 286 ns. The rear
    switch then falls a sliver before each communication point: read there, the rear force
    must not jump to the next road sample (about 300 N here without the snap in
    vehicle_fmi/road_delay.py)."""
    from harness.road.generator import RoadSpec, generate
    from harness.vehicles.fmu_runner import FmuRunner

    runner = FmuRunner(native_fmu if fmu == "Truck9DoFNative" else vehicle_fmus[fmu])
    road = generate(RoadSpec(iri=2.0, seed=0, length_m=60.0))
    speed = 70 / 3.6
    exact = runner.run(road.left, road.right, 0.01 / speed, {"speed": speed}).outputs
    rounded = runner.run(road.left, road.right, round(0.01 / speed, 9), {"speed": speed}).outputs
    assert np.ptp(exact["Fz_rl"]) > 2000  # a road that moves the rear tyre
    for name in FORCES:
        assert np.max(np.abs(rounded[name] - exact[name])) < 0.5, name


def _pothole_edge(x):
    """A 60 mm high, 0.33 m long hump on a 0.11 m grid (5 ms at 80 km/h), so that every step
    size used here samples the same road: enough to throw the front left wheel off the road."""
    cell = np.floor(x / 0.111111 + 1e-9)
    return np.where((cell >= 90) & (cell < 93), 0.06, 0.0)


@pytest.mark.parametrize("step_s", [STEP_80, 4e-3])
def test_liftoff_gives_zero_force_and_counts_time(truck_runner, step_s):
    x = np.arange(0, 25, step_s * SPEED_80)
    result = truck_runner.run(_pothole_edge(x), np.zeros_like(x), step_s)
    out = result.outputs
    airborne = out["Fz_fl"] == 0.0
    assert airborne.any()
    assert all(np.min(out[f]) >= 0.0 for f in FORCES)
    flight_s = np.count_nonzero(airborne) * step_s
    assert out["liftoff_time"][-1] == pytest.approx(flight_s, abs=2 * step_s + 1e-3)
    assert out["liftoff_time"][np.argmax(x > 9.9) - 1] == 0.0  # nothing before the hump


def test_liftoff_time_agrees_across_step_sizes(truck_runner):
    totals = []
    for step_s in (STEP_80, 2.5e-3, 5e-3):
        x = np.arange(0, 25, step_s * SPEED_80)
        out = truck_runner.run(_pothole_edge(x), np.zeros_like(x), step_s).outputs
        totals.append(out["liftoff_time"][-1])
    assert max(totals) - min(totals) < 5e-3
    assert min(totals) > 0.01
