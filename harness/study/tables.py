"""Appendix E tables from the results, in the source's layout (rows speed x crossfall,
columns group x IRI), plus the long form used to compare with the published values."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..atomic_file import write_atomically
from ..markdown import markdown_table
from ..runs.criteria import percentage_difference
from .design import PARAMETER_STUDIES

Column = Callable[[pd.DataFrame], pd.Series]


def col(name: str) -> Column:
    return lambda df: df[name]


def pd_of(left: str, right: str) -> Column:
    return lambda df: percentage_difference(df[left], df[right])


@dataclass(frozen=True)
class TableSpec:
    """One Appendix E table: its groups (name as in reference_data/appendix_e.csv)."""

    table: str
    title: str
    groups: tuple[tuple[str, Column], ...]
    family: str  # tolerance family: mean_force, dlc, normalised, pd, ratio


BASE_TABLES = (
    TableSpec(
        "E.1",
        "Average vertical tyre force of the front tyres [N]",
        (("front_left", col("mean_fl")), ("front_right", col("mean_fr"))),
        "mean_force",
    ),
    TableSpec(
        "E.2",
        "Average vertical tyre force of the rear tyres [N]",
        (("rear_left", col("mean_rl")), ("rear_right", col("mean_rr"))),
        "mean_force",
    ),
    TableSpec(
        "E.3",
        "Left/right percentage difference of the average tyre forces [%]",
        (("front", pd_of("mean_fl", "mean_fr")), ("rear", pd_of("mean_rl", "mean_rr"))),
        "pd",
    ),
    TableSpec(
        "E.4",
        "DLC of the front tyres",
        (("front_left", col("dlc_fl")), ("front_right", col("dlc_fr"))),
        "dlc",
    ),
    TableSpec(
        "E.5",
        "DLC of the rear tyres",
        (("rear_left", col("dlc_rl")), ("rear_right", col("dlc_rr"))),
        "dlc",
    ),
    TableSpec(
        "E.6",
        "Left/right percentage difference of the DLC [%]",
        (("front", pd_of("dlc_fl", "dlc_fr")), ("rear", pd_of("dlc_rl", "dlc_rr"))),
        "pd",
    ),
    TableSpec(
        "E.7",
        "Normalised average first power aggregate force",
        (("left", col("A1_L_mean")), ("right", col("A1_R_mean"))),
        "normalised",
    ),
    TableSpec(
        "E.8",
        "Left/right percentage difference, average first power aggregate [%]",
        (("all", col("pd_A1_mean")),),
        "pd",
    ),
    TableSpec(
        "E.9",
        "Normalised 95th percentile first power aggregate force",
        (("left", col("A1_L_p95")), ("right", col("A1_R_p95"))),
        "normalised",
    ),
    TableSpec(
        "E.10",
        "Left/right percentage difference, 95th percentile first power [%]",
        (("all", col("pd_A1_p95")),),
        "pd",
    ),
    TableSpec(
        "E.11",
        "Normalised 99th percentile first power aggregate force",
        (("left", col("A1_L_p99")), ("right", col("A1_R_p99"))),
        "normalised",
    ),
    TableSpec(
        "E.12",
        "Left/right percentage difference, 99th percentile first power [%]",
        (("all", col("pd_A1_p99")),),
        "pd",
    ),
    TableSpec(
        "E.13",
        "Normalised average fourth power aggregate force",
        (("left", col("A4_L_mean")), ("right", col("A4_R_mean"))),
        "normalised",
    ),
    TableSpec(
        "E.14",
        "Left/right percentage difference, average fourth power aggregate [%]",
        (("all", col("pd_A4_mean")),),
        "pd",
    ),
    TableSpec(
        "E.15",
        "Normalised 95th percentile fourth power aggregate force",
        (("left", col("A4_L_p95")), ("right", col("A4_R_p95"))),
        "normalised",
    ),
    TableSpec(
        "E.16",
        "Left/right percentage difference, 95th percentile fourth power [%]",
        (("all", col("pd_A4_p95")),),
        "pd",
    ),
    TableSpec(
        "E.17",
        "Normalised 99th percentile fourth power aggregate force",
        (("left", col("A4_L_p99")), ("right", col("A4_R_p99"))),
        "normalised",
    ),
    TableSpec(
        "E.18",
        "Left/right percentage difference, 99th percentile fourth power [%]",
        (("all", col("pd_A4_p99")),),
        "pd",
    ),
    TableSpec(
        "E.19",
        "Ratio of the average fourth to first power percentage differences",
        (("all", lambda df: df["pd_A4_mean"] / df["pd_A1_mean"]),),
        "ratio",
    ),
)

STUDY_METRICS = (
    ("left", "Left normalised 95th percentile fourth power aggregate force", col("A4_L_p95")),
    ("right", "Right normalised 95th percentile fourth power aggregate force", col("A4_R_p95")),
    ("pd", "Left/right percentage difference, 95th percentile fourth power [%]", col("pd_A4_p95")),
)


def long_form(results: pd.DataFrame) -> pd.DataFrame:
    """Our Appendix E.1-E.19 values: table, group, speed_kmh, crossfall_pct, iri, value."""
    base = results[results.study == "base"]
    base = base.groupby(["speed_kmh", "crossfall_pct", "iri"], as_index=False).mean(
        numeric_only=True
    )
    frames = []
    for spec in BASE_TABLES:
        for group, column in spec.groups:
            frame = base[["speed_kmh", "crossfall_pct", "iri"]].copy()
            frame["value"] = column(base).to_numpy()
            frame["table"], frame["group"], frame["family"] = spec.table, group, spec.family
            frames.append(frame)
    if not frames:
        return pd.DataFrame(
            columns=["table", "group", "speed_kmh", "crossfall_pct", "iri", "value"]
        )
    return pd.concat(frames, ignore_index=True)


def source_layout(long: pd.DataFrame, rows: list[str]) -> pd.DataFrame:
    """Pivot to the source's layout: rows, then columns group x IRI."""
    wide = long.pivot_table(index=rows, columns=["group", "iri"], values="value", sort=False)
    wide.columns = [f"{g} IRI {i:g}" for g, i in wide.columns]
    return wide.reset_index()


