"""Road-damage criteria of one run (source sections 2.1.1 and 3), for a vehicle of N axles.

Forces are sampled once per road sample: at sample k the first axle stands on station x_k and
axle j on x_k - x_j (x_j its distance behind the first). Every criterion is taken over the test
section (x >= 0, after the lead-in), each axle's force read when that axle stands on the
station.

The aggregate criteria are normalised by a static aggregate: the dissertation's base model's
(STATIC_A1_N, STATIC_A4_N4) in `reproduce`, so that Tables E.1-E.49 compare as published; the
vehicle's own (`static_aggregates`) everywhere else. The absolute values are reported too.

The damage per pass of other power laws (`power_law_criteria`: exponents EXPONENTS, the
dissertation's Future Work 8) is always normalised by the vehicle's own static aggregate of
that power, whatever the run's normalisation of A1/A4.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

TYRES = ("fl", "fr", "rl", "rr")
#: Static first- and fourth-power aggregate forces of the base model (source, section 3):
#: front + rear static tyre force per side, 30 588 + 39 029 N, and their fourth powers.
STATIC_A1_N = 69_617.0
STATIC_A4_N4 = 3.2e18
DISSERTATION_STATIC = (STATIC_A1_N, STATIC_A4_N4)
PERCENTILES = (95, 99)
POWERS = (1, 4)
SIDES = ("L", "R")
#: Unit of an absolute aggregate of each power, in its column name.
POWER_UNIT = {1: "N", 4: "N4"}
#: Exponents n of the power laws of the damage per pass, sum over axles of F^n (Future Work 8:
#: pavement studies use exponents other than the fourth-power law's 4).
EXPONENTS = (2, 4, 6, 8, 12)
#: Statistics over the test section of each wheel path's F^n aggregate.
POWER_LAW_KEYS = ("mean", "p95")
#: Per-wheel columns start with one of these (mean_fl, dlc_1r, F4_p95_rl): a vehicle of another
#: axle layout has others. Every other criterion is per wheel path, common to all vehicles.
PER_WHEEL_PREFIXES = ("mean_", "dlc_", *(f"F{n}_p95_" for n in EXPONENTS))


def per_wheel(column: str) -> bool:
    """Whether a results column is one wheel's (its name carries the wheel's label)."""
    return column.startswith(PER_WHEEL_PREFIXES)


@dataclass(frozen=True)
class SectionForces:
    """Tyre forces on the test section, each trace aligned to road stations [N].

    labels name the wheels left then right for each axle, front to rear (fl, fr, rl, rr for
    two axles); forces[label] is that wheel's force when its axle stands on each station.
    """

    stations_m: np.ndarray
    labels: tuple[str, ...]
    forces: Mapping[str, np.ndarray]

    def traces(self) -> tuple[np.ndarray, ...]:
        """Every wheel's trace, in label order."""
        return tuple(self.forces[label] for label in self.labels)

    def side(self, side: str) -> list[np.ndarray]:
        """The traces of one wheel path (L or R), front to rear."""
        index = SIDES.index(side)
        return [self.forces[label] for label in self.labels[index::2]]


def align_to_stations(
    forces: Mapping[str, np.ndarray],
    first_axle_stations_m: np.ndarray,
    axle_positions_m: Sequence[float],
    section_m: tuple[float, float],
    labels: Sequence[str] = TYRES,
) -> SectionForces:
    """Cut the traces to the test section, each axle's read when it stands on the station.

    forces[label][k] belongs to the first axle at first_axle_stations_m[k]; axle j stands on
    station x when the first is at x + x_j, so its traces are read there (interpolated when
    x_j is not a whole number of samples).
    """
    x = np.asarray(first_axle_stations_m, dtype=float)
    start, end = section_m
    if end - start <= 0:
        raise ValueError(f"empty test section {section_m}")
    last = float(max(axle_positions_m))
    if x[-1] < end + last - 1e-9 * max(1.0, abs(end)):
        raise ValueError(
            f"the run ends with the front axle at {x[-1]:.3f} m: the rear axle needs the road up"
            f" to {end + last:.3f} m to cross the test section ending at {end:.3f} m"
        )
    keep = (x >= start - 1e-9) & (x <= end + 1e-9)
    stations = x[keep]
    aligned = {}
    for axle, position in enumerate(axle_positions_m):
        for label in labels[2 * axle : 2 * axle + 2]:
            trace = np.asarray(forces[label], float)
            aligned[label] = (
                trace[keep] if position == 0 else np.interp(stations + position, x, trace)
            )
    return SectionForces(stations_m=stations, labels=tuple(labels), forces=aligned)


