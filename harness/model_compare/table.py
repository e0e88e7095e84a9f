"""comparison.csv: each model's criteria per cell, their seed spread and their difference from
the baseline model, and whether that difference stands out from the seed-to-seed spread.

A cell is one operating point (speed, IRI, crossfall). Its value is the mean over the road seeds;
its seed spread the standard deviation over them. Models run on the same roads, so the
difference is the mean of the per-seed differences from the baseline: in points for the
left/right differences (pd_*, already in %), in % of the baseline's value otherwise. It is
significant only where it exceeds the larger of the two models' seed spreads in that cell,
in the same unit: a model gap smaller than the change from one road to the next is not one to
act on. With one seed there is no spread to test against: `significant` is then NA (empty in
the CSV), never False as if tested.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..runs.run import RESULT_COLUMNS

CELL = ["speed_kmh", "iri", "crossfall_pct"]
CRITERIA = [c for c in RESULT_COLUMNS if c.split("_")[0] in ("mean", "dlc", "A1", "A4", "pd")]
#: The damage per pass in absolute units: what tells vehicles of different weight apart.
CRITERIA += ["A4_L_p95_N4", "A4_R_p95_N4"]
#: Said on stderr and in the report when the grid has one seed.
ONE_SEED = (
    "with one road seed the seed-to-seed spread is unknown, so no difference is tested against"
    " it; give --seeds at least 2 seeds (better 3 or more)"
)


def in_points(criterion: str) -> bool:
    """Left/right percentage differences are compared in points, the rest in %."""
    return criterion.startswith("pd_")


def compared_criteria(results: pd.DataFrame) -> list[str]:
    """The criteria every model has: per wheel path always; per wheel only where all the
    models have one axle layout (count and groups: a 4x2 truck and a semitrailer share only the
    paths, and axle 4 of a 5-axle and of a 6-axle semitrailer are different axles)."""
    described = [c for c in ("axles", "axle_groups") if c in results.columns]  # runs say so
    layouts = results.groupby("model")[described].first() if described else None
    same_layout = layouts is None or len(layouts.drop_duplicates()) == 1
    per_wheel = [c for c in results.columns if c.startswith(("mean_", "dlc_"))]
    shared = [c for c in per_wheel if same_layout and results[c].notna().all()]
    ordered = [c for c in CRITERIA if c in shared or not c.startswith(("mean_", "dlc_"))]
    return ordered + [c for c in shared if c not in ordered]


def comparison_table(results: pd.DataFrame, baseline: str) -> pd.DataFrame:
    """One row per (model, cell, criterion); results carry a `model` column and the seeds."""
    long = results.melt(
        id_vars=["model", *CELL, "seed"],
        value_vars=compared_criteria(results),
        var_name="criterion",
    )
    base = long[long.model == baseline].drop(columns="model").rename(columns={"value": "base"})
    paired = long.merge(base, on=[*CELL, "seed", "criterion"], how="inner")
    paired["delta"] = paired.value - paired.base
    table = (
        paired.groupby(["model", *CELL, "criterion"], sort=False)
        .agg(
            value=("value", "mean"),
            seed_spread=("value", "std"),
            baseline=("base", "mean"),
            baseline_spread=("base", "std"),
            mean_delta=("delta", "mean"),
            seeds=("seed", "nunique"),
        )
        .reset_index()
    )
    points = table.criterion.map(in_points)
    scale = np.where(points, 1.0, 100.0 / table.baseline.abs())
    spread = np.maximum(table.seed_spread, table.baseline_spread)  # NaN with one seed
    table["difference"] = table.mean_delta * scale
    table["unit"] = np.where(points, "points", "%")
    table["spread_in_unit"] = spread * scale
    significant = (table.model != baseline) & (table.difference.abs() > table.spread_in_unit)
    table["significant"] = significant.astype("boolean").where(table.seeds >= 2)
    order = {name: k for k, name in enumerate(dict.fromkeys(results.model))}
    table = table.sort_values(
        ["model", "criterion", *CELL], key=lambda c: c.map(order) if c.name == "model" else c
    )
    columns = ["model", *CELL, "criterion", "value", "seed_spread", "baseline"]
    columns += ["difference", "unit", "spread_in_unit", "significant", "seeds"]
    return table[columns].reset_index(drop=True)


def spread_known(table: pd.DataFrame) -> bool:
    """Whether every cell has the two seeds or more that a seed spread needs."""
    return bool((table.seeds >= 2).all())