def write_base_tables(results: pd.DataFrame, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    long = long_form(results)
    written = []
    for spec in BASE_TABLES:
        part = long[long.table == spec.table]
        if part.empty:
            continue
        written += _write(
            source_layout(part, ["speed_kmh", "crossfall_pct"]), out, spec.table, spec.title
        )
    return written


def write_study_tables(results: pd.DataFrame, out: Path) -> list[Path]:
    """Tables E.20-E.49: three per study (left, right, percentage difference)."""
    out.mkdir(parents=True, exist_ok=True)
    base = results[(results.study == "base") & (results.speed_kmh == 80)]
    written = []
    number = 20
    for study, variants in PARAMETER_STUDIES.items():
        rows = results[results.study == study]
        if rows.empty:
            number += 3
            continue
        combined = pd.concat([base.assign(variant="base model"), rows])
        combined = combined[combined.iri.isin(rows.iri.unique())]
        for group, title, column in STUDY_METRICS:
            frame = combined[["variant", "crossfall_pct", "iri"]].copy()
            frame["value"] = column(combined).to_numpy()
            frame["group"] = group
            order = ["base model"] + [label for label, _ in variants]
            frame["variant"] = pd.Categorical(frame["variant"], order, ordered=True)
            frame = frame.sort_values(["variant", "crossfall_pct", "iri"])
            wide = frame.pivot_table(
                index=["variant", "crossfall_pct"], columns="iri", values="value", observed=True
            )
            wide.columns = [f"IRI {i:g}" for i in wide.columns]
            written += _write(
                wide.reset_index(), out, f"E.{number}", f"{title}: {study.replace('_', ' ')}"
            )
            number += 1
    return written


def _write(table: pd.DataFrame, out: Path, name: str, title: str) -> list[Path]:
    stem = out / name.replace(".", "_")
    write_atomically(stem.with_suffix(".csv"), table.to_csv(index=False, float_format="%.6g"))
    write_atomically(
        stem.with_suffix(".md"), f"# Table {name}: {title}\n\n" + markdown_table(table, "{:.4g}")
    )
    return [stem.with_suffix(".csv"), stem.with_suffix(".md")]
