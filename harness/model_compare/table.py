"""comparison.csv: each model's criteria per cell, their seed spread, and their difference from
the baseline model with a paired 95 % confidence interval.

A cell is one operating point of one vehicle variant (CELL: the compare grid's suspension/CoG
variant, speed, IRI, crossfall). Its value is the mean over the road seeds, its seed spread the
standard deviation over them (ddof 1).

Every model runs on the same road seeds as the baseline, so the comparison is paired: on each
seed s, d_s = value_s - baseline_s in points for the left/right differences (pd_*, already in
%), and d_s = 100 (value_s - baseline_s) / |baseline_s| in % otherwise (relative per seed, so
that the interval and the point estimate are one statistic). `difference` is the mean of d_s
and [`ci_low`, `ci_high`] its 95 % paired-t interval, mean +- t(0.975, n - 1) s_d / sqrt(n)
over the n seeds (s_d the standard deviation of d_s, ddof 1). Pairing removes what the roads
share: a rough seed raises both models' values, and only the model-to-model change on each
road counts against the noise. A model a little but consistently above the baseline on every
road therefore differs even when the gap is small beside the spread from one road to the next,
and a large mean gap whose sign changes from road to road need not.

`differs` is True where the interval excludes 0 and False for the baseline's own rows; with
one seed there is no interval: `differs` is then NA (empty in the CSV), never False as if
tested, and `verdict` says "untested (one seed)". Otherwise `verdict` is "differs at 95 %" or
"within X %" ("within X points" for pd_*), X the larger end of the interval in magnitude, to 2
significant figures: the difference is, at 95 % confidence, no larger than X.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy import stats

from ..runs.criteria import EXPONENTS, POWER_LAW_KEYS, SIDES, TYRES, per_wheel
from ..runs.run import RESULT_COLUMNS

CELL = ["variant", "speed_kmh", "iri", "crossfall_pct"]
#: Confidence level of the paired interval.
CONFIDENCE = 0.95
#: The compared criteria, in order (per wheel ones for the two-axle layout; compared_criteria
#: appends another layout's): tyre forces and DLC, the A1/A4 aggregates and their left/right
#: differences as in the results schema, the absolute damage per pass, then per exponent n the
#: power-law damage per pass of each path and its left/right difference, then per wheel.
CRITERIA = [c for c in RESULT_COLUMNS if c.split("_")[0] in ("mean", "dlc", "A1", "A4")]
CRITERIA += [c for c in RESULT_COLUMNS if c.startswith("pd_A")]
#: The damage per pass in absolute units: what tells vehicles of different weight apart.
CRITERIA += ["A4_L_p95_N4", "A4_R_p95_N4"]
for _n in EXPONENTS:
    CRITERIA += [f"F{_n}_{s}_{k}" for s in SIDES for k in POWER_LAW_KEYS]
    CRITERIA += [f"pd_F{_n}_{k}" for k in POWER_LAW_KEYS]
CRITERIA += [f"F{n}_p95_{t}" for n in EXPONENTS for t in TYRES]
del _n
#: Said on stderr and in the report when the grid has one seed.
ONE_SEED = (
    "with one road seed the seed-to-seed spread is unknown, so no difference is tested against"
    " it; give --seeds at least 2 seeds (better 3 or more)"
)
#: The columns of comparison.csv, in order.
COLUMNS = ["model", *CELL, "criterion", "value", "seed_spread", "baseline", "baseline_spread"]
COLUMNS += ["difference", "ci_low", "ci_high", "unit", "differs", "verdict", "seeds"]


def in_points(criterion: str) -> bool:
    """Left/right percentage differences are compared in points, the rest in %."""
    return criterion.startswith("pd_")


def _half_width(spread, n):
    """t(0.975, n - 1) spread / sqrt(n): half the paired interval (NaN for n < 2)."""
    n = np.asarray(n, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(n >= 2, stats.t.ppf(0.5 + CONFIDENCE / 2, np.maximum(n - 1, 1)), np.nan)
        return t * np.asarray(spread, dtype=float) / np.sqrt(n)


def interval_bound(low, high):
    """How far a difference may be at 95 %: the larger end of its interval in magnitude
    (numbers or arrays)."""
    return np.maximum(np.abs(low), np.abs(high))


def two_significant(x: float) -> str:
    """x >= 0 to 2 significant figures, without an exponent: 0.38, 4.3, 12, 120, 0."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    exponent = math.floor(math.log10(abs(x)))
    rounded = round(x, 1 - exponent)
    if rounded and math.floor(math.log10(abs(rounded))) > exponent:  # 9.96 -> 10
        exponent += 1
        rounded = round(x, 1 - exponent)
    digits = max(1 - exponent, 0)
    return f"{rounded:.{digits}f}"


