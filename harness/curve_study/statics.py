"""The vehicles' static states on a steady curve, read from the FMUs' own outputs at t = 0.

Three uses, all from the equilibrium each FMU starts in (docs/model.md section 11):

- **Beyond rollover.** A set-up whose static equilibrium puts a wheel at or below 0 N is refused
  by the FMU ("cannot stand"): the vehicle would tip over before the road's roughness did
  anything. Such a point has no road damage to measure; it is recorded, not driven.
- **Rollover threshold.** The models are linear in the path curvature, so each wheel's static
  load is a straight line in the centripetal acceleration v^2/R; where the lightest one reaches
  0 N is the static rollover threshold, stated in the report so that the refused points can be
  read against it.
- **Balance check.** On a curve of radius R with superelevation e the lateral specific force
  vanishes at v^2 = g R e (rigid-body statics); there the static left/right load difference
  must be 0 to round-off, and of the other sign beyond it.

Left curves only (curvature > 0): a right curve is the mirror image, left and right swapped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..runs.criteria import percentage_difference
from ..vehicles.fmu_runner import FmuRunner, FmuSetupError

#: Standard gravity [m/s2], for FMUs without a parameter g.
STANDARD_GRAVITY_M_S2 = 9.81
#: The words of the FMUs' refusal of a set-up that would tip over.
CANNOT_STAND = "cannot stand"
#: The speed and the centripetal acceleration the rollover threshold is extrapolated from.
THRESHOLD_SPEED_KMH = 60.0
THRESHOLD_PROBE_M_S2 = 0.25


def curve_radius_m(curvature_1_m: float) -> float:
    """The radius [m] of a curvature, to 12 digits (inf: straight), so that a radius read back
    from a run's curvature is the grid's radius: 1 / (1 / 49) is 49.00000000000001."""
    return math.inf if curvature_1_m == 0 else float(f"{1.0 / curvature_1_m:.12g}")


@dataclass(frozen=True)
class CurveSetup:
    """One steady-state operating point: a left curve (or the straight road) at a speed."""

    radius_m: float  # math.inf: the straight road
    superelevation_pct: float  # the crossfall, + = tilted into the (left) curve
    speed_kmh: float

    @property
    def curvature_1_m(self) -> float:
        return 0.0 if math.isinf(self.radius_m) else 1.0 / self.radius_m

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def centripetal_m_s2(self) -> float:
        """v^2 / R, toward the centre of the curve."""
        return self.speed_m_s**2 * self.curvature_1_m

    def net_lateral_m_s2(self, g_m_s2: float) -> float:
        """v^2/R - g e: the outward (rightward) lateral acceleration the crossfall leaves."""
        return self.centripetal_m_s2 - g_m_s2 * self.superelevation_pct / 100.0


def gravity_m_s2(runner: FmuRunner) -> float:
    """The vehicle's own g (its parameter), so that the balance speed is the model's."""
    return float(runner.defaults().get("g", STANDARD_GRAVITY_M_S2))


def balance_speed_kmh(radius_m: float, superelevation_pct: float, g_m_s2: float) -> float:
    """sqrt(g R e) [km/h]: the speed at which the curve's centripetal acceleration equals the
    superelevation's g e, so that no lateral force is left; NaN where there is none (straight,
    or a road not tilted into the curve)."""
    e = superelevation_pct / 100.0
    if math.isinf(radius_m) or e <= 0.0:
        return math.nan
    return math.sqrt(g_m_s2 * radius_m * e) * 3.6


def static_loads_n(runner: FmuRunner, setup: CurveSetup) -> dict[str, float]:
    """Each wheel's static load [N] on the curve (the FMU's outputs at t = 0, level heights);
    raises FmuSetupError where the FMU refuses the set-up."""
    geometry = (np.zeros(1), np.array([setup.curvature_1_m]))
    result = runner.drive(
        np.zeros(1),
        np.zeros(1),
        1e-3,
        setup.speed_m_s,
        setup.superelevation_pct / 100.0,
        {},
        (),
        geometry,
    )
    return {label: float(trace[0]) for label, trace in result.forces.items()}


def is_rollover(error: FmuSetupError) -> bool:
    """The FMU refused the set-up because a wheel's static load would be at or below 0 N."""
    return CANNOT_STAND in str(error)


