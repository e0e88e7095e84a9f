"""Where QuarterCar's and PitchPlane's static tyre loads come from (docs/model.md, section 12):
the closed forms against the 9-DoF truck's statics and against hand-derived limits, and the
native builds against their pythonfmu twins on every source."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import HandDriven
from quartercar_lib.model import quarter_car_model
from truck9dof_lib import load_sources
from truck9dof_lib.equations import TruckEquations
from truck9dof_lib.parameters import DEFAULTS

from harness.vehicles.fmu_runner import FmuRunner

SET_UPS = {
    "Table C.1": {},
    "anti-roll bars, stiff rear": {"k_arb_f": 1.5e5, "k_arb_r": 4e4, "k_r": 6e5},
    "high CoG, soft tyres, other roll centres": {
        "h_s": 2.5,
        "k_t_f": 6e5,
        "h_rc_f": 0.8,
        "h_rc_r": 0.45,
        "a": 2.3,
        "b": 1.4,
    },
}


def _values(set_up: dict, **more) -> dict:
    defaults = {spec.name: spec.default for spec in load_sources.MODEL_PARAMETERS}
    return {**defaults, **DEFAULTS, **set_up, **more}


def _truck(values: dict) -> tuple[np.ndarray, TruckEquations, np.ndarray]:
    """The truck's static loads, its equations and its rest state."""
    truck = TruckEquations(values)
    rest = truck.static_state(np.zeros(4))
    return truck.Cz @ rest + truck.fz0, truck, rest


def _quasi_static(values: dict) -> np.ndarray:
    return np.array(load_sources.closed_form_response(values, load_sources.QUASI_STATIC)[0])


@pytest.mark.parametrize("set_up", SET_UPS.values(), ids=SET_UPS)
@pytest.mark.parametrize("eccentricity", [0.0, 0.15, -0.1])
def test_the_quasi_static_roll_model_is_the_trucks_statics_on_a_level_road(set_up, eccentricity):
    """Without crossfall the truck's rest state is exactly the closed form: the body and axles
    roll against the suspension and the tyres, nothing pitches (docs/model.md, section 12)."""
    values = _values(set_up, eccentricity=eccentricity)
    truck, _, _ = _truck(values)
    assert np.max(np.abs(_quasi_static(values) - truck)) < 1e-9 * np.max(truck)


@pytest.mark.parametrize("set_up", SET_UPS.values(), ids=SET_UPS)
@pytest.mark.parametrize("crossfall", [0.02, 0.05, -0.04])
def test_on_crossfall_the_roll_model_differs_from_the_truck_only_by_its_rest_pitch(
    set_up, crossfall
):
    """On crossfall the left/right transfer of each axle is the truck's to round-off; the axle
    loads differ by the documented term alone: the truck's body, lighter along the road normal
    (g cos psi), pitches at rest by phi0, and gravity's pitch moment m_s g cos psi (h_s - h_p)
    phi0 moves that moment over the wheelbase from the rear axle to the front."""
    values = _values(set_up, crossfall=crossfall, eccentricity=0.05)
    loads, truck, rest = _truck(values)
    ours = _quasi_static(values)
    scale = 1e-9 * np.max(loads)
    for axle in (0, 2):  # left minus right of each axle
        assert abs((ours[axle] - ours[axle + 1]) - (loads[axle] - loads[axle + 1])) < scale
    shift = truck.m_s * truck.g_normal * (truck.h_s - truck.h_pitch_axis) * rest[1]
    shift /= truck.wheelbase  # moved to the front axle, from the rear one
    axle_front, axle_rear = loads[0] + loads[1], loads[2] + loads[3]
    assert ours[0] + ours[1] == pytest.approx(axle_front - shift, abs=scale)
    assert ours[2] + ours[3] == pytest.approx(axle_rear + shift, abs=scale)
    assert 0 < abs(shift) < 2e-4 * axle_front  # what the closed form leaves out: small


