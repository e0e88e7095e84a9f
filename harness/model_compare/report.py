"""The comparison report: Future Work 5 answered in numbers, the validation of each model, the
key cells, and figures of every criterion over crossfall with seed-spread bands."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..atomic_file import save_figure_atomically  # noqa: E402
from ..markdown import markdown_table, markdown_to_html  # noqa: E402
from .table import ONE_SEED, spread_known  # noqa: E402

#: The two criteria Future Work 5 is about: the low side's damage, and the left/right split.
DAMAGE, SPLIT = "A4_L_p95", "pd_A4_p95"
KEY_CRITERIA = (DAMAGE, SPLIT, "A4_R_p95", "dlc_fl", "mean_fl")
NAMES = {
    DAMAGE: "left-side p95 fourth-power aggregate force",
    SPLIT: "left/right difference of the p95 fourth-power aggregate force",
}


@dataclass(frozen=True)
class ModelValidation:
    """What `harness validate` said of one model."""

    passed: bool
    metrics: int
    over: int
    worst: str  # "case metric: value % (limit L %)"
    report: str  # path of its report, relative to the comparison folder


@dataclass(frozen=True)
class Headline:
    """The cells the first paragraph speaks of."""

    speed_kmh: float
    iri: float
    crossfalls: tuple[float, ...]


def headline(table: pd.DataFrame) -> Headline:
    """80 km/h, IRI 2 and crossfalls 2 and 5 % where the grid has them, else the nearest."""
    speed = nearest_level(table.speed_kmh, 80.0)
    at_speed = table[table.speed_kmh == speed]
    iri = nearest_level(at_speed.iri, 2.0)
    crossfalls = sorted(at_speed[at_speed.iri == iri].crossfall_pct.unique())
    wanted = [c for c in (2.0, 5.0) if c in crossfalls] or crossfalls[-2:]
    return Headline(speed, iri, tuple(wanted))


def nearest_level(values, target: float) -> float:
    """The value among values (a grid's levels) nearest to target."""
    levels = np.array(sorted(set(values)))
    return float(levels[np.argmin(np.abs(levels - target))])


def _cell(table: pd.DataFrame, model: str, criterion: str, speed, iri, crossfall) -> pd.Series:
    row = table[
        (table.model == model)
        & (table.criterion == criterion)
        & (table.speed_kmh == speed)
        & (table.iri == iri)
        & (table.crossfall_pct == crossfall)
    ]
    return row.iloc[0]


def _signed(value: float, unit: str) -> str:
    return f"{value:+.1f} {'points' if unit == 'points' else '%'}"


def _trend(start: pd.Series, end: pd.Series) -> str:
    """Whether the gap's size grows from one cell to another, against the seed spread."""
    margin = max(start.spread_in_unit, end.spread_in_unit)
    change = f"{_signed(start.difference, start.unit)} to {_signed(end.difference, end.unit)}"
    if np.isnan(margin):  # one seed: no spread to tell a change from a new road
        return f"goes from {change} (whether beyond the seed spread is unknown with one seed)"
    if abs(end.difference) > abs(start.difference) + margin:
        verdict = "grows"
    elif abs(end.difference) < abs(start.difference) - margin:
        verdict = "shrinks"
    else:
        verdict = "does not change beyond the seed spread"
    return f"{verdict} ({change})"


def same_wheels(table: pd.DataFrame) -> bool:
    """Whether every model has the baseline's wheels (the per-wheel criteria are compared)."""
    return any(c.startswith("mean_") for c in table.criterion.unique())


def four_wheels(table: pd.DataFrame) -> bool:
    """Whether the models are two-axle vehicles of the contract: Future Work 5's question."""
    return "mean_fl" in set(table.criterion)


def future_work_5(table: pd.DataFrame, baseline: str) -> str:
    """The report's first paragraph: the source's Future Work 5, answered with this run; for
    models of different axle counts, their per-path damage against the baseline's."""
    head = headline(table)
    speed, iri = head.speed_kmh, head.iri
    others = [m for m in dict.fromkeys(table.model) if m != baseline]
    at = " and ".join(f"{c:g} %" for c in head.crossfalls)
    if four_wheels(table):
        opening = (
            "**Future Work 5** asks whether a simple model can estimate the road damage with"
            " crossfall if the load on each tyre is known. Here every model stands on the static"
            f" tyre loads of {baseline}."
        )
    elif same_wheels(table):
        opening = "The models have the same axles; they are compared per wheel and per path."
    else:
        opening = (
            "The models have different wheels (axle counts), so they are compared per wheel"
            " path: the aggregate criteria sum every axle of a path, each normalised by its own"
            " vehicle's static aggregate."
        )
    sentences = [f"{opening} At {speed:g} km/h and IRI {iri:g} m/km, at {at} crossfall:"]
    for model in others:
        damage = [_cell(table, model, DAMAGE, speed, iri, c) for c in head.crossfalls]
        split = [_cell(table, model, SPLIT, speed, iri, c) for c in head.crossfalls]
        sentences.append(
            f"{model} puts the {NAMES[DAMAGE]} (`{DAMAGE}`) at"
            f" {' and '.join(_signed(d.difference, d.unit) for d in damage)} from {baseline}'s,"
            f" and the {NAMES[SPLIT]} (`{SPLIT}`) at"
            f" {' and '.join(f'{s.value:.1f} %' for s in split)} against"
            f" {' and '.join(f'{s.baseline:.1f} %' for s in split)}"
            f" ({' and '.join(_signed(s.difference, s.unit) for s in split)})."
        )
    sentences.append(_growth(table, head, others))
    if four_wheels(table):
        sentences.append(_verdict(table, others))
    sentences.append(_significance(table, baseline))
    return " ".join(sentences)


def _significance(table: pd.DataFrame, baseline: str) -> str:
    """How many differences stand out from the seed spread, or why that is unknown."""
    if not spread_known(table):
        return (
            f"Significance: {ONE_SEED}. comparison.csv leaves `significant` empty and calls none"
            f" of the model-to-{baseline} differences significant."
        )
    compared = table[table.model != baseline]
    return (
        f"{int(compared.significant.sum())} of {len(compared)} model-to-{baseline} differences"
        " (all criteria, all cells) exceed the seed-to-seed spread of their cell"
        " (comparison.csv)."
    )


def _largest(table: pd.DataFrame, model: str, criteria: tuple[str, ...]) -> pd.Series:
    part = table[(table.model == model) & table.criterion.isin(criteria)]
    return part.loc[part.difference.abs().idxmax()]


def _verdict(table: pd.DataFrame, others: list[str]) -> str:
    """Over the whole grid: how far each model's damage estimate and DLC are at worst."""
    parts = []
    for model in others:
        damage = _largest(table, model, (DAMAGE,))
        split = _largest(table, model, (SPLIT,))
        wheels = tuple(c for c in table.criterion.unique() if c.startswith("dlc_"))
        dlc = _largest(table, model, wheels)
        parts.append(
            f"{model} stays within {abs(damage.difference):.1f} % on `{DAMAGE}` and"
            f" {abs(split.difference):.1f} points on `{SPLIT}`, while its tyre-force DLC is off"
            f" by up to {abs(dlc.difference):.0f} % (`{dlc.criterion}`)"
        )
    return "Over the whole grid, on the truck's tyre loads, " + "; ".join(parts) + "."


def _growth(table: pd.DataFrame, head: Headline, others: list[str]) -> str:
    """How the damage gap moves with crossfall, speed and roughness, per model."""
    parts = []
    top = max(head.crossfalls)
    for model in others:
        rows = table[(table.model == model) & (table.criterion == DAMAGE)]
        trends = []
        level = rows[(rows.speed_kmh == head.speed_kmh) & (rows.iri == head.iri)]
        if level.crossfall_pct.nunique() > 1:
            lo, hi = level.crossfall_pct.min(), level.crossfall_pct.max()
            trends.append(
                f"with crossfall ({lo:g} to {hi:g} %) it "
                + _trend(*(level[level.crossfall_pct == c].iloc[0] for c in (lo, hi)))
            )
        fast = rows[(rows.iri == head.iri) & (rows.crossfall_pct == top)]
        if fast.speed_kmh.nunique() > 1:
            lo, hi = fast.speed_kmh.min(), fast.speed_kmh.max()
            trends.append(
                f"with speed ({lo:g} to {hi:g} km/h, {top:g} %) it "
                + _trend(*(fast[fast.speed_kmh == v].iloc[0] for v in (lo, hi)))
            )
        rough = rows[(rows.speed_kmh == head.speed_kmh) & (rows.crossfall_pct == top)]
        if rough.iri.nunique() > 1:
            lo, hi = rough.iri.min(), rough.iri.max()
            trends.append(
                f"with roughness (IRI {lo:g} to {hi:g}, {top:g} %) it "
                + _trend(*(rough[rough.iri == i].iloc[0] for i in (lo, hi)))
            )
        if trends:
            parts.append(f"For {model}'s `{DAMAGE}` gap: " + "; ".join(trends) + ".")
        else:
            parts.append(f"The grid has one level of each variable: no trend for {model}.")
    return " ".join(parts)


def _figure(table: pd.DataFrame, criterion: str, speed: float, baseline: str, out: Path) -> Path:
    """The criterion over crossfall, one column per IRI: each model's value with its seed-spread
    band (top), and its difference from the baseline with the significance band (bottom)."""
    rows = table[(table.criterion == criterion) & (table.speed_kmh == speed)]
    iris = sorted(rows.iri.unique())
    fig, axes = plt.subplots(
        2,
        len(iris),
        figsize=(max(7.0, 3.2 * len(iris)), 6.0),
        sharex=True,
        sharey="row",
        squeeze=False,
    )
    unit = rows.unit.iloc[0]
    for column, iri in enumerate(iris):
        top, bottom = axes[0, column], axes[1, column]
        for model in dict.fromkeys(rows.model):
            part = rows[(rows.model == model) & (rows.iri == iri)].sort_values("crossfall_pct")
            style = {"lw": 2.2, "color": "black"} if model == baseline else {"lw": 1.4}
            line = top.plot(part.crossfall_pct, part.value, "o-", ms=3, label=model, **style)[0]
            spread = part.seed_spread.fillna(0.0)
            top.fill_between(
                part.crossfall_pct,
                part.value - spread,
                part.value + spread,
                color=line.get_color(),
                alpha=0.18,
            )
            if model != baseline:
                bottom.plot(part.crossfall_pct, part.difference, "o-", ms=3, color=line.get_color())
                bottom.fill_between(
                    part.crossfall_pct,
                    -part.spread_in_unit,
                    part.spread_in_unit,
                    color=line.get_color(),
                    alpha=0.12,
                )
        bottom.axhline(0.0, color="black", lw=1.0)
        top.set_title(f"IRI {iri:g} m/km")
        bottom.set_xlabel("crossfall [%]")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(criterion)
    axes[1, 0].set_ylabel(f"difference from {baseline} [{unit}]")
    axes[0, 0].legend(fontsize=8)
    bands = (
        "bands: +-1 seed sigma (top), the seed spread a difference must exceed to count (bottom)"
        if spread_known(rows)
        else "one road seed: no seed spread, no bands"
    )
    fig.suptitle(f"{criterion} at {speed:g} km/h\n{bands}", fontsize=10)
    fig.tight_layout()
    path = out / f"fig_{criterion}.png"
    save_figure_atomically(fig, path, dpi=100)
    plt.close(fig)
    return path


def _speed_figure(table: pd.DataFrame, head: Headline, baseline: str, out: Path) -> Path | None:
    rows = table[(table.iri == head.iri) & table.criterion.isin([DAMAGE, SPLIT])]
    if rows.speed_kmh.nunique() < 2:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for ax, criterion in zip(axes, (DAMAGE, SPLIT)):
        for crossfall in sorted(rows.crossfall_pct.unique()):
            for model in dict.fromkeys(rows.model):
                part = rows[
                    (rows.model == model)
                    & (rows.criterion == criterion)
                    & (rows.crossfall_pct == crossfall)
                ].sort_values("speed_kmh")
                if part.speed_kmh.nunique() < 2:
                    continue
                style = "-" if model == baseline else "--"
                ax.errorbar(
                    part.speed_kmh,
                    part.value,
                    yerr=part.seed_spread.fillna(0.0),
                    fmt="o" + style,
                    ms=3,
                    capsize=2,
                    label=f"{model}, {crossfall:g} %",
                )
        ax.set(xlabel="speed [km/h]", ylabel=criterion, title=f"{criterion}, IRI {head.iri:g}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path = out / "fig_speed.png"
    save_figure_atomically(fig, path, dpi=100)
    plt.close(fig)
    return path


def _validation_table(validations: dict[str, ModelValidation]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            {
                "model": model,
                "validation": "pass" if v.passed else "FAIL",
                "cells over their limit": f"{v.over} of {v.metrics}",
                "worst Table D metric (against its limit)": v.worst,
                "report": v.report,
            }
            for model, v in validations.items()
        ]
    )


def _where_they_differ(table: pd.DataFrame, baseline: str) -> pd.DataFrame:
    """Per model and criterion: the largest difference over the grid, and how many cells
    differ beyond their seed spread."""
    rows, known = [], spread_known(table)
    for (model, criterion), part in table[table.model != baseline].groupby(
        ["model", "criterion"], sort=False
    ):
        worst = part.loc[part.difference.abs().idxmax()]
        beyond = f"{int(part.significant.sum())} of {len(part)}" if known else "unknown (one seed)"
        rows.append(
            {
                "model": model,
                "criterion": criterion,
                "largest difference": _signed(worst.difference, worst.unit),
                "at (km/h, IRI, crossfall %)": (
                    f"{worst.speed_kmh:g}, {worst.iri:g}, {worst.crossfall_pct:g}"
                ),
                "cells beyond the seed spread": beyond,
            }
        )
    return pd.DataFrame(rows)


def _key_cells(table: pd.DataFrame, head: Headline) -> pd.DataFrame:
    rows = table[
        (table.speed_kmh == head.speed_kmh)
        & (table.iri == head.iri)
        & table.criterion.isin(KEY_CRITERIA)
    ].copy()
    rows["mark"] = np.where(rows.significant.fillna(False), "*", "")  # NA: one seed, untested
    rows["cell"] = rows.apply(
        lambda r: f"{r.value:.4g} ({_signed(r.difference, r.unit)}{r.mark})", axis=1
    )
    wide = rows.pivot_table(
        index=["criterion", "model"], columns="crossfall_pct", values="cell", aggfunc="first"
    )
    wide.columns = [f"{c:g} %" for c in wide.columns]
    wide = wide.reset_index()
    wide["criterion"] = pd.Categorical(wide.criterion, KEY_CRITERIA)
    order = {m: k for k, m in enumerate(dict.fromkeys(table.model))}
    return wide.sort_values(
        ["criterion", "model"], key=lambda c: c.map(order) if c.name == "model" else c
    )


def report_files(
    table: pd.DataFrame,
    baseline: str,
    fmus: dict[str, dict],
    validations: dict[str, ModelValidation],
    out: Path,
    geometry_note: str = "",
) -> dict[str, str]:
    """Writes figures/ in out and returns the texts of report.md and report.html, which the
    command writes with its other files (folder.write_files). geometry_note says what road
    geometry every run followed ("" on straight roads of the grid's crossfall)."""
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    head = headline(table)
    criteria = list(dict.fromkeys(table.criterion))
    paths = [_figure(table, c, head.speed_kmh, baseline, figures) for c in criteria]
    speed_path = _speed_figure(table, head, baseline, figures)
    provenance = pd.DataFrame(
        [
            {"model": m, "FMU": info["path"], "sha256": info["sha256"][:16]}
            | {"vehicle": info["vehicle"]}
            for m, info in fmus.items()
        ]
    )
    lines = [
        f"# Vehicle models against {baseline}",
        "",
        future_work_5(table, baseline),
        "",
        *([geometry_note, ""] if geometry_note else []),
        "## How far each model is from the multibody reference (`harness validate`)",
        "",
        markdown_table(_validation_table(validations))
        if validations
        else "Not run (--no-validation).\n",
        "## Key cells",
        "",
        f"{head.speed_kmh:g} km/h, IRI {head.iri:g} m/km, mean over the road seeds; in"
        f" brackets the difference from {baseline} (in points for `pd_*`, in % otherwise), "
        + (
            "* where it exceeds the seed-to-seed spread of the cell"
            if spread_known(table)
            else "no cell marked (one seed: the seed spread is unknown)"
        )
        + ". Every cell and criterion: comparison.csv.",
        "",
        markdown_table(_key_cells(table, head)),
        "## Where the models differ",
        "",
        markdown_table(_where_they_differ(table, baseline)),
        "## Figures",
        "",
    ]
    for criterion in (DAMAGE, SPLIT, "dlc_fl", "mean_fl"):
        if criterion in criteria:
            lines += [f"![{criterion}](figures/fig_{criterion}.png)", ""]
    if speed_path is not None:
        lines += ["![speed](figures/fig_speed.png)", ""]
    lines += [
        "All criteria: " + ", ".join(f"`figures/{p.name}`" for p in paths),
        "",
        "## Models",
        "",
        markdown_table(provenance),
    ]
    markdown = "\n".join(lines) + "\n"
    return {
        "report.md": markdown,
        "report.html": markdown_to_html(markdown, f"Models against {baseline}"),
    }