def compared_criteria(results: pd.DataFrame) -> list[str]:
    """The criteria every model has: per wheel path always; per wheel (criteria.per_wheel:
    mean_, dlc_, F{n}_p95_) only where all the models have one axle layout (count and groups:
    a 4x2 truck and a semitrailer share only the paths, and axle 4 of a 5-axle and of a 6-axle
    semitrailer are different axles)."""
    described = [c for c in ("axles", "axle_groups") if c in results.columns]  # runs say so
    layouts = results.groupby("model")[described].first() if described else None
    same_layout = layouts is None or len(layouts.drop_duplicates()) == 1
    wheels = [c for c in results.columns if per_wheel(c)]
    shared = [c for c in wheels if same_layout and results[c].notna().all()]
    ordered = [c for c in CRITERIA if c in shared or (not per_wheel(c) and c in results.columns)]
    return ordered + [c for c in shared if c not in ordered]


def _verdicts(table: pd.DataFrame, baseline: str) -> pd.Series:
    """The verdict of each row (module docstring)."""

    def one(row) -> str:
        if row.model == baseline:
            return "baseline"
        if row.seeds < 2:
            return "untested (one seed)"
        if not (math.isfinite(row.ci_low) and math.isfinite(row.ci_high)):
            return "undefined (a baseline value is 0 or missing)"
        if row.differs:
            return f"differs at {100 * CONFIDENCE:g} %"
        return f"within {two_significant(interval_bound(row.ci_low, row.ci_high))} {row.unit}"

    return pd.Series([one(row) for row in table.itertuples()], index=table.index, dtype=object)


def comparison_table(results: pd.DataFrame, baseline: str) -> pd.DataFrame:
    """One row per (model, cell, criterion), columns COLUMNS; results carry a `model` column,
    the CELL columns and the seeds. Each model's seeds are paired with the baseline's on the
    same seed (module docstring)."""
    long = results.melt(
        id_vars=["model", *CELL, "seed"],
        value_vars=compared_criteria(results),
        var_name="criterion",
    )
    base = long[long.model == baseline].drop(columns="model").rename(columns={"value": "base"})
    paired = long.merge(base, on=[*CELL, "seed", "criterion"], how="inner")
    points = paired.criterion.map(in_points).to_numpy(bool)
    delta = paired.value - paired.base
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(points, delta, 100.0 * delta / paired.base.abs())
    paired["d"] = np.where(np.isfinite(d), d, np.nan)  # a baseline of 0: no relative difference
    table = (
        paired.groupby(["model", *CELL, "criterion"], sort=False)
        .agg(
            value=("value", "mean"),
            seed_spread=("value", "std"),
            baseline=("base", "mean"),
            baseline_spread=("base", "std"),
            difference=("d", "mean"),
            d_spread=("d", "std"),
            pairs=("d", "count"),
            seeds=("seed", "nunique"),
        )
        .reset_index()
    )
    half = _half_width(table.d_spread, table.pairs)
    complete = table.pairs == table.seeds  # every seed paired with a difference
    table["ci_low"] = (table.difference - half).where(complete)
    table["ci_high"] = (table.difference + half).where(complete)
    table["unit"] = np.where(table.criterion.map(in_points), "points", "%")
    own = table.model == baseline
    excludes = (table.ci_low > 0) | (table.ci_high < 0)
    known = table.ci_low.notna() & table.ci_high.notna() & (table.seeds >= 2)
    table["differs"] = excludes.astype("boolean").where(known | own)
    table.loc[own, "differs"] = False
    table["verdict"] = _verdicts(table, baseline)
    order = {name: k for k, name in enumerate(dict.fromkeys(results.model))}
    table = table.sort_values(
        ["model", "criterion", *CELL], key=lambda c: c.map(order) if c.name == "model" else c
    )
    return table[COLUMNS].reset_index(drop=True)


def spread_known(table: pd.DataFrame) -> bool:
    """Whether every cell has the two seeds or more that a seed spread and a paired interval
    need (with one seed, `differs` is NA and nothing is tested)."""
    return bool((table.seeds >= 2).all())
