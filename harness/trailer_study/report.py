"""The trailer study's report: the answer in a paragraph, its tables, and figures of the
left/right split per axle group over crossfall and over the payload's CoG height."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically, write_atomically  # noqa: E402
from ..markdown import markdown_table, markdown_to_html  # noqa: E402
from ..model_compare.report import nearest_level  # noqa: E402
from .analysis import (  # noqa: E402
    FLAT,
    HEADLINE_IRI,
    STEEP,
    against_baseline,
    crossfall_damage_shares,
    payload_effect,
    split_by_group,
)


def _at(table: pd.DataFrame, **where) -> pd.DataFrame:
    mask = np.ones(len(table), dtype=bool)
    for column, value in where.items():
        mask &= (table[column] == value).to_numpy()
    return table[mask]


def steepest(crossfalls) -> float:
    """The crossfall the answer and the shares speak of: 5 % where the grid has it."""
    levels = set(crossfalls)
    return STEEP if STEEP in levels else max(levels)


def answer(results: pd.DataFrame, vehicle: str, baseline: str) -> str:
    """The report's first paragraph, from the numbers of this run."""
    split = pd.concat([split_by_group(results, m) for m in (vehicle, baseline)])
    iri = nearest_level(split.iri, HEADLINE_IRI)
    steep = steepest(split.crossfall_pct)
    cell = _at(split, iri=iri, crossfall_pct=steep)
    ours = _at(cell, model=vehicle)
    base = _at(cell, model=baseline)
    groups = ", ".join(
        f"{r.pd_A4_p95:.1f} % on axle{'s' if '-' in r.group else ''} {r.group}"
        for r in ours[ours.group != "all"].itertuples()
    )
    whole = ours[ours.group == "all"].iloc[0].pd_A4_p95
    truck = base[base.group == "all"].iloc[0].pd_A4_p95
    truck_axles = ", ".join(
        f"{r.pd_A4_p95:.1f} % on axle {r.group}" for r in base[base.group != "all"].itertuples()
    )
    shares = _at(crossfall_damage_shares(results, vehicle, steep), iri=iri)
    carrier = shares.loc[shares.share_of_added_pct.idxmax()]
    sentences = [
        f"**Future Work 3** asks how a trailer changes the damage on a road with crossfall. At"
        f" 80 km/h on IRI {iri:g} m/km and {steep:g} % crossfall, {vehicle} loads the low (left)"
        f" wheel path more than the high one by {whole:.1f} % on the p95 fourth-power aggregate"
        f" force of the whole vehicle (`pd_A4_p95`), against {truck:.1f} % for {baseline}. Per"
        f" axle group: {groups}; {baseline}: {truck_axles}.",
        f"Axle{'s' if '-' in carrier.group else ''} {carrier.group} carr"
        f"{'y' if '-' in carrier.group else 'ies'} {carrier.share_of_added_pct:.0f} % of what the"
        f" crossfall adds to the low path's mean fourth-power aggregate (from {FLAT:g} to"
        f" {steep:g} %), against {carrier.share_of_flat_damage_pct:.0f} % of its damage on the"
        " flat road.",
    ]
    payload = payload_effect(results, vehicle)
    if not payload.empty:
        at = _at(payload, crossfall_pct=steep, group="all").sort_values("payload_h_m")
        if len(at) > 1:
            low, high = at.iloc[0], at.iloc[-1]
            sentences.append(
                f"Raising the payload's CoG from {low.payload_h_m:g} to {high.payload_h_m:g} m"
                f" (IRI {HEADLINE_IRI:g}, {steep:g} %) moves the whole vehicle's left/right"
                f" difference from {low.pd_A4_p95:.1f} to {high.pd_A4_p95:.1f} %."
            )
    seeds = results.seed.nunique()
    sentences.append(
        f"Values are means over {seeds} road seed{'s' if seeds > 1 else ''}; the tables give the"
        " seed-to-seed standard deviation beside each."
    )
    return " ".join(sentences)


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=110)
    plt.close(fig)
    return path.name