#: Consecutive axles at most this far apart form one axle group (tandem, tridem) [m]: 96 in.,
#: the most the US federal definition of a tandem axle (23 CFR 658.5) allows between two of its
#: axles (that rule bounds the group's span; a tridem's is counted axle by axle here).
GROUP_SPACING_M = 96 * 0.0254


def axle_groups(axle_positions_m: Sequence[float]) -> list[list[int]]:
    """Indices of the axles of each group, front to rear: [[0], [1, 2], [3, 4, 5]] for a 6x4
    tractor-semitrailer."""
    groups = [[0]]
    for i in range(1, len(axle_positions_m)):
        if axle_positions_m[i] - axle_positions_m[i - 1] <= GROUP_SPACING_M + 1e-9:
            groups[-1].append(i)
        else:
            groups.append([i])
    return groups


def group_criteria(section: SectionForces, groups: Sequence[Sequence[int]]) -> dict[str, float]:
    """Per axle group g (1 = front): the fourth-power aggregate of each wheel path over the
    group's axles, its mean and 95th percentile [N^4], and their left/right difference (Eq. 35):
    which group carries the damage, and the crossfall's share of it."""
    out: dict[str, float] = {}
    for g, axles in enumerate(groups, start=1):
        stats = {}
        for side in SIDES:
            traces = section.side(side)
            a4 = aggregate([traces[i] for i in axles], 4)
            stats[side] = {"mean": float(np.mean(a4)), "p95": float(np.percentile(a4, 95))}
            for key, value in stats[side].items():
                out[f"A4_{side}_{key}_g{g}_N4"] = value
        for key in ("mean", "p95"):
            out[f"pd_A4_{key}_g{g}"] = percentage_difference(stats["L"][key], stats["R"][key])
    return out


def half_axle_loads(static_wheel_loads_n: Sequence[float]) -> np.ndarray:
    """Half of each axle's static load [N], front to rear, from the static load per wheel in
    label order (left then right for each axle: fl, fr, rl, rr)."""
    loads = np.asarray(static_wheel_loads_n, float)
    if loads.ndim != 1 or loads.size % 2:
        raise ValueError(f"static wheel loads come in left/right pairs, got {loads.size}")
    return (loads[0::2] + loads[1::2]) / 2.0


def static_aggregate(static_wheel_loads_n: Sequence[float], power: int) -> float:
    """The vehicle's own static aggregate of power n of one wheel path [N^n]: the sum over axles
    of half the axle's static load on a level road, to the power n. Both paths share it, as
    both share the dissertation's, so that a crossfall shows as L above R."""
    return float(np.sum(half_axle_loads(static_wheel_loads_n) ** power))


def static_aggregates(static_wheel_loads_n: Sequence[float]) -> tuple[float, float]:
    """The vehicle's own static aggregates (A1 [N], A4 [N^4]) of one wheel path
    (static_aggregate of powers 1 and 4)."""
    return static_aggregate(static_wheel_loads_n, 1), static_aggregate(static_wheel_loads_n, 4)


def percentage_difference(left: float, right: float) -> float:
    """Eq. 35: (left - right) / mean(left, right), in percent."""
    return 100.0 * (left - right) / (0.5 * (left + right))


def aggregate(traces: Sequence[np.ndarray], power: int) -> np.ndarray:
    """Eq. 3: the n-th power aggregate force of one wheel path at each station [N^n]: the sum
    over its axles."""
    total = traces[0] ** power
    for trace in traces[1:]:
        total = total + trace**power
    return total


def contact_stress_damage(
    traces: Sequence[np.ndarray], power: int, areas_m2: Sequence[float]
) -> np.ndarray:
    """Eq. 5: sum over axles of (P_j / a_j)^n at each station, a_j the nominal contact area."""
    return aggregate([trace / area for trace, area in zip(traces, areas_m2)], power)


def dafc(a4: np.ndarray, static_a4: float = STATIC_A4_N4) -> float:
    """Eq. 4: dynamic aggregate force coefficient 1.65 sigma(A4) / m(A4) + 1."""
    return 1.65 * float(np.std(a4)) / static_a4 + 1.0


def power_law_columns(labels: Sequence[str] = TYRES) -> list[str]:
    """The columns power_law_criteria gives for wheels of these labels, in order: per wheel
    path (F4_L_mean, F4_L_p95, F4_R_mean, ...), per wheel (F4_p95_fl, ...), then the paths'
    left/right differences (pd_F4_mean, pd_F4_p95)."""
    paths = [f"F{n}_{s}_{k}" for n in EXPONENTS for s in SIDES for k in POWER_LAW_KEYS]
    wheels = [f"F{n}_p95_{label}" for n in EXPONENTS for label in labels]
    differences = [f"pd_F{n}_{k}" for n in EXPONENTS for k in POWER_LAW_KEYS]
    return paths + wheels + differences


