"""The curve study's answers, from its results and the vehicles' static states.

Every value is the mean over the road seeds with the standard deviation over them beside it
(`_sd`). A curve and the straight road of one crossfall run on the same roads (same seeds), so
ratios to the straight road are taken per seed before they are averaged.

Sign conventions (left curves only): crossfall + = left side lower; on a left curve the left
wheel path is the inner one, the right path the outer one. pd_A4_p95 = Eq. 35 of the left and
right p95 fourth-power aggregate forces: + where the left (inner, low) path carries more.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .statics import balance_speed_kmh, curve_radius_m

CELL = ["model", "radius_m", "superelevation_pct", "speed_kmh", "iri"]
MEASURES = ("A4_L_p95", "A4_R_p95", "pd_A4_p95")
DRIVEN, ROLLOVER = "driven", "beyond rollover"


def with_geometry(results: pd.DataFrame) -> pd.DataFrame:
    """results with radius_m (inf: straight) and superelevation_pct (the crossfall) columns."""
    radius = [curve_radius_m(float(c)) for c in results.curvature_1_m]
    return results.assign(radius_m=radius, superelevation_pct=results.crossfall_pct.astype(float))


def cells(
    results: pd.DataFrame, statics: pd.DataFrame, failed: pd.DataFrame, iris: list[float]
) -> pd.DataFrame:
    """One row per model, radius, superelevation, speed and IRI: status (driven, beyond
    rollover, or the failure of every seed's run: rolled over on the road, criteria failed),
    the seed means and spreads of A4_L_p95, A4_R_p95, pd_A4_p95 over the seeds driven (and how
    many failed, failed_seeds, and how), the lift-off time, and the set-up's net lateral
    acceleration and static pd_A4."""
    rows = with_geometry(results)
    stats = rows.groupby(CELL)[list(MEASURES)].agg(["mean", "std"])
    stats.columns = [m if s == "mean" else f"{m}_sd" for m, s in stats.columns]
    stats["seeds"] = rows.groupby(CELL).seed.nunique()
    stats["liftoff_s"] = rows.groupby(CELL).liftoff_s.mean()
    driven = stats.reset_index().assign(status=DRIVEN)
    grid = statics[~statics.at_balance]
    refused = grid[grid.status != "stands"][CELL[:-1]]
    refused = refused.merge(pd.DataFrame({"iri": iris}), how="cross").assign(status=ROLLOVER)
    parts = [driven, refused]
    if not failed.empty:  # a cell with some seeds driven keeps their mean, and says so
        lost = failed.groupby(CELL).agg(
            failed_seeds=("seed", "nunique"), failure=("status", "first")
        )
        lost = lost.reset_index()
        whole = lost[~_in(lost, driven)]
        driven = driven.merge(lost, on=CELL, how="left")
        parts = [driven, refused, whole.assign(status=whole.failure)]
    table = pd.concat(parts, ignore_index=True)
    setup = grid[["model", "radius_m", "superelevation_pct", "speed_kmh", "net_lateral_m_s2"]]
    table = table.merge(setup.assign(static_pd_A4=grid.get("static_pd_A4")), how="left")
    return table.sort_values(CELL).reset_index(drop=True)


def _in(table: pd.DataFrame, other: pd.DataFrame) -> pd.Series:
    keys = set(map(tuple, other[CELL].to_numpy().tolist()))
    return pd.Series([tuple(r) in keys for r in table[CELL].to_numpy().tolist()], table.index)


def zero_crossing_kmh(speeds_kmh, values) -> float:
    """The speed [km/h] where values (e.g. pd_A4_p95 over speed) cross 0, NaN if they do not.

    Interpolated linearly in v^2, not in v: the lateral acceleration a curve adds, v^2/R, is
    linear in v^2, and so is the static load transfer; a static root is found exactly. Where
    the values cross more than once (seed noise), the first crossing from + to - is taken: the
    crossfall's side at low speed, the curve's beyond."""
    pairs = sorted(
        (float(v), float(y))
        for v, y in zip(speeds_kmh, values)
        if math.isfinite(float(y)) and math.isfinite(float(v))
    )
    for v, y in pairs:
        if y == 0.0:
            return v
    crossings = []
    for (v0, y0), (v1, y1) in zip(pairs, pairs[1:]):
        if (y0 > 0) != (y1 > 0):
            square = v0**2 + (v1**2 - v0**2) * y0 / (y0 - y1)
            crossings.append((y0 < 0, math.sqrt(square)))
    return min(crossings)[1] if crossings else math.nan


def _straight_level(cells_table: pd.DataFrame) -> pd.DataFrame:
    """pd_A4_p95 on the level straight road (0 %) per model, speed and IRI: what the two wheel
    tracks' own roughness leaves when no lateral force acts."""
    level = cells_table[
        np.isinf(cells_table.radius_m)
        & (cells_table.superelevation_pct == 0)
        & (cells_table.status == DRIVEN)
    ]
    return level[["model", "speed_kmh", "iri", "pd_A4_p95"]].rename(
        columns={"pd_A4_p95": "level_pd_A4_p95"}
    )


BALANCE_COLUMNS = [
    *CELL[:3],
    "iri",
    "balance_kmh",
    "found_kmh",
    "found_minus_balance_kmh",
    "found_sd_kmh",
    "seeds_with_root",
    "corrected_kmh",
    "static_root_kmh",
    "static_dF_over_weight_at_balance",
    "speeds_driven",
    "note",
]
STATIC_BALANCE_COLUMNS = [
    *CELL[:3],
    "balance_kmh",
    "status",
    "dF_LR_N",
    "dF_over_weight",
    "static_pd_A4",
    "speeds_below",
    "inner_heavier_below",
    "speeds_above",
    "outer_heavier_above",
]


def _bracket(speeds: list[float], values: list[float]) -> str:
    """Where no zero crossing lies among the driven speeds, which side the balance is on (a
    phrase that follows 'the L/R difference vanishes')."""
    if len(speeds) < 2:
        return "at a speed one speed driven cannot show"
    finite = [y for y in values if math.isfinite(y)]
    if finite and all(y > 0 for y in finite):
        return f"above {max(speeds):g} km/h, the inner path ahead at every speed driven"
    if finite and all(y < 0 for y in finite):
        return f"below {min(speeds):g} km/h, the outer path ahead at every speed driven"
    return "at no speed driven"


def _span(speeds: list[float]) -> str:
    low, high = min(speeds), max(speeds)
    return f"{low:g}" if low == high else f"{low:g}-{high:g}"


def balance(
    cells_table: pd.DataFrame,
    results: pd.DataFrame,
    statics: pd.DataFrame,
    gravity: dict[str, float],
) -> pd.DataFrame:
    """Per model, curve, superelevation e > 0 and IRI: the speed at which the seed-mean
    pd_A4_p95 vanishes (found_kmh), each seed's (its spread), the same after subtracting the
    level straight road's pd_A4_p95 at each speed (corrected_kmh: the road's own left/right
    difference removed), and against them sqrt(g R e) and the static root (the static L/R load
    difference's zero over the grid's speeds, interpolated in v^2)."""
    rows = with_geometry(results)
    driven = cells_table[cells_table.status == DRIVEN]
    level = _straight_level(cells_table)
    grid = statics[~statics.at_balance & (statics.status == "stands")]
    at_balance = statics[statics.at_balance]
    out = []
    curves = driven[np.isfinite(driven.radius_m) & (driven.superelevation_pct > 0)]
    for (model, radius, e, iri), cell in curves.groupby(CELL[:3] + ["iri"]):
        cell = cell.sort_values("speed_kmh")
        speeds, values = cell.speed_kmh.tolist(), cell.pd_A4_p95.tolist()
        found = zero_crossing_kmh(speeds, values)
        per_seed = [
            zero_crossing_kmh(seed_rows.speed_kmh, seed_rows.pd_A4_p95)
            for _, seed_rows in rows[
                (rows.model == model)
                & (rows.radius_m == radius)
                & (rows.superelevation_pct == e)
                & (rows.iri == iri)
            ].groupby("seed")
        ]
        per_seed = [v for v in per_seed if math.isfinite(v)]
        corrected = cell.merge(level, on=["model", "speed_kmh", "iri"])
        static = grid[
            (grid.model == model) & (grid.radius_m == radius) & (grid.superelevation_pct == e)
        ]
        exact = at_balance[
            (at_balance.model == model)
            & (at_balance.radius_m == radius)
            & (at_balance.superelevation_pct == e)
        ]
        theory = balance_speed_kmh(radius, e, gravity[model])
        out.append(
            {
                "model": model,
                "radius_m": radius,
                "superelevation_pct": e,
                "iri": iri,
                "balance_kmh": theory,
                "found_kmh": found,
                "found_minus_balance_kmh": found - theory,
                "found_sd_kmh": float(np.std(per_seed, ddof=1)) if len(per_seed) > 1 else math.nan,
                "seeds_with_root": len(per_seed),
                "corrected_kmh": zero_crossing_kmh(
                    corrected.speed_kmh, corrected.pd_A4_p95 - corrected.level_pd_A4_p95
                ),
                "static_root_kmh": zero_crossing_kmh(static.speed_kmh, static.dF_LR_N),
                "static_dF_over_weight_at_balance": (
                    float(exact.dF_over_weight.iloc[0])
                    if len(exact) and exact.status.iloc[0] == "stands"
                    else math.nan
                ),
                "speeds_driven": _span(speeds),
                "note": "" if math.isfinite(found) else _bracket(speeds, values),
            }
        )
    return pd.DataFrame(out, columns=BALANCE_COLUMNS)


def static_balance(statics: pd.DataFrame) -> pd.DataFrame:
    """Per model, curve and superelevation e > 0: the static L/R load difference at sqrt(g R e)
    (over the weight) and whether it has the crossfall's sign (+: left, the inner path, loaded
    more) at every grid speed below it and the curve's (-) at every one above."""
    out = []
    grid = statics[~statics.at_balance & (statics.status == "stands")]
    for (model, radius, e), rows in statics[statics.at_balance].groupby(CELL[:3]):
        row = rows.iloc[0]
        speeds = grid[
            (grid.model == model) & (grid.radius_m == radius) & (grid.superelevation_pct == e)
        ]
        below = speeds[speeds.speed_kmh < row.speed_kmh].dF_LR_N
        above = speeds[speeds.speed_kmh > row.speed_kmh].dF_LR_N
        out.append(
            {
                "model": model,
                "radius_m": radius,
                "superelevation_pct": e,
                "balance_kmh": row.speed_kmh,
                "status": row.status,
                "dF_LR_N": row.get("dF_LR_N", math.nan),
                "dF_over_weight": row.get("dF_over_weight", math.nan),
                "static_pd_A4": row.get("static_pd_A4", math.nan),
                "speeds_below": len(below),
                "inner_heavier_below": bool((below > 0).all()),
                "speeds_above": len(above),
                "outer_heavier_above": bool((above < 0).all()),
            }
        )
    return pd.DataFrame(out, columns=STATIC_BALANCE_COLUMNS)


def relative_damage(results: pd.DataFrame) -> pd.DataFrame:
    """Per model, curve, superelevation, speed and IRI: each wheel path's p95 fourth-power
    aggregate on the curve over the straight road's at the same crossfall, speed and road
    (paired by seed; mean and sd over the seeds). L is the inner path, R the outer."""
    rows = with_geometry(results)
    columns = ["model", "superelevation_pct", "speed_kmh", "iri", "seed"]
    straight = rows[np.isinf(rows.radius_m)][[*columns, "A4_L_p95_N4", "A4_R_p95_N4"]]
    curves = rows[np.isfinite(rows.radius_m)][[*columns, "radius_m", "A4_L_p95_N4", "A4_R_p95_N4"]]
    paired = curves.merge(straight, on=columns, suffixes=("", "_straight"))
    if paired.empty:
        return pd.DataFrame(columns=[*CELL, "ratio_L", "ratio_L_sd", "ratio_R", "ratio_R_sd"])
    paired["ratio_L"] = paired.A4_L_p95_N4 / paired.A4_L_p95_N4_straight
    paired["ratio_R"] = paired.A4_R_p95_N4 / paired.A4_R_p95_N4_straight
    table = paired.groupby(CELL).agg(
        ratio_L=("ratio_L", "mean"),
        ratio_L_sd=("ratio_L", "std"),
        ratio_R=("ratio_R", "mean"),
        ratio_R_sd=("ratio_R", "std"),
        seeds=("seed", "nunique"),
    )
    return table.reset_index()