def _split_figure(split: pd.DataFrame, vehicle: str, baseline: str, out: Path) -> str:
    """pd_A4_p95 over crossfall, one panel per IRI: each axle group of the vehicle (solid), the
    4x2 truck's axles and whole (dashed), seed spread as error bars."""
    iris = sorted(split.iri.unique())
    fig, axes = plt.subplots(1, len(iris), figsize=(max(7.0, 3.0 * len(iris)), 3.6), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, iri in zip(axes, iris):
        for (model, group), rows in split[split.iri == iri].groupby(["model", "group"], sort=False):
            rows = rows.sort_values("crossfall_pct")
            style = "-" if model == vehicle else "--"
            label = f"{model} {'whole' if group == 'all' else 'axles ' + group}"
            ax.errorbar(
                rows.crossfall_pct,
                rows.pd_A4_p95,
                yerr=rows.pd_A4_p95_sd.fillna(0.0),
                linestyle=style,
                linewidth=2.2 if group == "all" else 1.2,
                marker="o",
                markersize=3,
                capsize=2,
                label=label,
            )
        ax.set_title(f"IRI {iri:g} m/km")
        ax.set_xlabel("crossfall [%]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("L/R difference of p95 A4 [%]")
    axes[-1].legend(fontsize=7)
    return _save(fig, out / "figures" / "split_per_axle_group.png")


def _shares_figure(shares: pd.DataFrame, out: Path) -> str:
    """Share of the crossfall's added damage per axle group, per IRI, beside the flat share."""
    iris = sorted(shares.iri.unique())
    groups = list(dict.fromkeys(shares.group))
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    width = 0.8 / len(groups)
    for k, group in enumerate(groups):
        rows = shares[shares.group == group].set_index("iri").loc[iris]
        positions = np.arange(len(iris)) + k * width
        ax.bar(
            positions,
            rows.share_of_added_pct,
            width,
            yerr=rows.share_of_added_sd.fillna(0),
            label=f"axles {group}",
        )
        ax.scatter(positions, rows.share_of_flat_damage_pct, color="k", marker="_", s=200, zorder=3)
    ax.set_xticks(np.arange(len(iris)) + 0.4 - width / 2, [f"IRI {i:g}" for i in iris])
    ax.set_ylabel("share of the added low-path A4 [%]")
    ax.set_title("which axle group carries the crossfall's damage (bars; -: share on the flat)")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    return _save(fig, out / "figures" / "crossfall_damage_shares.png")


def _payload_figure(payload: pd.DataFrame, out: Path) -> str:
    crossfalls = sorted(payload.crossfall_pct.unique())
    fig, axes = plt.subplots(1, len(crossfalls), figsize=(max(7.0, 2.6 * len(crossfalls)), 3.4))
    axes = np.atleast_1d(axes)
    for ax, crossfall in zip(axes, crossfalls):
        for group, rows in payload[payload.crossfall_pct == crossfall].groupby("group", sort=False):
            rows = rows.sort_values("payload_h_m")
            ax.errorbar(
                rows.payload_h_m,
                rows.pd_A4_p95,
                yerr=rows.pd_A4_p95_sd.fillna(0.0),
                marker="o",
                markersize=3,
                capsize=2,
                linewidth=2.2 if group == "all" else 1.2,
                label="whole" if group == "all" else f"axles {group}",
            )
        ax.set_title(f"crossfall {crossfall:g} %")
        ax.set_xlabel("payload CoG height [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("L/R difference of p95 A4 [%]")
    axes[-1].legend(fontsize=7)
    return _save(fig, out / "figures" / "payload_height.png")


def report_files(
    results: pd.DataFrame, vehicle: str, baseline: str, out: Path
) -> tuple[dict[str, str], str]:
    """report.md and report.html (texts), with tables/ and figures/ written; and the answer."""
    split = pd.concat([split_by_group(results, m) for m in (vehicle, baseline)])
    paired = against_baseline(results, vehicle, baseline)
    steep = steepest(split.crossfall_pct)
    shares = crossfall_damage_shares(results, vehicle, steep)
    payload = payload_effect(results, vehicle)
    tables = {
        "split_per_axle_group.csv": split,
        "against_baseline.csv": paired,
        "crossfall_damage_shares.csv": shares,
        "payload_height.csv": payload,
    }
    for name, table in tables.items():
        write_atomically(out / "tables" / name, table.to_csv(index=False))
    figures = [_split_figure(split, vehicle, baseline, out), _shares_figure(shares, out)]
    if not payload.empty:
        figures.append(_payload_figure(payload, out))
    text = answer(results, vehicle, baseline)
    groups = results[results.model == vehicle].iloc[0]
    iri = nearest_level(split.iri, HEADLINE_IRI)
    lines = [
        f"# Future Work 3: {vehicle} beside {baseline}",
        "",
        text,
        "",
        f"- {vehicle}: {groups['vehicle']}; axle groups {groups['axle_groups']} (axles at most"
        " 2.44 m apart form a group).",
        f"- {len(results)} runs at 80 km/h; FMU sha256"
        f" {', '.join(sorted({s[:16] for s in results.fmu_sha256}))}; roads: seeds"
        f" {', '.join(str(s) for s in sorted(results.seed.unique()))}, relation"
        f" {results.relation.iloc[0]!r}. Tables in `tables/`, every run in `results.csv`.",
        "",
        f"## Left/right difference of the p95 fourth-power aggregate, IRI {iri:g} m/km",
        "",
        markdown_table(
            _at(split, iri=iri)
            .pivot_table(
                index=["model", "group"], columns="crossfall_pct", values="pd_A4_p95", sort=False
            )
            .reset_index()
            .rename(columns=lambda c: f"{c:g} %" if isinstance(c, float) else c),
            "{:.1f}",
        ),
        f"![split per axle group]({'figures/' + figures[0]})",
        "",
        f"## {vehicle} against {baseline} (whole vehicle, paired by seed, points)",
        "",
        markdown_table(paired, "{:.3g}"),
        f"## Which axle group carries the crossfall's damage ({FLAT:g} to {steep:g} %)",
        "",
        markdown_table(shares.drop(columns="model"), "{:.3g}"),
        f"![crossfall damage shares]({'figures/' + figures[1]})",
        "",
    ]
    if not payload.empty:
        lines += [
            "## Payload CoG height",
            "",
            markdown_table(
                payload.pivot_table(
                    index=["group", "payload_h_m"],
                    columns="crossfall_pct",
                    values="pd_A4_p95",
                    sort=False,
                )
                .reset_index()
                .rename(columns=lambda c: f"{c:g} %" if isinstance(c, float) else c),
                "{:.1f}",
            ),
            f"![payload height]({'figures/' + figures[2]})",
            "",
        ]
    markdown = "\n".join(lines) + "\n"
    title = f"Future Work 3: {vehicle}"
    return {"report.md": markdown, "report.html": markdown_to_html(markdown, title)}, text