def power_law_criteria(
    section: SectionForces, static_wheel_loads_n: Sequence[float]
) -> dict[str, float]:
    """The damage per pass of each wheel path under power laws of the exponents EXPONENTS.

    For each n: F{n}_{L,R}_mean and _p95, the mean and 95th percentile over the test section's
    stations of the path's aggregate sum over axles of F^n (Eq. 3 with power n; its mean is
    the damage per pass of that path, the fourth-power law's own quantity for n = 4), divided by
    the vehicle's own static aggregate of power n (static_aggregate); F{n}_p95_{label}, the
    95th percentile of one wheel's F^n divided by its half-axle static load to the power n;
    pd_F{n}_mean and _p95, the paths' left/right differences (Eq. 35), in %.

    Always normalised by the vehicle's own static loads (static_wheel_loads_n, in the section's
    label order), also in a run whose A1/A4 take the dissertation's normalisation: constant
    forces at the half-axle static loads give 1 for every n, and F4_*_mean/_p95 equal A4's
    under the vehicle's own normalisation. The forces are divided by the largest half-axle
    load before the power, so that F^12 of any plausible load stays far from overflow.
    """
    half = half_axle_loads(static_wheel_loads_n)
    if 2 * half.size != len(section.labels):
        raise ValueError(
            f"{len(static_wheel_loads_n)} static wheel loads for the {len(section.labels)}"
            f" wheels {', '.join(section.labels)}"
        )
    scale = float(np.max(half))
    relative = half / scale
    out: dict[str, float] = {}
    for n in EXPONENTS:
        normaliser = float(aggregate(list(relative), n))  # summed as the traces are
        stats: dict[str, dict[str, float]] = {}
        for side in SIDES:
            a = aggregate([trace / scale for trace in section.side(side)], n) / normaliser
            stats[side] = {"mean": float(np.mean(a)), "p95": float(np.percentile(a, 95))}
            for key in POWER_LAW_KEYS:
                out[f"F{n}_{side}_{key}"] = stats[side][key]
        for index, label in enumerate(section.labels):
            wheel = (section.forces[label] / half[index // 2]) ** n
            out[f"F{n}_p95_{label}"] = float(np.percentile(wheel, 95))
        for key in POWER_LAW_KEYS:
            out[f"pd_F{n}_{key}"] = percentage_difference(stats["L"][key], stats["R"][key])
    return {name: out[name] for name in power_law_columns(section.labels)}


def criteria(
    section: SectionForces,
    static: tuple[float, float] = DISSERTATION_STATIC,
    static_wheel_loads_n: Sequence[float] | None = None,
) -> dict[str, float]:
    """The results-schema criteria of one run (docs/harness.md, 'Sweeps': the columns).

    static: (A1, A4) the aggregates are normalised by; the absolute values are the columns
    named with their unit (A4_L_p95_N4). static_wheel_loads_n: the vehicle's static load per
    wheel label [N]; given, the power-law columns (power_law_criteria, always normalised by
    these loads) are added.
    """
    out: dict[str, float] = {}
    for label in section.labels:
        force = section.forces[label]
        mean = float(np.mean(force))
        out[f"mean_{label}"] = mean
        out[f"dlc_{label}"] = float(np.std(force)) / mean  # Eq. 2
    stats: dict[str, dict[str, float]] = {}
    for power, normaliser in zip(POWERS, static):
        for side in SIDES:
            a = aggregate(section.side(side), power)
            name = f"A{power}_{side}"
            stats[name] = {"mean": float(np.mean(a))}
            for p in PERCENTILES:
                stats[name][f"p{p}"] = float(np.percentile(a, p))
            for key, value in stats[name].items():
                out[f"{name}_{key}"] = value / normaliser
                out[f"{name}_{key}_{POWER_UNIT[power]}"] = value
            if power == 4:
                out[f"dafc_{side}"] = dafc(a, normaliser)
    for power in POWERS:
        for key in ("mean", "p95", "p99"):
            out[f"pd_A{power}_{key}"] = percentage_difference(
                stats[f"A{power}_L"][key], stats[f"A{power}_R"][key]
            )
    out["static_A1_N"], out["static_A4_N4"] = static
    if static_wheel_loads_n is not None:
        out.update(power_law_criteria(section, static_wheel_loads_n))
    return out
