"""Where the static tyre loads of QuarterCar and PitchPlane come from (docs/model.md, section 12).

The simple models only add a dynamic part to a static load per tyre, so their answer to the
source's Future Work 5 ("if the load on each tyre is known") is only as good as that load. The
parameter `static_loads` chooses it:

- 0 `truck`: the 9-DoF truck's own rest state (static_tyre_response), what a study has when it
  has the 9-DoF model;
- 1 `quasi_static`: a closed-form quasi-static roll model: the body rolls about its roll centres
  against the suspension's roll stiffness (springs and anti-roll bar), each axle against its
  tyres' roll stiffness, with gravity's overturning moments; no dynamics;
- 2 `rigid`: rigid-body load transfer: each axle carries the overturning moment of its own
  lever-rule share of the vehicle, standing stiff on the slope;
- 3 `level`: the loads of a level road (a weighbridge's): the crossfall and the road geometry
  ignored, only the eccentric load's moment;
- 4 `given`: the loads Fz_given_fl .. Fz_given_rr, for example from weigh-in-motion.

Each closed form is linear and homogeneous in the specific forces it is given (lateral and normal,
at each axle's station), so the change per unit road geometry (crossfall change and curvature at
each axle, GEOMETRY_INPUTS) is the same formula evaluated on the specific forces' changes. Every
formula runs on numbers (functions=math) or on sympy symbols (functions=sympy): the native build
generates its C from this file (fmu_src/native/generate_mechanical.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from vehicle_fmi.parameters import ParameterError, ParameterSpec, Plausible, coded, codes_text

from .equations import GEOMETRY_INPUTS, TYRES, TruckForces
from .model import static_tyre_response
from .parameters import DEFAULTS, PARAMETERS, parameter_problems

SOURCES = ("truck", "quasi_static", "rigid", "level", "given")
TRUCK, QUASI_STATIC, RIGID, LEVEL, GIVEN = range(len(SOURCES))
#: Why a set-up has no quasi-static rest state (the native build says it in the same words).
QUASI_STATIC_UNSTABLE = (
    "the quasi-static roll model (static_loads = 1) has no rest state: gravity's overturning"
    " stiffness reaches the roll stiffness of the springs, anti-roll bars and tyres; lower h_s or"
    " stiffen the suspension"
)
GIVEN_LOADS = tuple(f"Fz_given_{tyre}" for tyre in TYRES)
WHEEL_NAMES = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}


def level_loads(values: Mapping[str, float]) -> list:
    """fl, fr, rl, rr [N] on a level road: rigid-body loads without crossfall."""
    g = values["g"]
    return rigid_loads(values, (0.0, 0.0), (g, g))


def _given_parameter(tyre: str, default: float) -> ParameterSpec:
    return ParameterSpec(
        f"Fz_given_{tyre}",
        default,
        "N",
        f"static load of the {WHEEL_NAMES[tyre]} tyre when static_loads = 4 (given), e.g."
        " from weigh-in-motion",
        True,
        Plausible("tyre loads", 1.0, 1.0e6),
    )


def rigid_loads(values: Mapping[str, float], lateral: Sequence, normal: Sequence) -> list:
    """Rigid-body load transfer, fl, fr, rl, rr [N]: lateral and normal are the specific forces
    [m/s2] at the front and rear axle's station (lateral + = to the left, normal along -z).

    Per axle i, moments about the contact centreline of its share (the body's lever-rule share
    s_i at the CoG, height h_s and offset e, and the axle at h_u_i):
    T_i (F_L - F_R) = m_s s_i (h_s a_b + e n_b) + m_u_i h_u_i a_i, with the body's specific
    forces a_b, n_b those of its CoG (lever-rule mean of the stations)."""
    shares, a_body, n_body = _body(values, lateral, normal)
    loads = []
    for i, axle in enumerate("fr"):
        m_u, share = values[f"m_u{axle}"], shares[i]
        vertical = values["m_s"] * share * n_body + m_u * normal[i]
        moment = values["m_s"] * share * (values["h_s"] * a_body + values["eccentricity"] * n_body)
        moment += m_u * values[f"h_u_{axle}"] * lateral[i]
        transfer = moment / values[f"track_{axle}"]  # (F_L - F_R) / 2 = moment / (2 T)
        loads += [vertical / 2.0 + transfer, vertical / 2.0 - transfer]
    return loads


def _body(values: Mapping[str, float], lateral: Sequence, normal: Sequence) -> tuple:
    """The lever-rule shares (front, rear) and the body's specific forces at its CoG."""
    wheelbase = values["a"] + values["b"]
    shares = (values["b"] / wheelbase, values["a"] / wheelbase)
    a_body = shares[0] * lateral[0] + shares[1] * lateral[1]
    n_body = shares[0] * normal[0] + shares[1] * normal[1]
    return shares, a_body, n_body


