"""How fast a road's curves may be taken, and a wheel that leaves the road: both are bad input.

The vehicle models are linear and hold only while every wheel presses on the road. In a curve
the truck feels, per unit mass and in road-aligned axes (docs/model.md section 11),

    lateral (+ = left):  g sin psi - V^2 kappa cos psi,   normal: g cos psi + V^2 kappa sin psi

with psi = atan(crossfall). Where their ratio is large enough the static equilibrium puts the
inner wheels below 0 N: the truck would roll over, and the FMU refuses to start there. So
before a run the stations where that ratio is largest (to either side) are set up as the FMU's
initial state at the requested speed; if one cannot stand, the command stops with the highest
speed at which all of them stand (bisection, about 1 km/h), instead of running into it. After
the run a wheel at 0 N anywhere (the transitions and the roughness add to the steady state) is
refused the same way.
"""

from __future__ import annotations

import math
import re

import numpy as np

from ..cli_common import UsageError
from ..vehicles.fmu_runner import FmuRunner, FmuSetupError, RunResult
from .road import RealRoad

#: The slowest speed probed [km/h]; a road the truck cannot stand on even there is refused.
MIN_SPEED_KMH = 5.0
#: Bisection steps between MIN_SPEED_KMH and the requested speed: 250 km/h / 2^8 < 1 km/h.
BISECTIONS = 8
#: The two-axle contract's wheel labels in words.
WHEEL_WORDS = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}
STANDARD_GRAVITY_M_S2 = 9.81


def gravity(runner: FmuRunner) -> float:
    """The FMU's own g [m/s^2] where it has one."""
    return float(runner.defaults().get("g", STANDARD_GRAVITY_M_S2))


def specific_forces(
    crossfall: np.ndarray, curvature_1_m: np.ndarray, speed_m_s: float, g_m_s2: float
) -> tuple[np.ndarray, np.ndarray]:
    """(lateral [+ = left], normal) specific force in road axes [m/s^2]: gravity on the tilted
    road plus the d'Alembert force of the centripetal acceleration V^2 kappa."""
    psi = np.arctan(np.asarray(crossfall, dtype=float))
    centripetal = speed_m_s**2 * np.asarray(curvature_1_m, dtype=float)
    lateral = g_m_s2 * np.sin(psi) - centripetal * np.cos(psi)
    normal = g_m_s2 * np.cos(psi) + centripetal * np.sin(psi)
    return lateral, normal


def describe_station(road: RealRoad, k: int, speed_m_s: float, g_m_s2: float) -> str:
    """'a left-hand curve of radius 91 m, crossfall -3.3 %: lateral 3.4 m/s2 (0.35 g) to the
    right' for station k."""
    geometry = road.crg.geometry
    crossfall, kappa = float(geometry.crossfall[k]), float(geometry.curvature_1_m[k])
    lateral = float(specific_forces(crossfall, kappa, speed_m_s, g_m_s2)[0])
    if kappa == 0.0:
        where = "straight"
    else:
        hand = "left" if kappa > 0 else "right"
        where = f"a {hand}-hand curve of radius {1 / abs(kappa):.0f} m"
    side = "left" if lateral > 0 else "right"
    return (
        f"{where}, crossfall {100 * crossfall:.1f} %: lateral {abs(lateral):.2f} m/s2"
        f" ({abs(lateral) / g_m_s2:.2f} g) to the {side}"
    )


def _worst_stations(road: RealRoad, speed_m_s: float, g_m_s2: float) -> list[int]:
    """The stations whose lateral/normal ratio is largest to the left and to the right."""
    geometry = road.crg.geometry
    lateral, normal = specific_forces(geometry.crossfall, geometry.curvature_1_m, speed_m_s, g_m_s2)
    ratio = lateral / normal
    return sorted({int(np.argmax(ratio)), int(np.argmin(ratio))})


def _refusal(runner: FmuRunner, crossfall: float, curvature_1_m: float, speed_m_s: float):
    """Why the vehicle cannot stand in this geometry at this speed, or None if it can."""
    geometry = (np.array([crossfall]), np.array([curvature_1_m]))
    try:
        result = runner.drive(np.zeros(1), np.zeros(1), 1e-3, speed_m_s, 0.0, {}, (), geometry)
    except FmuSetupError as error:
        return str(error)
    label, force = min(((k, float(v[0])) for k, v in result.forces.items()), key=lambda t: t[1])
    if force <= 0.0:
        return f"its static equilibrium puts the {WHEEL_WORDS.get(label, label)} tyre at {force} N"
    return None


def _first_refusal(runner: FmuRunner, road: RealRoad, speed_kmh: float, g_m_s2: float):
    """(station, reason) of a station where the vehicle cannot stand at speed_kmh, or None."""
    geometry = road.crg.geometry
    for k in _worst_stations(road, speed_kmh / 3.6, g_m_s2):
        reason = _refusal(
            runner, float(geometry.crossfall[k]), float(geometry.curvature_1_m[k]), speed_kmh / 3.6
        )
        if reason is not None:
            return k, reason
    return None


