"""The numbers of a real-road run: its criteria row, its traces along the road, and the tyre
loads on each steady piece of the road (a straight, or a curve between its transitions).

The row has the criteria as `harness drive` computes them (over the test section, normalised
by the vehicle's own static aggregates) with the provenance before them: the CRG file and its
sha256, what was read from it, the FMU and its sha256, speed and lane offset. The traces are
per road station: the geometry there and each wheel's force when its axle stands on it (so a
curve shows at the same x in every trace).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..runs.code_version import code_version
from ..runs.criteria import SectionForces
from .limits import specific_forces
from .road import RealRoad

#: Resolution at which curvature [1/m] and crossfall [1] count as unchanged along a piece: a
#: clothoid changes its curvature by more than 1e-7 1/m per 0.01 m station unless it is
#: hundreds of kilometres long; a CRG file's reference line carries ~1e-12 of round-off.
CURVATURE_RESOLUTION_1_M = 1e-7
CROSSFALL_RESOLUTION = 1e-6
#: A steady piece counts if it is this long once trimmed [m].
MIN_PIECE_M = 20.0
#: Trimmed from either end of a steady piece besides the wheelbase [m]: the roll and bounce
#: transients of the transition (about a second at 60-80 km/h) die out over it.
SETTLE_M = 20.0


def criteria_row(
    provenance: dict[str, object], criteria: dict[str, float], ignored: list[str]
) -> dict[str, object]:
    """One row: provenance first, then the criteria, then what the FMU ignored (an FMU without
    geometry inputs: the 'ignored' column of harness drive's and sweep's rows)."""
    return {**provenance, **criteria, "ignored": "; ".join(ignored), "harness_code": code_version()}


def traces(road: RealRoad, section: SectionForces, speed_m_s: float, g_m_s2: float) -> pd.DataFrame:
    """Per station of the test section: u and x [m], crossfall [1], curvature [1/m], the
    lateral specific force [m/s^2, + = left], the two wheel paths' heights above the crossfall
    plane [m] and each wheel's force [N] when its axle stands on the station."""
    x = section.stations_m
    profile, geometry = road.crg.profile, road.crg.geometry
    crossfall, curvature = geometry.at(x)
    lateral, _ = specific_forces(crossfall, curvature, speed_m_s, g_m_s2)
    table = {
        "u_m": x + road.u_start_m,
        "x_m": x,
        "crossfall": crossfall,
        "curvature_1_m": curvature,
        "lateral_m_s2": lateral,
        "left_m": np.interp(x, profile.x, profile.left),
        "right_m": np.interp(x, profile.x, profile.right),
    }
    for label in section.labels:
        table[f"Fz_{label}_N"] = section.forces[label]
    return pd.DataFrame(table)


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges over which the (quantised) values stay the same."""
    breaks = np.flatnonzero(np.diff(values) != 0) + 1
    edges = np.concatenate([[0], breaks, [values.size]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


def piece_name(curvature_1_m: float) -> str:
    """'straight', 'left-hand curve R 300 m', 'right-hand curve R 400 m'."""
    if abs(curvature_1_m) < CURVATURE_RESOLUTION_1_M:
        return "straight"
    hand = "left" if curvature_1_m > 0 else "right"
    return f"{hand}-hand curve R {1 / abs(curvature_1_m):.0f} m"


def steady_pieces(table: pd.DataFrame, labels: tuple[str, ...], wheelbase_m: float) -> pd.DataFrame:
    """The mean tyre loads on each piece of constant curvature and crossfall, trimmed by the
    wheelbase and SETTLE_M at both ends (so that every axle has been on it a while): what a
    curve does to the two wheel paths, without the roughness's ups and downs. Empty where the
    geometry changes everywhere (a short hand-made sample)."""
    key = np.round(table["curvature_1_m"].to_numpy() / CURVATURE_RESOLUTION_1_M) + 1j * np.round(
        table["crossfall"].to_numpy() / CROSSFALL_RESOLUTION
    )
    u = table["u_m"].to_numpy()
    trim = wheelbase_m + SETTLE_M
    rows = []
    for start, end in _runs(key):
        keep = (u >= u[start] + trim) & (u <= u[end - 1] - trim)
        if not keep.any() or u[keep][-1] - u[keep][0] < MIN_PIECE_M:
            continue
        piece = table[keep]
        curvature = float(piece["curvature_1_m"].mean())
        row = {
            "piece": piece_name(curvature),
            "u_from_m": float(piece["u_m"].iloc[0]),
            "u_to_m": float(piece["u_m"].iloc[-1]),
            "crossfall_pct": 100.0 * float(piece["crossfall"].mean()),
            "curvature_1_km": 1000.0 * curvature,
            "lateral_m_s2": float(piece["lateral_m_s2"].mean()),
        }
        for label in labels:
            row[f"Fz_{label}_kN"] = float(piece[f"Fz_{label}_N"].mean()) / 1000.0
        for left, right in zip(labels[0::2], labels[1::2]):
            row[f"L-R_{left[:-1]}_kN"] = row[f"Fz_{left}_kN"] - row[f"Fz_{right}_kN"]
        rows.append(row)
    return pd.DataFrame(rows)


def finite_or_blank(value: float) -> object:
    """inf (a straight road's radius) as an empty CSV cell."""
    return "" if isinstance(value, float) and not math.isfinite(value) else value
