"""The curve study's figures: the left/right difference over speed per radius, the balance speed
found against sqrt(g R e), and each wheel path's damage relative to the straight road."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically  # noqa: E402
from .analysis import DRIVEN  # noqa: E402


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=110)
    plt.close(fig)
    return f"figures/{path.name}"


def radius_title(radius_m: float) -> str:
    return "straight" if math.isinf(radius_m) else f"R = {radius_m:g} m"


def file_stem(model: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in model)


def _colours(levels) -> dict[float, tuple]:
    cmap = plt.get_cmap("viridis")
    levels = sorted(levels)
    return {e: cmap(k / max(1, len(levels) - 1)) for k, e in enumerate(levels)}


def difference_figure(cells: pd.DataFrame, model: str, iri: float, out: Path) -> str:
    """pd_A4_p95 over speed, one panel per radius (straight first), a line per superelevation
    (seed mean, spread as error bars); dashed: the static L/R difference of A4 from the FMU's
    static loads; a cross on the axis where a speed is beyond rollover."""
    rows = cells[(cells.model == model) & (cells.iri == iri)]
    radii = sorted(rows.radius_m.unique(), key=lambda r: -r)
    colours = _colours(rows.superelevation_pct.unique())
    fig, axes = _panels(len(radii))
    for ax, radius in zip(axes[0], radii):
        for e, line in rows[rows.radius_m == radius].groupby("superelevation_pct"):
            line = line.sort_values("speed_kmh")
            driven = line[line.status == DRIVEN]
            ax.errorbar(
                driven.speed_kmh,
                driven.pd_A4_p95,
                yerr=driven.pd_A4_p95_sd.fillna(0.0),
                color=colours[e],
                marker="o",
                markersize=3,
                capsize=2,
                label=f"e = {e:g} %",
            )
            ax.plot(line.speed_kmh, line.static_pd_A4, color=colours[e], ls="--", lw=0.8)
            beyond = line[line.status != DRIVEN]  # at the foot of the panel: no value
            ax.scatter(
                beyond.speed_kmh,
                np.full(len(beyond), 0.03),
                color=colours[e],
                marker="x",
                transform=ax.get_xaxis_transform(),
            )
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_title(radius_title(radius))
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("L/R difference of p95 A4 [%] (+: inner/left)")
    axes[0][-1].legend(fontsize=7, title="solid: driven, --: static", title_fontsize=7)
    fig.suptitle(f"{model}, IRI {iri:g} m/km (x at the foot: beyond rollover)", fontsize=10)
    return _save(fig, out / "figures" / f"difference_{file_stem(model)}.png")


def balance_figure(balance: pd.DataFrame, out: Path) -> str:
    """The speed at which pd_A4_p95 vanishes against sqrt(g R e): the runs' (per model and IRI,
    seed spread as error bars), the static loads' (open markers), the line of equality."""
    fig, ax = plt.subplots(figsize=(5.6, 5.0))
    markers = dict(zip(sorted(balance.iri.unique()), "osD^v<>"))
    colours = dict(zip(balance.model.unique(), plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    for (model, iri), rows in balance.groupby(["model", "iri"], sort=False):
        found = rows[np.isfinite(rows.found_kmh)]
        ax.errorbar(
            found.balance_kmh,
            found.found_kmh,
            yerr=found.found_sd_kmh.fillna(0.0),
            color=colours[model],
            marker=markers[iri],
            ls="none",
            capsize=2,
            label=f"{model}, IRI {iri:g}",
        )
    for model, rows in balance.groupby("model", sort=False):
        ax.scatter(
            rows.balance_kmh,
            rows.static_root_kmh,
            facecolors="none",
            edgecolors=colours[model],
            s=70,
            label=f"{model}, static loads",
        )
    finite = balance[["balance_kmh", "found_kmh", "static_root_kmh"]].to_numpy(float)
    finite = finite[np.isfinite(finite)]
    top = float(finite.max()) * 1.05 if finite.size else 130.0
    ax.plot([0, top], [0, top], color="k", lw=0.8, label="sqrt(g R e)")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_xlabel("sqrt(g R e) [km/h]")
    ax.set_ylabel("speed at which the L/R difference vanishes [km/h]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, out / "figures" / "balance_speed.png")


def relative_damage_figure(relative: pd.DataFrame, model: str, iri: float, out: Path) -> str:
    """Each path's p95 A4 on the curve over the straight road's at the same crossfall, over
    speed: one panel per radius, a colour per superelevation; solid the outer (right) path,
    dashed the inner (left)."""
    rows = relative[(relative.model == model) & (relative.iri == iri)]
    radii = sorted(rows.radius_m.unique(), key=lambda r: -r)
    colours = _colours(rows.superelevation_pct.unique())
    fig, axes = _panels(len(radii))
    for ax, radius in zip(axes[0], radii):
        for e, line in rows[rows.radius_m == radius].groupby("superelevation_pct"):
            line = line.sort_values("speed_kmh")
            ax.plot(line.speed_kmh, line.ratio_R, color=colours[e], marker="o", ms=3)
            ax.plot(line.speed_kmh, line.ratio_L, color=colours[e], ls="--", marker=".")
            ax.plot([], [], color=colours[e], label=f"e = {e:g} %")
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_yscale("log")
        ax.set_title(radius_title(radius))
        ax.set_xlabel("speed [km/h]")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("p95 A4, curve / straight")
    axes[0][-1].legend(fontsize=7, title="solid: outer (R), --: inner (L)", title_fontsize=7)
    fig.suptitle(f"{model}, IRI {iri:g} m/km", fontsize=10)
    return _save(fig, out / "figures" / f"relative_damage_{file_stem(model)}.png")


def _panels(count: int):
    """One panel per radius, side by side, sharing their axes."""
    return plt.subplots(
        1,
        max(1, count),
        figsize=(max(7.0, 3.1 * count), 3.8),
        sharex=True,
        sharey=True,
        squeeze=False,
    )
