"""The study's answers, from its results: per axle group, the left/right split of the damage and
which group carries what the crossfall adds.

Every value is the mean over the road seeds, with the standard deviation over them beside it
(`_sd`). The vehicles run on the same roads, so the difference from the 4x2 truck is taken per
seed before it is averaged.
"""

from __future__ import annotations

import pandas as pd

CELL = ["iri", "crossfall_pct"]
#: The study's headline cell and its two crossfalls.
HEADLINE_IRI = 2.0
FLAT, STEEP = 0.0, 5.0


def group_labels(row: pd.Series) -> list[str]:
    """'1', '2-3', '4-6' of a results row's axle_groups column ('1|2-3|4-6')."""
    return str(row["axle_groups"]).split("|")


def _split_per_group(rows: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    """pd_A4_p95 (mean, sd over seeds) of each axle group and of the whole vehicle (group
    'all'), per value of the columns `by`: group, *by, pd_A4_p95, pd_A4_p95_sd."""
    groups = group_labels(rows.iloc[0])
    parts = [("all", "pd_A4_p95")] + [(g, f"pd_A4_p95_g{k}") for k, g in enumerate(groups, 1)]
    frames = []
    for label, column in parts:
        stats = rows.groupby(by)[column].agg(["mean", "std"]).reset_index()
        renamed = stats.rename(columns={"mean": "pd_A4_p95", "std": "pd_A4_p95_sd"})
        frames.append(renamed.assign(group=label))
    table = pd.concat(frames, ignore_index=True)
    return table[["group", *by, "pd_A4_p95", "pd_A4_p95_sd"]]


def split_by_group(results: pd.DataFrame, model: str) -> pd.DataFrame:
    """Long table: model, group, iri, crossfall_pct, pd_A4_p95 (mean, sd over seeds) of each
    axle group, and of the whole vehicle as group 'all'."""
    rows = results[(results.model == model) & (results.study == "trailer")]
    return _split_per_group(rows, CELL).assign(model=model)[
        ["model", "group", *CELL, "pd_A4_p95", "pd_A4_p95_sd"]
    ]


def against_baseline(results: pd.DataFrame, model: str, baseline: str) -> pd.DataFrame:
    """Per cell: the vehicle's and the 4x2 truck's pd_A4_p95 (whole vehicle), and their
    difference in points, paired by seed (mean and sd over the seeds)."""
    columns = [*CELL, "seed", "pd_A4_p95"]
    ours = results[(results.model == model) & (results.study == "trailer")][columns]
    base = results[(results.model == baseline) & (results.study == "trailer")][columns]
    paired = ours.merge(base, on=[*CELL, "seed"], suffixes=("", "_baseline"))
    paired["difference_points"] = paired.pd_A4_p95 - paired.pd_A4_p95_baseline
    table = paired.groupby(CELL).agg(
        pd_A4_p95=("pd_A4_p95", "mean"),
        baseline_pd_A4_p95=("pd_A4_p95_baseline", "mean"),
        difference_points=("difference_points", "mean"),
        difference_sd=("difference_points", "std"),
        seeds=("seed", "nunique"),
    )
    return table.reset_index()


def crossfall_damage_shares(
    results: pd.DataFrame, model: str, steep: float = STEEP
) -> pd.DataFrame:
    """Per IRI and axle group: what the crossfall (0 -> steep %) adds to the low (left) path's
    mean fourth-power aggregate [N^4], and each group's share of the vehicle's addition [%];
    beside it each group's share of the left path's damage on the flat road."""
    rows = results[(results.model == model) & (results.study == "trailer")]
    groups = group_labels(rows.iloc[0])
    out = []
    for iri, at_iri in rows.groupby("iri"):
        flat = at_iri[at_iri.crossfall_pct == FLAT].set_index("seed")
        tilted = at_iri[at_iri.crossfall_pct == steep].set_index("seed")
        seeds = flat.index.intersection(tilted.index)
        if seeds.empty:
            continue
        added = {
            g: (tilted.loc[seeds, f"A4_L_mean_g{k}_N4"] - flat.loc[seeds, f"A4_L_mean_g{k}_N4"])
            for k, g in enumerate(groups, 1)
        }
        total_added = sum(added.values())
        total_flat = sum(flat.loc[seeds, f"A4_L_mean_g{k}_N4"] for k in range(1, len(groups) + 1))
        for k, g in enumerate(groups, 1):
            share = 100.0 * added[g] / total_added
            out.append(
                {
                    "model": model,
                    "iri": iri,
                    "group": g,
                    "added_A4_L_mean_N4": float(added[g].mean()),
                    "share_of_added_pct": float(share.mean()),
                    "share_of_added_sd": float(share.std()),
                    "share_of_flat_damage_pct": float(
                        (100.0 * flat.loc[seeds, f"A4_L_mean_g{k}_N4"] / total_flat).mean()
                    ),
                }
            )
    return pd.DataFrame(out)


def payload_effect(results: pd.DataFrame, model: str) -> pd.DataFrame:
    """pd_A4_p95 per axle group (and 'all') over the payload CoG height, per crossfall."""
    rows = results[(results.model == model) & (results.study == "trailer_payload")]
    if rows.empty:
        return pd.DataFrame()
    return _split_per_group(rows, ["payload_h_m", "crossfall_pct"])