def test_the_roll_model_follows_the_trucks_load_changes_with_road_geometry():
    """Per unit crossfall change and curvature at each axle, the left/right parts of the load
    changes are the truck's (the geometry's rest pitch changes only the axle sums)."""
    values = _values({}, crossfall=0.03, eccentricity=0.1)
    truck = TruckEquations(values)
    theirs = truck.Cz @ np.linalg.solve(truck.A, -truck.B_geo)
    ours = np.array(load_sources.closed_form_response(values, load_sources.QUASI_STATIC)[1])
    for axle in (0, 2):
        np.testing.assert_allclose(
            ours[axle] - ours[axle + 1], theirs[axle] - theirs[axle + 1], rtol=1e-9, atol=1e-6
        )
    curvature = theirs[0, 1] - theirs[1, 1]  # a left curve loads the right side
    assert curvature < 0 and ours[0, 1] - ours[1, 1] == pytest.approx(curvature, rel=1e-9)


def test_with_rigid_springs_and_tyres_the_roll_model_transfers_the_rigid_bodys_moment():
    """As every roll stiffness grows without bound nothing rolls, and the tyres of both axles
    together react the whole overturning moment of a rigid vehicle on the slope:
    sum_i T_i (F_L - F_R)_i = m_s (h_s g sin psi + e g cos psi) + sum_i m_u,i h_u,i g sin psi."""
    stiff = {name: 1e4 * DEFAULTS[name] for name in ("k_f", "k_r", "k_t_f", "k_t_r")}
    values = _values(stiff, crossfall=0.05, eccentricity=0.12)
    loads = _quasi_static(values)
    psi, g = math.atan(0.05), values["g"]
    moment = values["m_s"] * g * (values["h_s"] * math.sin(psi) + 0.12 * math.cos(psi))
    moment += sum(values[f"m_u{a}"] * values[f"h_u_{a}"] * g * math.sin(psi) for a in "fr")
    ours = sum(
        values[f"track_{a}"] / 2 * (loads[k] - loads[k + 1]) for a, k in (("f", 0), ("r", 2))
    )
    assert ours == pytest.approx(moment, rel=2e-4)


@pytest.mark.parametrize("source", ["quasi_static", "rigid", "level"])
def test_every_source_carries_the_weight_normal_to_its_road(source):
    """The loads sum to the weight's normal component (the level road's: the whole weight), and
    a centred load on a level road puts half of each axle's lever-rule load on each tyre."""
    weight = (DEFAULTS["m_s"] + DEFAULTS["m_uf"] + DEFAULTS["m_ur"]) * DEFAULTS["g"]
    code = load_sources.SOURCES.index(source)
    on_slope = np.array(load_sources.closed_form_response(_values({}, crossfall=0.05), code)[0])
    normal = weight if source == "level" else weight * math.cos(math.atan(0.05))
    assert on_slope.sum() == pytest.approx(normal, rel=1e-12)
    level = np.array(load_sources.closed_form_response(_values({}), code)[0])
    front = (DEFAULTS["m_s"] * DEFAULTS["b"] / 3.5 + DEFAULTS["m_uf"]) * DEFAULTS["g"] / 2
    np.testing.assert_allclose(level[:2], front, rtol=1e-12)


def test_level_loads_ignore_the_crossfall_and_the_geometry():
    values = _values({}, crossfall=0.05, eccentricity=0.1)
    loads, per_geometry = load_sources.closed_form_response(values, load_sources.LEVEL)
    flat = load_sources.closed_form_response(_values({}, eccentricity=0.1), load_sources.LEVEL)[0]
    assert loads == flat and not np.any(per_geometry)


def test_the_rigid_body_transfer_is_below_the_trucks_on_crossfall():
    """The rigid body does not roll toward the low side, so it misses the roll's share of the
    transfer: at 5 % the truck moves more load to the left on both axles."""
    values = _values({}, crossfall=0.05)
    truck, _, _ = _truck(values)
    rigid = load_sources.closed_form_response(values, load_sources.RIGID)[0]
    assert rigid[0] - rigid[1] < truck[0] - truck[1] and rigid[2] - rigid[3] < truck[2] - truck[3]


