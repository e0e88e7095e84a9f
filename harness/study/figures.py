"""Figures of the study in the manner of the source's Figures 3.1-3.44, and of the comparison."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically  # noqa: E402
from ..runs.criteria import percentage_difference  # noqa: E402
from .design import PARAMETER_STUDIES  # noqa: E402


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=110)
    plt.close(fig)
    return path


def _base(results: pd.DataFrame) -> pd.DataFrame:
    return (
        results[results.study == "base"]
        .groupby(["speed_kmh", "iri", "crossfall_pct"], as_index=False)
        .mean(numeric_only=True)
    )


def write_figures(results: pd.DataFrame, comparison: pd.DataFrame | None, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    base = _base(results)
    written = []
    at80 = base[base.speed_kmh == 80]
    ref_iri = 2 if (at80.iri == 2).any() else at80.iri.min()
    one = at80[at80.iri == ref_iri].sort_values("crossfall_pct")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for tyre in ("fl", "fr", "rl", "rr"):
        axes[0].plot(one.crossfall_pct, one[f"mean_{tyre}"] / 1e3, "o-", label=tyre.upper())
    axes[0].set(
        xlabel="crossfall [%]",
        ylabel="mean tyre force [kN]",
        title=f"Mean tyre forces, 80 km/h, IRI {ref_iri:g} (cf. Fig. 3.1)",
    )
    axes[1].plot(
        one.crossfall_pct, percentage_difference(one.mean_fl, one.mean_fr), "o-", label="front"
    )
    axes[1].plot(
        one.crossfall_pct, percentage_difference(one.mean_rl, one.mean_rr), "s-", label="rear"
    )
    axes[1].set(
        xlabel="crossfall [%]",
        ylabel="left/right difference [%]",
        title="Left/right difference of mean forces (cf. Fig. 3.2)",
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    written.append(_save(fig, out / "fig_mean_forces.png"))

    flat = base[base.crossfall_pct == 0]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for speed, group in flat.groupby("speed_kmh"):
        axes[0].plot(group.iri, group.dlc_fl, "o-", label=f"{speed:g} km/h")
        axes[1].plot(group.iri, group.dlc_rl, "o-", label=f"{speed:g} km/h")
    axes[0].set(
        title="DLC front left, 0 % crossfall (cf. Fig. 3.4)", xlabel="IRI [m/km]", ylabel="DLC"
    )
    axes[1].set(
        title="DLC rear left, 0 % crossfall (cf. Fig. 3.5)", xlabel="IRI [m/km]", ylabel="DLC"
    )
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    written.append(_save(fig, out / "fig_dlc.png"))

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for iri, group in at80.groupby("iri"):
        group = group.sort_values("crossfall_pct")
        axes[0].plot(group.crossfall_pct, group.A4_L_p95, "o-", label=f"IRI {iri:g}")
        axes[1].plot(group.crossfall_pct, group.A4_R_p95, "o-", label=f"IRI {iri:g}")
    for speed, group in base[base.iri == ref_iri].groupby("speed_kmh"):
        group = group.sort_values("crossfall_pct")
        axes[2].plot(group.crossfall_pct, group.pd_A4_p95, "o-", label=f"{speed:g} km/h")
    axes[0].set(title="Left p95 fourth-power aggregate / static, 80 km/h", ylabel="normalised")
    axes[1].set(title="Right p95 fourth-power aggregate / static, 80 km/h", ylabel="normalised")
    axes[2].set(title=f"Left/right difference of p95 A4, IRI {ref_iri:g}", ylabel="[%]")
    for ax in axes:
        ax.set_xlabel("crossfall [%]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    written.append(_save(fig, out / "fig_fourth_power_p95.png"))

    studies = [s for s in PARAMETER_STUDIES if (results.study == s).any()]
    if studies:
        fig, axes = plt.subplots(2, 5, figsize=(22, 8), sharey=True)
        for ax, study in zip(axes.flat, studies):
            rows = pd.concat([at80.assign(variant="base model"), results[results.study == study]])
            rows = rows[rows.iri == ref_iri].sort_values("crossfall_pct")
            for variant, group in rows.groupby("variant", sort=False):
                line = ax.plot(group.crossfall_pct, group.A4_L_p95, "o-", label=f"{variant} L")
                ax.plot(
                    group.crossfall_pct,
                    group.A4_R_p95,
                    "s--",
                    color=line[0].get_color(),
                    label=f"{variant} R",
                )
            ax.set(title=study.replace("_", " "), xlabel="crossfall [%]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
        axes[0, 0].set_ylabel(f"p95 A4 / base static, IRI {ref_iri:g}")
        axes[1, 0].set_ylabel(f"p95 A4 / base static, IRI {ref_iri:g}")
        written.append(_save(fig, out / "fig_parameter_studies.png"))

    if comparison is not None and not comparison.empty:
        fig, axes = plt.subplots(1, 2, figsize=(13, 5))
        colours = comparison.within.map({True: "tab:green", False: "tab:red"})
        relative = comparison.kind == "rel"
        ax = axes[0]
        ax.scatter(
            comparison.table.str[2:].astype(int)[relative]
            + 0.8 * (comparison.iri[relative] / 10.0 - 0.5),
            100 * comparison.difference[relative],
            s=5,
            c=colours[relative],
        )
        ax.set(
            xlabel="Appendix E table (spread within a table: IRI 0.5 to 10)",
            ylabel="ours / published - 1 [%]",
            title="forces, DLC, normalised aggregates (red: outside tolerance)",
        )
        ax = axes[1]
        ax.scatter(
            comparison.value_published[~relative],
            comparison.value_ours[~relative],
            s=5,
            c=colours[~relative],
        )
        lo, hi = comparison.value_published[~relative].agg(["min", "max"])
        ax.plot([lo, hi], [lo, hi], "k-", lw=0.6)
        ax.set(
            xlabel="published [%]",
            ylabel="ours [%]",
            title="left/right differences (red: outside tolerance)",
        )
        for ax in axes:
            ax.grid(alpha=0.3)
        written.append(_save(fig, out / "fig_comparison.png"))
    return written
