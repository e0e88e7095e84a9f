"""One pitch-plane half-car per wheel path (derivation: docs/model.md, section 10).

Each path carries half the body (bounce z_s and pitch theta, half the sprung mass and half of
Truck9DoF's pitch inertia about its pitch axis, with half its gravity term) on one spring and
damper per axle, and the two axle halves (bounce) on one tyre each; the left path runs on the
left track, the right path on the right one. These are Truck9DoF's pitch-plane equations, split
per side: on identical tracks without crossfall or eccentricity the two models agree. Each tyre
stands on Truck9DoF's static load at that corner. No roll coupling: only pitch_s (the mean of
the two paths' pitch) is reported among the diagnostics, the others are 0.

The parameter `half_car` chooses the body: 0 `project` (the above), 1 `textbook`, the half car
of the road-damage literature: half of I_sp, about the CoG, and no gravity pitch term. The tyre
loads come from the source `static_loads` chooses (truck9dof_lib.load_sources), as QuarterCar's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from truck9dof_lib.load_sources import MODEL_PARAMETERS, static_load_response
from vehicle_fmi.mechanical import MechanicalModel, SecondOrder, mechanical_model
from vehicle_fmi.parameters import ParameterSpec, coded, codes_text
from vehicle_fmi.stepper import ExactStepper

#: Coordinates of one path: body bounce, body pitch, front axle half, rear axle half.
PATH = ("z_s", "pitch", "z_uf", "z_ur")
PITCH_DIAGNOSTIC = 1  # pitch_s in the contract's diagnostics order
HALF_CARS = ("project", "textbook")
HALF_CAR = ParameterSpec(
    "half_car",
    0.0,
    "1",
    f"which half car ({codes_text(HALF_CARS)}): the project's has (I_sp + m_s (h_s - h_p)^2)/2"
    " about the pitch axis and gravity's pitch term (Truck9DoF's pitch plane), the textbook one"
    " I_sp/2 about the CoG and no gravity term; docs/model.md, section 10",
    plausible=coded(HALF_CARS),
    choices=HALF_CARS,
)
#: PitchPlane's parameter table: Truck9DoF's, the load source's, half_car.
PITCH_PLANE_PARAMETERS = MODEL_PARAMETERS + (HALF_CAR,)


def pitch_axis_height(values: Mapping[str, float]) -> float:
    """Height of the pitch axis: the roll-centre heights by the lever rule, as Truck9DoF [m]."""
    wheelbase = values["a"] + values["b"]
    return (values["b"] * values["h_rc_f"] + values["a"] * values["h_rc_r"]) / wheelbase


def second_order(values: Mapping[str, float], functions=math) -> SecondOrder:
    """q = [z_s, pitch, z_uf, z_ur] of the left path, then of the right path [m, rad];
    functions: math for numbers, sympy for symbols (the native build's generator: then the
    arrays hold objects)."""
    n = 2 * len(PATH)
    dtype = float if functions is math else object
    mass, damping, stiffness = (np.zeros((n, n), dtype=dtype) for _ in range(3))
    arm = values["h_s"] - pitch_axis_height(values)
    g_normal = values["g"] * functions.cos(functions.atan(values["crossfall"]))
    half_body = values["m_s"] / 2.0
    textbook = values["half_car"]  # 0 or 1 (HALF_CAR's codes): the arithmetic picks one term
    project_inertia = (values["I_sp"] + values["m_s"] * arm**2) / 2.0
    pitch_inertia = (1 - textbook) * project_inertia + textbook * values["I_sp"] / 2.0
    for path in range(2):
        z_s, pitch, z_uf, z_ur = (path * len(PATH) + k for k in range(len(PATH)))
        mass[z_s, z_s] = half_body
        mass[pitch, pitch] = pitch_inertia
        mass[z_uf, z_uf] = values["m_uf"] / 2.0
        mass[z_ur, z_ur] = values["m_ur"] / 2.0
        stiffness[pitch, pitch] -= (1 - textbook) * half_body * g_normal * arm  # body above axis
        for axle, x, z_u in (("f", values["a"], z_uf), ("r", -values["b"], z_ur)):
            # Spring compression z_u - (z_s - x pitch): its force pushes the body up at x.
            lever = np.zeros(n, dtype=dtype)
            lever[[z_s, pitch, z_u]] = 1.0, -x, -1.0
            stiffness += values[f"k_{axle}"] * np.outer(lever, lever)
            damping += values[f"c_{axle}"] * np.outer(lever, lever)
    diagnostics = np.zeros((8, n), dtype=dtype)
    diagnostics[PITCH_DIAGNOSTIC, [1, len(PATH) + 1]] = 0.5
    left, right = 0, len(PATH)
    return SecondOrder(
        mass,
        damping,
        stiffness,
        tyre_coordinate=[left + 2, right + 2, left + 3, right + 3],  # fl, fr, rl, rr
        tyre_stiffness_n_per_m=[values["k_t_f"], values["k_t_f"], values["k_t_r"], values["k_t_r"]],
        diagnostics=diagnostics,
    )


def pitch_plane_model(values: Mapping[str, float]) -> MechanicalModel:
    """The half-cars on the static tyre loads of their source (its set-up checks first)."""
    loads, per_geometry = static_load_response(values, PITCH_PLANE_PARAMETERS)
    return mechanical_model(values, second_order(values), loads, per_geometry)


def pitch_plane_stepper(values: Mapping[str, float]) -> ExactStepper:
    return ExactStepper(pitch_plane_model(values))
