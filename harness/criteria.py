"""Road-damage criteria of one run (source sections 2.1.1 and 3).

Forces are sampled once per road sample: at sample k the front axle stands on station x_k and
the rear axle on x_k - L. Every criterion is taken over the test section (x >= 0, after the
lead-in) and, for the rear tyres, over the samples where the rear axle is on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TYRES = ("fl", "fr", "rl", "rr")
#: Static first- and fourth-power aggregate forces of the base model (source, section 3):
#: front + rear static tyre force per side, 30 588 + 39 029 N, and their fourth powers.
STATIC_A1_N = 69_617.0
STATIC_A4_N4 = 3.2e18
PERCENTILES = (95, 99)


@dataclass(frozen=True)
class SectionForces:
    """Tyre forces on the test section, each trace aligned to road stations [N]."""

    stations_m: np.ndarray
    front_left: np.ndarray
    front_right: np.ndarray
    rear_left: np.ndarray  # rear tyre force when the rear axle is at the same station
    rear_right: np.ndarray

    def traces(self) -> tuple[np.ndarray, ...]:
        """The four tyre-force traces, fl, fr, rl, rr."""
        return (self.front_left, self.front_right, self.rear_left, self.rear_right)


def align_to_stations(
    forces: dict[str, np.ndarray],
    front_stations_m: np.ndarray,
    wheelbase_m: float,
    section_m: tuple[float, float],
) -> SectionForces:
    """Cut the traces to the test section and shift the rear by the wheelbase.

    forces[k] belongs to the front axle at front_stations_m[k]; the rear axle stands on
    station x when the front is at x + L, so its trace is read at x + L (interpolated when L is
    not a whole number of samples).
    """
    x = np.asarray(front_stations_m, dtype=float)
    start, end = section_m
    if end - start <= 0:
        raise ValueError(f"empty test section {section_m}")
    if x[-1] < end + wheelbase_m - 1e-9 * max(1.0, abs(end)):
        raise ValueError(
            f"the run ends with the front axle at {x[-1]:.3f} m: the rear axle needs the road up"
            f" to {end + wheelbase_m:.3f} m to cross the test section ending at {end:.3f} m"
        )
    keep = (x >= start - 1e-9) & (x <= end + 1e-9)
    stations = x[keep]
    rear = {
        side: np.interp(stations + wheelbase_m, x, np.asarray(forces[f"Fz_r{side}"], float))
        for side in "lr"
    }
    return SectionForces(
        stations_m=stations,
        front_left=np.asarray(forces["Fz_fl"], float)[keep],
        front_right=np.asarray(forces["Fz_fr"], float)[keep],
        rear_left=rear["l"],
        rear_right=rear["r"],
    )


def percentage_difference(left: float, right: float) -> float:
    """Eq. 35: (left - right) / mean(left, right), in percent."""
    return 100.0 * (left - right) / (0.5 * (left + right))


def aggregate(front: np.ndarray, rear: np.ndarray, power: int) -> np.ndarray:
    """Eq. 3: the n-th power aggregate force of one side at each station [N^n]."""
    return front**power + rear**power


def contact_stress_damage(
    front: np.ndarray, rear: np.ndarray, power: int, areas_m2: tuple[float, float]
) -> np.ndarray:
    """Eq. 5: sum over axles of (P_j / a_j)^n at each station, a_j the nominal contact area."""
    return (front / areas_m2[0]) ** power + (rear / areas_m2[1]) ** power


def dafc(a4: np.ndarray, static_a4: float = STATIC_A4_N4) -> float:
    """Eq. 4: dynamic aggregate force coefficient 1.65 sigma(A4) / m(A4) + 1."""
    return 1.65 * float(np.std(a4)) / static_a4 + 1.0


def criteria(section: SectionForces) -> dict[str, float]:
    """The results-schema criteria of one run (harness README, 'Results')."""
    traces = {
        "fl": section.front_left,
        "fr": section.front_right,
        "rl": section.rear_left,
        "rr": section.rear_right,
    }
    out: dict[str, float] = {}
    for tyre, force in traces.items():
        mean = float(np.mean(force))
        out[f"mean_{tyre}"] = mean
        out[f"dlc_{tyre}"] = float(np.std(force)) / mean  # Eq. 2
    sides = {
        "L": (section.front_left, section.rear_left),
        "R": (section.front_right, section.rear_right),
    }
    stats: dict[str, dict[str, float]] = {}
    for power, static in ((1, STATIC_A1_N), (4, STATIC_A4_N4)):
        for side, (front, rear) in sides.items():
            a = aggregate(front, rear, power)
            name = f"A{power}_{side}"
            stats[name] = {"mean": float(np.mean(a))}
            for p in PERCENTILES:
                stats[name][f"p{p}"] = float(np.percentile(a, p))
            for key, value in stats[name].items():
                out[f"{name}_{key}"] = value / static
            if power == 4:
                out[f"dafc_{side}"] = dafc(a)
    for power in (1, 4):
        for key in ("mean", "p95", "p99"):
            out[f"pd_A{power}_{key}"] = percentage_difference(
                stats[f"A{power}_L"][key], stats[f"A{power}_R"][key]
            )
    return out