def _sides(runner: FmuRunner, loads: dict[str, float]) -> tuple[list[float], list[float]]:
    labels = runner.layout.labels
    return [loads[k] for k in labels[0::2]], [loads[k] for k in labels[1::2]]


def static_row(runner: FmuRunner, model: str, setup: CurveSetup, weight_n: float) -> dict:
    """One row of the static table: the left/right loads, their difference, the static L/R
    difference of the fourth-power aggregate (Eq. 35 of static loads), the lightest wheel; or
    status 'beyond rollover' with the FMU's message. Other refusals are raised (bad input)."""
    g = gravity_m_s2(runner)
    row = {
        "model": model,
        "radius_m": setup.radius_m,
        "superelevation_pct": setup.superelevation_pct,
        "speed_kmh": setup.speed_kmh,
        "centripetal_m_s2": setup.centripetal_m_s2,
        "net_lateral_m_s2": setup.net_lateral_m_s2(g),
        "balance_kmh": balance_speed_kmh(setup.radius_m, setup.superelevation_pct, g),
    }
    try:
        loads = static_loads_n(runner, setup)
    except FmuSetupError as error:
        if not (setup.curvature_1_m and is_rollover(error)):
            raise
        message = " ".join(str(error).split())
        return {**row, "status": "beyond rollover", "message": message}
    left, right = _sides(runner, loads)
    lightest = min(loads, key=loads.get)
    return {
        **row,
        "status": "stands",
        "load_L_N": sum(left),
        "load_R_N": sum(right),
        "dF_LR_N": sum(left) - sum(right),
        "dF_over_weight": (sum(left) - sum(right)) / weight_n,
        "static_pd_A4": percentage_difference(
            float(np.sum(np.power(left, 4))), float(np.sum(np.power(right, 4)))
        ),
        "lightest_wheel": lightest,
        "lightest_wheel_N": loads[lightest],
        "message": "",
    }


def level_weight_n(runner: FmuRunner) -> float:
    """The vehicle's weight on its wheels on a level straight road [N]."""
    return sum(static_loads_n(runner, CurveSetup(math.inf, 0.0, THRESHOLD_SPEED_KMH)).values())


def rollover_threshold(runner: FmuRunner, model: str, superelevation_pct: float) -> dict:
    """The centripetal acceleration v^2/R [m/s2] at which the lightest wheel's static load
    reaches 0 N on a left curve of this superelevation, from two static states (the loads are
    linear in the curvature), and the net lateral acceleration v^2/R - g e there."""
    g = gravity_m_s2(runner)
    speed_m_s = THRESHOLD_SPEED_KMH / 3.6
    straight = static_loads_n(runner, CurveSetup(math.inf, superelevation_pct, THRESHOLD_SPEED_KMH))
    radius_m = speed_m_s**2 / THRESHOLD_PROBE_M_S2
    curved = static_loads_n(runner, CurveSetup(radius_m, superelevation_pct, THRESHOLD_SPEED_KMH))
    reach = [
        -straight[k] / ((curved[k] - straight[k]) / THRESHOLD_PROBE_M_S2)
        for k in straight
        if curved[k] < straight[k]
    ]
    centripetal = min(reach) if reach else math.inf
    return {
        "model": model,
        "superelevation_pct": superelevation_pct,
        "centripetal_m_s2": centripetal,
        "net_lateral_m_s2": centripetal - g * superelevation_pct / 100.0,
        "net_lateral_g": (centripetal - g * superelevation_pct / 100.0) / g,
    }