def test_a_quarter_car_stands_on_the_given_loads():
    given = {"Fz_given_fl": 31e3, "Fz_given_fr": 29e3, "Fz_given_rl": 41e3, "Fz_given_rr": 37e3}
    model = quarter_car_model(_values({}, static_loads=4.0, **given))
    assert list(model.fz0) == list(given.values())


# ----- the FMUs: pythonfmu and native, on every source --------------------------------------
TWINS = {"QuarterCar": "QuarterCarNative", "PitchPlane": "PitchPlaneNative"}
VARIANTS = [("QuarterCar", {"static_loads": float(k)}) for k in range(len(load_sources.SOURCES))]
VARIANTS += [("PitchPlane", {"static_loads": float(k)}) for k in (1, 2, 3, 4)]
VARIANTS += [
    ("PitchPlane", {"half_car": 1.0}),
    ("PitchPlane", {"half_car": 1.0, "static_loads": 1.0}),
]
GIVEN = {"Fz_given_fl": 33e3, "Fz_given_fr": 28e3, "Fz_given_rl": 44e3, "Fz_given_rr": 35e3}


@pytest.fixture(scope="module")
def fmus(vehicle_fmus, native_fmus):
    return {**{n: vehicle_fmus[n] for n in TWINS}, **{n: native_fmus[n] for n in TWINS.values()}}


@pytest.mark.parametrize("model, choice", VARIANTS, ids=[f"{m} {c}" for m, c in VARIANTS])
def test_the_native_build_equals_its_twin_and_starts_on_the_sources_loads(fmus, model, choice):
    rng = np.random.default_rng(7)
    left, right = rng.normal(0.0, 0.004, (2, 800))
    left[300:320] += 0.1  # a kerb: lift-off
    parameters = {"crossfall": 0.03, "eccentricity": 0.08, **GIVEN, **choice}
    runs = [
        FmuRunner(fmus[name]).run(left, right, 1e-3, parameters).outputs
        for name in (model, TWINS[model])
    ]
    for tyre in ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr", "pitch_s"):
        scale = max(float(np.max(np.abs(runs[0][tyre]))), 1.0)
        assert np.max(np.abs(runs[0][tyre] - runs[1][tyre])) < 1e-9 * scale, tyre
    values = _values(
        GIVEN, crossfall=0.03, eccentricity=0.08, static_loads=choice.get("static_loads", 0.0)
    )
    source = int(values["static_loads"])
    expected = (
        _truck(values)[0]
        if source == load_sources.TRUCK
        else load_sources.closed_form_response(values, source)[0]
    )
    start = [runs[1][f"Fz_{t}"][0] for t in ("fl", "fr", "rl", "rr")]
    np.testing.assert_allclose(start, expected, rtol=1e-9)


BAD_CHOICES = [
    ("source 1.5", {"static_loads": 1.5}),
    ("source 5", {"static_loads": 5.0}),
    ("source NaN", {"static_loads": math.nan}),
    ("a given load of 0 N", {"static_loads": 4.0, "Fz_given_rl": 0.0}),
    ("quasi-static roll over", {"static_loads": 1.0, "h_s": 5.0, "k_f": 1e3}),
    ("an axle rolls over on its tyres", {"static_loads": 1.0, "k_t_f": 100.0, "k_f": 100.0}),
    ("half car 2", {"half_car": 2.0}),
]


@pytest.mark.parametrize("label, set_up", BAD_CHOICES, ids=[c[0] for c in BAD_CHOICES])
@pytest.mark.parametrize("model", TWINS)
def test_a_choice_that_is_none_is_refused_in_the_twins_words(fmus, model, label, set_up):
    if "half_car" in set_up and model == "QuarterCar":
        pytest.skip("QuarterCar has no half_car")
    answers = []
    for fmu in (fmus[model], fmus[TWINS[model]]):
        instance = HandDriven(fmu)
        status = instance.initialise(**set_up)
        answers.append((status, [line.replace(TWINS[model], model) for line in instance.log]))
        instance.free()
    assert answers[0] == answers[1]
    status, log = answers[0]
    assert status == 3 and any(
        name in " ".join(log)
        for name in ("static_loads", "half_car", "Fz_given_rl", "quasi-static")
    )
