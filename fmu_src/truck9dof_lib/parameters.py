"""The truck's parameter set: names, SI units, Table C.1 defaults and the checks they must pass.

This table is the single source of truth for the Truck9DoF parameters, and for QuarterCar and
PitchPlane, which take the same parameters (their static loads are the truck's). Each FMU
registers one FMI parameter per entry, the models read them by name, and the harness reads the
defaults back from the FMU's modelDescription.xml.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from vehicle_fmi.parameters import (
    MAX_ABS_CROSSFALL,
    ParameterError,
    ParameterSpec,
    Plausible,
    range_problems,
)

__all__ = ["DEFAULTS", "PARAMETERS", "ParameterError", "ParameterSpec", "parameter_problems"]

#: Lateral tyre characteristic of Table B.1: 1 104.3 N of lateral force at 1 deg of slip and
#: 7 358 N of vertical load. The table is linear in load and slip, so one coefficient describes it.
CORNERING_COEFFICIENT_PER_RAD = 1104.3 / 7358.0 * 180.0 / math.pi


# What a two-axle road vehicle can have, with room to spare (docs/fmi.md, "Parameters a set-up
# may have"); the Table C.1 defaults sit well inside each range.
SPEED = Plausible("speeds", 0.1, 100.0)  # 360 km/h
MASS = Plausible("masses", 1.0, 1.0e5)  # 100 t on one body or axle
INERTIA = Plausible("moments of inertia", 1.0, 1.0e6)
LENGTH = Plausible("lengths", 0.01, 20.0)
STIFFNESS = Plausible("stiffnesses", 100.0, 1.0e8)  # 100 times a truck tyre
DAMPING = Plausible("damping coefficients", 0.0, 1.0e6)
ROLL_STIFFNESS = Plausible("anti-roll bar stiffnesses", 0.0, 1.0e8)
CORNERING = Plausible("cornering coefficients", 0.01, 100.0)
GRAVITY = Plausible("gravitational accelerations", 1.0, 30.0)  # the Moon's to Jupiter's
#: Beyond about half the track a load offset tips the truck, which is refused as a set-up that
#: cannot stand (naming the remedy); this range only keeps the numbers finite, with room for
#: millimetres typed as metres.
OFFSET = Plausible("load offsets", -1.0e3, 1.0e3)


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("speed", 80.0 / 3.6, "m/s", "forward speed", True, SPEED),
    ParameterSpec("crossfall", 0.0, "1", "road crossfall, positive = left side lower (0.02 = 2 %)"),
    ParameterSpec("m_s", 12500.0, "kg", "sprung mass", True, MASS),
    ParameterSpec("m_uf", 706.0, "kg", "front unsprung mass (axle)", True, MASS),
    ParameterSpec("m_ur", 1000.0, "kg", "rear unsprung mass (axle)", True, MASS),
    ParameterSpec("a", 1.95, "m", "front axle to sprung-mass CoG, longitudinal", True, LENGTH),
    ParameterSpec("b", 1.55, "m", "rear axle to sprung-mass CoG, longitudinal", True, LENGTH),
    ParameterSpec("h_s", 2.0, "m", "sprung-mass CoG height above the road", True, LENGTH),
    ParameterSpec("h_rc_f", 0.6, "m", "front roll-centre height above the road", True, LENGTH),
    ParameterSpec("h_rc_r", 0.6, "m", "rear roll-centre height above the road", True, LENGTH),
    ParameterSpec("h_u_f", 0.5, "m", "front axle CoG height above the road", True, LENGTH),
    ParameterSpec("h_u_r", 0.5, "m", "rear axle CoG height above the road", True, LENGTH),
    ParameterSpec("track_f", 2.0, "m", "front tyre track, full width", True, LENGTH),
    ParameterSpec("track_r", 2.0, "m", "rear tyre track, full width", True, LENGTH),
    ParameterSpec("spring_track_f", 1.2, "m", "front spring track, full width", True, LENGTH),
    ParameterSpec("spring_track_r", 1.2, "m", "rear spring track, full width", True, LENGTH),
    ParameterSpec(
        "k_f", 200000.0, "N/m", "front suspension spring stiffness, per side", True, STIFFNESS
    ),
    ParameterSpec(
        "k_r", 400000.0, "N/m", "rear suspension spring stiffness, per side", True, STIFFNESS
    ),
    ParameterSpec("c_f", 5000.0, "N.s/m", "front damper coefficient, per side", plausible=DAMPING),
    ParameterSpec("c_r", 10000.0, "N.s/m", "rear damper coefficient, per side", plausible=DAMPING),
    ParameterSpec(
        "k_t_f", 1.0e6, "N/m", "front tyre vertical stiffness, per tyre", True, STIFFNESS
    ),
    ParameterSpec("k_t_r", 1.0e6, "N/m", "rear tyre vertical stiffness, per tyre", True, STIFFNESS),
    ParameterSpec(
        "I_sr", 24201.0, "kg.m2", "sprung-mass roll inertia about its CoG", True, INERTIA
    ),
    ParameterSpec(
        "I_sp", 34917.0, "kg.m2", "sprung-mass pitch inertia about its CoG", True, INERTIA
    ),
    ParameterSpec("I_uf", 572.0, "kg.m2", "front axle roll inertia about its CoG", True, INERTIA),
    ParameterSpec("I_ur", 810.0, "kg.m2", "rear axle roll inertia about its CoG", True, INERTIA),
    ParameterSpec("relax_f", 1.0, "m", "front tyre lateral relaxation length", True, LENGTH),
    ParameterSpec("relax_r", 1.0, "m", "rear tyre lateral relaxation length", True, LENGTH),
    ParameterSpec(
        "C_c",
        CORNERING_COEFFICIENT_PER_RAD,
        "1/rad",
        "cornering coefficient (Table B.1)",
        True,
        CORNERING,
    ),
    ParameterSpec(
        "k_arb_f", 0.0, "N.m/rad", "front anti-roll bar stiffness", plausible=ROLL_STIFFNESS
    ),
    ParameterSpec(
        "k_arb_r", 0.0, "N.m/rad", "rear anti-roll bar stiffness", plausible=ROLL_STIFFNESS
    ),
    ParameterSpec(
        "eccentricity",
        0.0,
        "m",
        "lateral offset of the sprung-mass CoG, + = left",
        plausible=OFFSET,
    ),
    ParameterSpec("g", 9.81, "m/s2", "gravitational acceleration", True, GRAVITY),
)

#: Parameters that may be zero (no damper, no anti-roll bar) but never negative.
NON_NEGATIVE = ("c_f", "c_r", "k_arb_f", "k_arb_r")

DEFAULTS: dict[str, float] = {p.name: p.default for p in PARAMETERS}


def parameter_problems(
    values: Mapping[str, float], specs: tuple[ParameterSpec, ...] = PARAMETERS
) -> list[str]:
    """Every reason the parameter set is unusable, each naming the parameter at fault; specs:
    the model's table (Truck9DoF's, or one that extends it, as QuarterCar's)."""
    problems = range_problems(specs, values, NON_NEGATIVE)
    if problems:
        return problems
    if abs(values["crossfall"]) > MAX_ABS_CROSSFALL:
        problems.append(
            f"parameter 'crossfall' = {values['crossfall']} is beyond +-{MAX_ABS_CROSSFALL}"
            " (15 %), outside the small-angle model's range"
        )
    return problems