def roll_terms(values: Mapping[str, float]) -> list[dict]:
    """Per axle: suspension roll stiffness K_s = 2 k S^2 + k_arb, tyre roll stiffness
    K_t = 2 k_t T^2 [N m/rad], gravity's stiffness on the axle's roll d W_s (d = h_rc - h_u)
    and on the body's h' W_s (h' = h_s - h_rc) [N m/rad], with W_s = m_s g s the design
    sprung load."""
    shares = _body(values, (0.0, 0.0), (0.0, 0.0))[0]
    terms = []
    for axle, share in zip("fr", shares):
        half_spring, half_track = values[f"spring_track_{axle}"] / 2, values[f"track_{axle}"] / 2
        w_s = values["m_s"] * values["g"] * share
        terms.append(
            {
                "K_s": 2.0 * values[f"k_{axle}"] * half_spring**2 + values[f"k_arb_{axle}"],
                "K_t": 2.0 * values[f"k_t_{axle}"] * half_track**2,
                "axle_gravity": (values[f"h_rc_{axle}"] - values[f"h_u_{axle}"]) * w_s,
                "body_gravity": (values["h_s"] - values[f"h_rc_{axle}"]) * w_s,
            }
        )
    return terms


def quasi_static_margin(values: Mapping[str, float], functions=math):
    """min(D_f, D_r, R) [N m/rad]: the quasi-static roll model has a rest state only where it is
    > 0. D_i = K_t,i + K_s,i - d_i W_s,i is the net roll stiffness of axle i on its tyres and
    R = sum_i K_s,i (K_t,i - d_i W_s,i) / D_i - sum_i h'_i W_s,i that of the body on its
    suspension and tyres. functions: math for numbers, sympy for symbols (then a Min, which
    the generated C evaluates with fmin: where a D_i is 0, R is no number and fmin takes 0)."""
    terms = roll_terms(values)
    axles = _axle_stiffnesses(terms)
    if functions is math and min(axles) <= 0.0:
        return min(axles)  # R would divide by it
    body = _body_stiffness(terms, axles)
    return min(*axles, body) if functions is math else functions.Min(*axles, body)


def _axle_stiffnesses(terms: list[dict]) -> list:
    """D_i = K_t,i + K_s,i - d_i W_s,i of each axle [N m/rad]."""
    return [t["K_t"] + t["K_s"] - t["axle_gravity"] for t in terms]


def _body_stiffness(terms: list[dict], axles: list):
    """R = sum_i K_s,i (K_t,i - d_i W_s,i) / D_i - sum_i h'_i W_s,i [N m/rad]."""
    return sum(
        t["K_s"] * (t["K_t"] - t["axle_gravity"]) / d - t["body_gravity"]
        for t, d in zip(terms, axles)
    )


def quasi_static_loads(values: Mapping[str, float], lateral: Sequence, normal: Sequence) -> list:
    """The quasi-static roll model's tyre loads, fl, fr, rl, rr [N] (docs/model.md, section 12):
    lateral and normal as for rigid_loads.

    Axle i rolls by theta_u,i = (K_s,i theta - M_i) / D_i, M_i = h_rc,i m_s s_i a_b +
    h_u,i m_u,i a_i the overturning moment its roll centre and its own mass bring; the body by
    theta = -(m_s (a_b sum_i s_i h'_i + e n_b) + sum_i K_s,i M_i / D_i) / R (R, D_i:
    quasi_static_margin); the tyres of axle i carry half its vertical load m_s s_i n_b +
    m_u,i n_i each, plus and minus k_t,i T_i theta_u,i (F_L - F_R = -2 k_t T theta_u: roll + =
    right side down)."""
    shares, a_body, n_body = _body(values, lateral, normal)
    terms = roll_terms(values)
    moments = [
        values[f"h_rc_{axle}"] * values["m_s"] * share * a_body
        + values[f"h_u_{axle}"] * values[f"m_u{axle}"] * lateral[i]
        for i, (axle, share) in enumerate(zip("fr", shares))
    ]
    denominators = _axle_stiffnesses(terms)
    lever = sum(
        share * (values["h_s"] - values[f"h_rc_{axle}"]) for axle, share in zip("fr", shares)
    )
    body_moment = values["m_s"] * (a_body * lever + values["eccentricity"] * n_body)
    body_moment += sum(t["K_s"] * m / d for t, m, d in zip(terms, moments, denominators))
    roll = -body_moment / _body_stiffness(terms, denominators)
    loads = []
    for i, axle in enumerate("fr"):
        axle_roll = (terms[i]["K_s"] * roll - moments[i]) / denominators[i]
        vertical = values["m_s"] * shares[i] * n_body + values[f"m_u{axle}"] * normal[i]
        transfer = values[f"k_t_{axle}"] * values[f"track_{axle}"] / 2.0 * axle_roll
        loads += [vertical / 2.0 - transfer, vertical / 2.0 + transfer]
    return loads