def steady_speed_limit_kmh(runner: FmuRunner, road: RealRoad, refused_at_kmh: float) -> float:
    """The highest speed below refused_at_kmh [km/h] at which the vehicle stands at every
    station of the road (to within 1 km/h, rounded down), 0 if not even at MIN_SPEED_KMH."""
    g_m_s2 = gravity(runner)
    if _first_refusal(runner, road, MIN_SPEED_KMH, g_m_s2) is not None:
        return 0.0
    low, high = MIN_SPEED_KMH, refused_at_kmh
    for _ in range(BISECTIONS):
        middle = (low + high) / 2
        if _first_refusal(runner, road, middle, g_m_s2) is None:
            low = middle
        else:
            high = middle
    return float(math.floor(low))


def _advice(limit_kmh: float) -> str:
    if limit_kmh <= 0.0:
        return "it cannot stand there at any speed from 5 km/h: check --lane-offset and the file"
    suggestion = 5 * math.floor(limit_kmh / 5) if limit_kmh >= 10 else math.floor(limit_kmh)
    return (
        f"it keeps every wheel on the road in the steady state up to about {limit_kmh:.0f} km/h:"
        f" try a lower --speed, e.g. --speed {suggestion:g}"
    )


def _fmu_words(reason: str) -> str:
    """The FMU's reason in short: the lateral acceleration it names and the tyre it lifts."""
    acceleration = re.search(r"lateral acceleration of (\S+) m/s2", reason)
    tyre = re.search(r"puts the (.+?) tyre at (\S+) N", reason)
    if acceleration and tyre:
        return (
            f"a lateral acceleration of {acceleration[1]} m/s2 (V^2 kappa) puts its {tyre[1]}"
            f" tyre at {tyre[2]} N"
        )
    if tyre:
        return f"{tyre[1]} tyre at {tyre[2]} N"
    return " ".join(reason.split())


def check_speed(runner: FmuRunner, road: RealRoad, speed_kmh: float) -> None:
    """Refuse a speed at which the vehicle cannot stand at some station of the road (UsageError,
    naming the station, the FMU's reason and the speed it can take). An FMU without geometry
    inputs feels no curve: nothing to check."""
    if runner.layout.geometry_inputs is None:
        return
    g_m_s2 = gravity(runner)
    refusal = _first_refusal(runner, road, speed_kmh, g_m_s2)
    if refusal is None:
        return
    k, reason = refusal
    limit = steady_speed_limit_kmh(runner, road, speed_kmh)
    u = road.crg.profile.x[k] + road.u_start_m
    raise UsageError(
        f"at {speed_kmh:g} km/h {runner.path.name} cannot stand at u = {u:g} m of {road.file}"
        f" ({describe_station(road, k, speed_kmh / 3.6, g_m_s2)}): {_fmu_words(reason)}, the"
        f" truck would roll over; {_advice(limit)}"
    )


def check_wheels_on_road(
    runner: FmuRunner,
    road: RealRoad,
    result: RunResult,
    speed_kmh: float,
    axle_positions_m: np.ndarray,
) -> None:
    """Refuse a run in which a wheel left the road (a force of 0 N), naming where: the linear
    model does not hold beyond, and its criteria would be a truck's that rolls over."""
    labels = runner.layout.labels
    forces = np.column_stack([result.forces[label] for label in labels])
    lifted = np.min(forces, axis=1) <= 0.0
    if not lifted.any():
        return
    k = int(np.argmax(lifted))
    column = int(np.argmin(forces[k]))
    label = labels[column]
    x = road.crg.profile.x
    # Output k belongs to the first axle at station k (drive_section); the wheel's axle trails.
    first_axle_x = x[min(k, x.size - 1)]
    wheel_x = first_axle_x - float(axle_positions_m[column // 2])
    station = int(np.clip(np.searchsorted(x, wheel_x), 0, x.size - 1))
    g_m_s2 = gravity(runner)
    seconds = float(np.count_nonzero(lifted)) * float(result.time_s[1] - result.time_s[0])
    if runner.layout.geometry_inputs is None:
        why = "the road's roughness lifts it: try a lower --speed"
    elif _first_refusal(runner, road, speed_kmh, g_m_s2) is None:
        why = (
            "every station stands at this speed in the steady state, so the roll overshoot in a"
            " transition or the roughness lifts it: try a lower --speed"
        )
    else:
        why = _advice(steady_speed_limit_kmh(runner, road, speed_kmh))
    raise UsageError(
        f"at {speed_kmh:g} km/h the {WHEEL_WORDS.get(label, label)} wheel of {runner.path.name}"
        f" leaves the road at u = {wheel_x + road.u_start_m:.1f} m of {road.file}"
        f" ({describe_station(road, station, speed_kmh / 3.6, g_m_s2)}; {seconds:.2f} s with a"
        f" wheel off the road in all): the truck would roll over or hop, and the model holds only"
        f" while every wheel presses on the road; {why}"
    )
