"""Our Appendix E values beside the published ones (Tables E.1-E.19), with tolerances.

Tolerances for IRI up to 4 are fixed (issue 4): mean forces 0.3 %, DLC 8 %, normalised
percentiles 4 %, percentage differences 3 points; the E.19 ratio 10 %. Above IRI 4 the published
values and ours come from different road realisations, whose statistical spread grows with the
roughness. Half a unit of the published last digit is added throughout (the source rounds).
`seed_spread()` measures that spread over seeds; the tolerance there is
max(fixed, 2.8 sigma): the difference of two independent realisations has a standard deviation
of sqrt(2) sigma, and 2.8 sigma ~ 1.96 sqrt(2) sigma covers 95 % of it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..runs.criteria import percentage_difference
from ..runs.run import RunSpec

ROOT = Path(__file__).resolve().parents[2]
PUBLISHED = ROOT / "reference_data" / "appendix_e.csv"
SEED_SPREAD = ROOT / "reference_data" / "seed_spread.csv"
FIXED = {
    "mean_force": ("rel", 0.003),
    "dlc": ("rel", 0.08),
    "normalised": ("rel", 0.04),
    "pd": ("abs", 3.0),
    "ratio": ("rel", 0.10),
}
COVERAGE = 2.8
FIXED_UP_TO_IRI = 4.0
#: Decimals printed in the source's tables: a published value is only known to half a unit of
#: its last digit (a DLC of "0.010" is anything from 0.0095 to 0.0105), which is added to the
#: tolerance.
PUBLISHED_DECIMALS = {"mean_force": 0, "dlc": 3, "normalised": 3, "pd": 2, "ratio": 2}


def tolerances(spread: pd.DataFrame | None = None) -> pd.DataFrame:
    """family, iri, kind, tolerance for every IRI of the study."""
    if spread is None:
        if not SEED_SPREAD.is_file():
            raise FileNotFoundError(
                f"{SEED_SPREAD} is missing: run 'python -m harness seed-spread' to measure it"
            )
        spread = pd.read_csv(SEED_SPREAD)
    rows = []
    for family, (kind, fixed) in FIXED.items():
        for iri in (0.5, 1, 2, 3, 4, 5, 6, 8, 10):
            tolerance = fixed
            if iri > FIXED_UP_TO_IRI:
                measured = spread[spread.family == family]
                sigma = float(np.interp(iri, measured.iri, measured.sigma))
                tolerance = max(fixed, COVERAGE * sigma)
            rows.append({"family": family, "iri": iri, "kind": kind, "tolerance": tolerance})
    return pd.DataFrame(rows)


def compare(ours_long: pd.DataFrame, spread: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every published E.1-E.19 value that our results cover, beside ours."""
    published = pd.read_csv(PUBLISHED)
    keys = ["speed_kmh", "crossfall_pct", "iri"]
    published[keys] = published[keys].astype(float)
    ours_long = ours_long.astype({k: float for k in keys})
    merged = published.merge(
        ours_long,
        on=["table", "group", "speed_kmh", "crossfall_pct", "iri"],
        suffixes=("_published", "_ours"),
    )
    # E.19 at zero crossfall divides two percentage differences that are only noise.
    merged = merged[~((merged.table == "E.19") & (merged.crossfall_pct == 0))]
    merged = merged.merge(tolerances(spread), on=["family", "iri"])
    difference = merged.value_ours - merged.value_published
    scale = merged.value_published.abs()
    rounding = 0.5 * 10.0 ** -merged.family.map(PUBLISHED_DECIMALS)
    merged["difference"] = np.where(merged.kind == "rel", difference / scale, difference)
    allowed = np.where(merged.kind == "rel", merged.tolerance * scale, merged.tolerance) + rounding
    merged["within"] = difference.abs() <= allowed + 1e-12
    columns = [
        "table",
        "group",
        "speed_kmh",
        "crossfall_pct",
        "iri",
        "value_published",
        "value_ours",
        "kind",
        "tolerance",
        "difference",
        "within",
    ]
    order = merged.table.str[2:].astype(int)
    return (
        merged.assign(_order=order)
        .sort_values(["_order", "group", "speed_kmh", "crossfall_pct", "iri"])[columns]
        .reset_index(drop=True)
    )


# ----- measuring the spread over seeds ------------------------------------------------------
SPREAD_SPEEDS = (40, 60, 80, 100, 120)
SPREAD_IRIS = (2, 4, 6, 8, 10)
SPREAD_CROSSFALLS = (0, 5)
SPREAD_SEEDS = tuple(range(5))


def spread_specs() -> list[RunSpec]:
    return [
        RunSpec(
            speed_kmh=v,
            iri=i,
            crossfall_pct=c,
            seed=s,
            study="seed_spread",
            normalisation="dissertation",
        )
        for v in SPREAD_SPEEDS
        for i in SPREAD_IRIS
        for c in SPREAD_CROSSFALLS
        for s in SPREAD_SEEDS
    ]


def seed_spread(results: pd.DataFrame) -> pd.DataFrame:
    """Largest seed-to-seed standard deviation per tolerance family and IRI.

    Relative families use std/|mean| of each metric; percentage differences use points.
    """
    table = results.copy()
    table["pd_mean_f"] = percentage_difference(table.mean_fl, table.mean_fr)
    table["pd_mean_r"] = percentage_difference(table.mean_rl, table.mean_rr)
    table["pd_dlc_f"] = percentage_difference(table.dlc_fl, table.dlc_fr)
    table["pd_dlc_r"] = percentage_difference(table.dlc_rl, table.dlc_rr)
    table["ratio"] = table.pd_A4_mean / table.pd_A1_mean
    families = {
        "mean_force": [c for c in table if c.startswith("mean_")],
        "dlc": [c for c in table if c.startswith("dlc_")],
        "normalised": [
            f"A{p}_{s}_{k}" for p in (1, 4) for s in "LR" for k in ("mean", "p95", "p99")
        ],
        # the dissertation's left/right differences (not pd_F*, the other exponents' damage,
        # which it does not publish and which spread more)
        "pd": [c for c in table if c.startswith("pd_") and not c.startswith("pd_F")],
        "ratio": ["ratio"],
    }
    rows = []
    groups = table.groupby(["speed_kmh", "iri", "crossfall_pct"])
    for family, columns in families.items():
        for iri in sorted(table.iri.unique()):
            sigmas = []
            for (_, group_iri, crossfall), group in groups:
                if group_iri != iri or (family == "ratio" and crossfall == 0):
                    continue
                values = group[columns]
                std = values.std(ddof=1)
                if FIXED[family][0] == "rel":
                    std = std / values.mean().abs()
                sigmas.append(float(std.max()))
            rows.append(
                {"family": family, "iri": iri, "sigma": max(sigmas), "seeds": len(SPREAD_SEEDS)}
            )
    return pd.DataFrame(rows)