def station_forces(values: Mapping[str, float], functions=math) -> tuple[list, list]:
    """The specific forces of the operating point at both stations, (lateral, normal) per
    station, and their changes per unit of each GEOMETRY_INPUTS entry (one (lateral, normal)
    pair per input): TruckForces' linearisation (docs/model.md, section 11)."""
    forces = TruckForces(values, functions)
    operating = ((forces.g_lateral,) * 2, (forces.g_normal,) * 2)
    per_input = []
    for k, _ in enumerate(GEOMETRY_INPUTS):
        station, is_curvature = divmod(k, 2)
        lateral = forces.lateral_per_curvature if is_curvature else forces.lateral_per_crossfall
        normal = forces.normal_per_curvature if is_curvature else forces.normal_per_crossfall
        pick = [0.0, 0.0], [0.0, 0.0]
        pick[0][station], pick[1][station] = lateral, normal
        per_input.append(pick)
    return [operating, *per_input]


def closed_form_response(values: Mapping[str, float], source: int, functions=math) -> tuple:
    """(loads fl, fr, rl, rr [N], their change per unit road geometry: 4 rows x GEOMETRY_INPUTS
    columns [N per 1, N per 1/m]) of a closed-form source (not `truck`), as lists."""
    if source == GIVEN:
        return [values[name] for name in GIVEN_LOADS], [[0.0] * 4 for _ in TYRES]
    if source == LEVEL:
        return level_loads(values), [[0.0] * 4 for _ in TYRES]
    formula = {QUASI_STATIC: quasi_static_loads, RIGID: rigid_loads}[source]
    operating, *per_input = station_forces(values, functions)
    loads = formula(values, *operating)
    columns = [formula(values, *change) for change in per_input]
    return loads, [[column[i] for column in columns] for i in range(len(TYRES))]


def static_load_response(
    values: Mapping[str, float], specs: tuple[ParameterSpec, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """The static tyre loads (fl, fr, rl, rr [N]) of the chosen source and their change per unit
    road geometry (4 x 4), after the model's parameter checks (specs: its table, Truck9DoF's
    and LOAD_PARAMETERS at least) and those the source needs: the truck's own for `truck`, the
    roll model's stability for `quasi_static`."""
    if problems := parameter_problems(values, specs):
        raise ParameterError("; ".join(problems))
    source = int(values["static_loads"])
    if source == TRUCK:
        return static_tyre_response(values)
    if source == QUASI_STATIC and not quasi_static_margin(values) > 0.0:
        raise ParameterError(QUASI_STATIC_UNSTABLE)
    loads, per_geometry = closed_form_response(values, source)
    return np.array(loads, float), np.array(per_geometry, float)


#: The parameters the simple models add to Truck9DoF's table: the source code, and the given
#: loads (default: the level-road loads of the Table C.1 truck).
LOAD_PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec(
        "static_loads",
        float(TRUCK),
        "1",
        f"where the static tyre loads come from ({codes_text(SOURCES)}: Fz_given_*);"
        " docs/model.md, section 12",
        plausible=coded(SOURCES),
        choices=SOURCES,
    ),
    *(_given_parameter(t, load) for t, load in zip(TYRES, level_loads(DEFAULTS))),
)

#: The parameter table of a model standing on these loads: Truck9DoF's, then LOAD_PARAMETERS.
MODEL_PARAMETERS = PARAMETERS + LOAD_PARAMETERS
