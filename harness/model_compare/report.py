"""The comparison report: Future Work 5 answered yes or no with its conditions, beside each
model's validation; the models against the baseline at 2 and 5 % crossfall; damage per pass,
per axle and per exponent; where the models differ; figures with the paired intervals."""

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
from ..runs.criteria import EXPONENTS  # noqa: E402
from .grid import VARIANTS  # noqa: E402
from .table import CELL, ONE_SEED, interval_bound, spread_known  # noqa: E402

#: The two criteria Future Work 5 is about: the low side's damage (in N^4, so that a model is
#: not normalised by loads of its own, e.g. given ones), and the left/right split.
DAMAGE, SPLIT = "A4_L_p95_N4", "pd_A4_p95"
#: Damage per pass of the low side's path (the fourth-power law's own quantity), and per axle.
PER_PASS, FRONT_AXLE, REAR_AXLE = "F4_L_mean", "F4_p95_fl", "F4_p95_rl"
KEY_CRITERIA = (DAMAGE, SPLIT, "A4_R_p95_N4", PER_PASS, FRONT_AXLE, REAR_AXLE, "dlc_fl")
#: The per-axle damage, reported beside the answer: path aggregates can hide axles that err
#: in opposite directions.
PER_AXLE = tuple(f"F4_p95_{tyre}" for tyre in ("fl", "fr", "rl", "rr"))
NAMES = {
    DAMAGE: "left-side p95 fourth-power aggregate force",
    "A4_R_p95_N4": "right-side p95 fourth-power aggregate force",
    SPLIT: "left/right difference of the p95 fourth-power aggregate force",
}
#: How close counts as an answer, in % (A4_L_p95) and points (pd_A4_p95): a choice of the
#: reader's (--tolerance), stated in the report; every difference is in comparison.csv.
DEFAULT_TOLERANCE = 2.0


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
    """The cells the key tables speak of: Table C.1's set-up, 80 km/h, IRI 2, 2 and 5 %."""

    variant: str
    speed_kmh: float
    iri: float
    crossfalls: tuple[float, ...]


def headline(table: pd.DataFrame) -> Headline:
    """The base set-up at 80 km/h, IRI 2, crossfalls 2 and 5 % where the grid has them, else the
    nearest levels."""
    variant = "base" if "base" in set(table.variant) else table.variant.iloc[0]
    rows = table[table.variant == variant]
    speed = nearest_level(rows.speed_kmh, 80.0)
    at_speed = rows[rows.speed_kmh == speed]
    iri = nearest_level(at_speed.iri, 2.0)
    crossfalls = sorted(at_speed[at_speed.iri == iri].crossfall_pct.unique())
    wanted = [c for c in (2.0, 5.0) if c in crossfalls] or crossfalls[-2:]
    return Headline(variant, speed, iri, tuple(wanted))


def nearest_level(values, target: float) -> float:
    """The value among values (a grid's levels) nearest to target."""
    levels = np.array(sorted(set(values)))
    return float(levels[np.argmin(np.abs(levels - target))])


def _signed(value: float, unit: str) -> str:
    return f"{value:+.1f} {'points' if unit == 'points' else '%'}"


def _interval(row: pd.Series) -> str:
    """'-8.0 % [-8.4, -7.6]': the difference and its 95 % interval (none with one seed)."""
    if np.isnan(row.ci_low):
        return _signed(row.difference, row.unit)
    return f"{_signed(row.difference, row.unit)} [{row.ci_low:+.1f}, {row.ci_high:+.1f}]"


def _bound(rows: pd.DataFrame) -> pd.Series:
    """How far each difference may be at 95 %: the larger end of its interval in magnitude
    (NaN without an interval: one seed, or an undefined pair)."""
    return pd.Series(interval_bound(rows.ci_low, rows.ci_high), index=rows.index)


def four_wheels(table: pd.DataFrame) -> bool:
    """Whether the models are two-axle vehicles of the contract: Future Work 5's question."""
    return "mean_fl" in set(table.criterion)


@dataclass(frozen=True)
class Answer:
    """Whether one model answers Future Work 5 on the grid. A cell answers where the 95 %
    interval of the difference lies within the tolerance on both criteria; it is off where, on
    either, the whole interval lies beyond the tolerance (the model is off by more, at 95 %);
    otherwise, or without an interval (one seed), it is undecided: more seeds would tell."""

    model: str
    cells: int
    failing: pd.DataFrame  # CELL rows where it is off by more than the tolerance
    undecided: pd.DataFrame  # CELL rows where the interval straddles the tolerance, or is none
    worst: dict  # criterion -> its row with the largest difference

    @property
    def answering(self) -> int:
        return self.cells - len(self.failing) - len(self.undecided)


def _nearest(rows: pd.DataFrame) -> pd.Series:
    """How close each difference may be to 0 at 95 %: the smaller end of its interval in
    magnitude, 0 where the interval holds 0 (NaN without an interval)."""
    near = np.minimum(rows.ci_low.abs(), rows.ci_high.abs())
    return near.where(~((rows.ci_low <= 0) & (rows.ci_high >= 0)), 0.0)


def answer(table: pd.DataFrame, model: str, tolerance: float) -> Answer:
    rows = table[(table.model == model) & table.criterion.isin([DAMAGE, SPLIT])].copy()
    far = _bound(rows)
    rows["off"] = _nearest(rows) > tolerance  # the whole interval beyond it (False if none)
    rows["inside"] = far <= tolerance  # the whole interval within it (False if none)
    cells = rows.groupby(CELL, sort=False).agg(off=("off", "any"), inside=("inside", "all"))
    worst = {
        c: rows.loc[rows[rows.criterion == c].difference.abs().idxmax()] for c in (DAMAGE, SPLIT)
    }
    failing = cells[cells.off].index.to_frame(index=False)
    undecided = cells[~cells.off & ~cells.inside].index.to_frame(index=False)
    return Answer(model, len(cells), failing, undecided, worst)


def per_axle(table: pd.DataFrame, model: str, tolerance: float) -> str:
    """The per-axle p95 of F^4 of a model: in how many cells an axle's is beyond the tolerance
    at 95 % (the whole interval), and the worst; "" where the models share no axles."""
    rows = table[(table.model == model) & table.criterion.isin(PER_AXLE)]
    if rows.empty:
        return ""
    beyond = rows[_nearest(rows) > tolerance].groupby(CELL, sort=False).size()
    cells = rows[CELL].drop_duplicates()
    worst = rows.loc[rows.difference.abs().idxmax()]
    return (
        f"per axle (the p95 of F^4 of each tyre, `F4_p95_*`) it is off by more than"
        f" {tolerance:g} % in {len(beyond)} of {len(cells)} cells, at worst {_interval(worst)}"
        f" (`{worst.criterion}`, {_where(worst)})"
    )


#: The grid's factors, in the order a failing region is explained by them.
FACTORS = (("iri", "IRI", "m/km"), ("crossfall_pct", "crossfall", "%"),
           ("speed_kmh", "speed", "km/h"), ("variant", "set-up", ""))  # fmt: skip


def _levels(column: str, values) -> str:
    name, unit = next((n, u) for c, n, u in FACTORS if c == column)
    words = [v if column == "variant" else f"{v:g}" for v in sorted(values)]
    return f"{name} {', '.join(words)}{' ' + unit if unit else ''}"


def region(cells_of: pd.DataFrame, table: pd.DataFrame, short: bool = False) -> str:
    """Cells in words: the levels of the one factor that holds most of them (levels where at
    least three quarters of the grid's cells are among them), with how many of the cells there
    they are, then the others one by one (the first three; short: how many)."""
    if cells_of.empty:
        return "no cell"
    cells = table[CELL].drop_duplicates()
    best = None
    for column, _, _ in FACTORS:
        share = cells_of[column].value_counts() / cells[column].value_counts()
        levels = set(share[share >= 0.75].index)
        if not levels or len(levels) == cells[column].nunique():
            continue
        covered = int(cells_of[column].isin(levels).sum())
        if best is None or covered > best[2]:
            best = (column, levels, covered)
    parts, rest = [], cells_of
    if best is not None:
        column, levels, covered = best
        total = int(cells[column].isin(levels).sum())
        parts.append(f"{_levels(column, levels)} ({covered} of the {total} cells there)")
        rest = cells_of[~cells_of[column].isin(levels)]
    if rest.empty:
        return parts[0]
    count = f"{len(rest)} {'other ' if parts else ''}cell{'s' if len(rest) > 1 else ''}"
    if short:
        return " and ".join([*parts, count])
    listed = [
        f"{r.variant} {r.speed_kmh:g} km/h IRI {r.iri:g} {r.crossfall_pct:g} %"
        for r in rest.itertuples()
    ]
    more = f" and {len(listed) - 3} more" if len(listed) > 3 else ""
    return " and ".join([*parts, f"{count} ({'; '.join(listed[:3])}{more})"])


def _validation_words(validation: ModelValidation | None) -> str:
    if validation is None:
        return "validation not run"
    if validation.metrics == 0:
        return f"validation: {validation.worst}"
    verdict = "passes" if validation.passed else "fails"
    return (
        f"validation against the multibody reference {verdict}: {validation.over} of"
        f" {validation.metrics} metrics over their limits"
    )


def future_work_5(
    table: pd.DataFrame,
    baseline: str,
    validations: dict[str, ModelValidation],
    grid_text: str,
    tolerance: float = DEFAULT_TOLERANCE,
) -> str:
    """The report's first paragraph: Future Work 5 answered yes or no per model, with the
    conditions (which loads, how close), the region where the answer fails and each model's
    validation beside it."""
    others = [m for m in dict.fromkeys(table.model) if m != baseline]
    answers = [answer(table, model, tolerance) for model in others]
    if four_wheels(table):
        opening = (
            "**Future Work 5** asks whether a simple model can estimate the road damage with"
            " crossfall if the load on each tyre is known. Each model stands on the static loads"
            " its FMU and settings give it (the project's simple models: `static_loads`, by"
            " default the 9-DoF truck's; docs/model.md, section 12)."
        )
    else:
        opening = (
            "The models have different wheels (axle counts), so they are compared per wheel"
            " path: the aggregate criteria sum every axle of a path, each normalised by its own"
            " vehicle's static aggregate."
        )
    test = (
        f"A model answers in a cell where the 95 % interval of its paired difference from"
        f" {baseline} over the road seeds lies within {tolerance:g} % on the {NAMES[DAMAGE]}"
        f" (`{DAMAGE}`) and within {tolerance:g} points on the {NAMES[SPLIT]} (`{SPLIT}`); it is"
        " off where the whole interval lies beyond, and undecided where the interval straddles"
        " the tolerance or there is none (one seed): more seeds would tell. Each interval holds"
        " at 95 % on its own (no correction for the many cells): about 1 in 20 true"
        f" differences lies outside its interval. The grid: {grid_text}."
    )
    sentences = [opening, test, _summary(answers, table, validations)]
    sentences.append(_significance(table, baseline))
    return " ".join(sentences)


def model_answers(
    table: pd.DataFrame,
    baseline: str,
    validations: dict[str, ModelValidation],
    tolerance: float = DEFAULT_TOLERANCE,
) -> list[str]:
    """Each model's numbers beside the answer: within what, or where and by how much not."""
    others = [m for m in dict.fromkeys(table.model) if m != baseline]
    return [
        _model_answer(answer(table, m, tolerance), table, validations.get(m), tolerance)
        for m in others
    ]


def _summary(
    answers: list[Answer], table: pd.DataFrame, validations: dict[str, ModelValidation]
) -> str:
    """Per model, in one sentence: **yes** (every cell answers), **yes where decided** (none is
    off, some are undecided), or **no** where it is off; each with its validation beside it.
    Models with the same answer over the same cells are named together."""

    def named(models: list[str]) -> str:
        words = [f"{m} ({_validation_short(validations.get(m))})" for m in models]
        return words[0] if len(words) == 1 else f"{', '.join(words[:-1])} and {words[-1]}"

    def key(cells: pd.DataFrame) -> frozenset:
        return frozenset(map(tuple, cells[CELL].itertuples(index=False)))

    groups: dict[tuple, list[Answer]] = {}
    for a in answers:
        groups.setdefault((key(a.failing), key(a.undecided)), []).append(a)
    parts = []
    for group in groups.values():
        a, models = group[0], [g.model for g in group]
        undecided = (
            f" (undecided at {region(a.undecided, table, short=True)})" if len(a.undecided) else ""
        )
        if a.failing.empty:
            kind = "yes" if a.undecided.empty else "yes where decided"
        elif a.answering == 0:
            kind = f"no at {region(a.failing, table, short=True)}"
        else:
            answering = _answering_cells(a, table)
            kind = (
                f"yes at {region(answering, table, short=True)}, no at"
                f" {region(a.failing, table, short=True)}"
            )
        parts.append(f"**{kind}**{undecided}, for {named(models)}")
    return "The answer: " + "; ".join(parts) + "."


def _answering_cells(a: Answer, table: pd.DataFrame) -> pd.DataFrame:
    """The CELL rows where the model answers: neither off nor undecided."""
    cells = table[table.model == a.model][CELL].drop_duplicates()
    other = pd.concat([a.failing, a.undecided])
    keys = set(map(tuple, other.itertuples(index=False)))
    return cells[[tuple(c) not in keys for c in cells.itertuples(index=False)]]


def _validation_short(validation: ModelValidation | None) -> str:
    if validation is None:
        return "not validated"
    if validation.metrics == 0:
        return "no validation"
    return f"validation: {validation.over} of {validation.metrics} metrics over their limits"


def _model_answer(
    a: Answer, table: pd.DataFrame, validation: ModelValidation | None, tolerance: float
) -> str:
    """One model's numbers: in how many cells it answers, its largest differences, where it is
    off and where undecided, its per-axle damage, its validation."""
    damage, split = a.worst[DAMAGE], a.worst[SPLIT]
    words = [
        f"answers in {a.answering} of {a.cells} cells; its largest differences"
        f" {_interval(damage)} on `{DAMAGE}` ({_where(damage)}) and {_interval(split)} on"
        f" `{SPLIT}` ({_where(split)})"
    ]
    if not a.failing.empty:
        words.append(f"off by more than {tolerance:g} % or points at {region(a.failing, table)}")
    if not a.undecided.empty:
        words.append(f"undecided at {region(a.undecided, table)}")
    if axle := per_axle(table, a.model, tolerance):
        words.append(axle)
    words.append(_validation_words(validation))
    return f"{a.model}: {'; '.join(words)}."


def _where(row: pd.Series) -> str:
    return f"{row.variant}, {row.speed_kmh:g} km/h, IRI {row.iri:g}, {row.crossfall_pct:g} %"


def _significance(table: pd.DataFrame, baseline: str) -> str:
    """How many differences the paired test finds, or why none is tested."""
    if not spread_known(table):
        return (
            f"Significance: {ONE_SEED}. comparison.csv leaves `differs` empty and tests none"
            f" of the model-to-{baseline} differences."
        )
    compared = table[table.model != baseline]
    tested = compared.differs.notna()
    return (
        f"{int(compared.differs.fillna(False).sum())} of {int(tested.sum())} model-to-{baseline}"
        " differences (all criteria and cells) differ at 95 % (paired t over the seeds;"
        " comparison.csv)."
    )


def _at_headline(table: pd.DataFrame, head: Headline, criteria) -> pd.DataFrame:
    return table[
        (table.variant == head.variant)
        & (table.speed_kmh == head.speed_kmh)
        & (table.iri == head.iri)
        & table.criterion.isin(criteria)
    ]


def _headline_table(
    table: pd.DataFrame, head: Headline, baseline: str, criteria, crossfalls=None
) -> pd.DataFrame:
    """Per model: each criterion's difference from the baseline with its interval, at the
    headline crossfalls or those given (the baseline's own value in its row); a column names
    its crossfall where there are several."""
    crossfalls = head.crossfalls if crossfalls is None else crossfalls
    rows = _at_headline(table, head, criteria)
    rows = rows[rows.crossfall_pct.isin(crossfalls)]
    out = []
    for model in dict.fromkeys(table.model):
        line = {"model": model}
        for criterion in criteria:
            for crossfall in crossfalls:
                cell = rows[
                    (rows.model == model)
                    & (rows.criterion == criterion)
                    & (rows.crossfall_pct == crossfall)
                ]
                if cell.empty:
                    continue
                row = cell.iloc[0]
                text = f"{row.value:.4g}" if model == baseline else _interval(row)
                at = f" {crossfall:g} %" if len(crossfalls) > 1 else ""
                line[f"`{criterion}`{at}"] = text
        out.append(line)
    return pd.DataFrame(out)


def _exponent_table(table: pd.DataFrame, head: Headline, baseline: str) -> pd.DataFrame:
    """Damage per pass of each path (mean of the aggregate F^n) for every exponent, at the
    steepest headline crossfall: the difference from the baseline, or the baseline's value."""
    criteria = [f"F{n}_{side}_mean" for n in EXPONENTS for side in ("L", "R")]
    return _headline_table(table, head, baseline, criteria, (max(head.crossfalls),))


def _where_they_differ(table: pd.DataFrame, baseline: str, tolerance: float) -> pd.DataFrame:
    """Per model and key criterion: the largest difference over the grid, how many cells differ
    at 95 %, and how many leave the tolerance."""
    rows = []
    compared = table[(table.model != baseline) & table.criterion.isin(KEY_CRITERIA)]
    for (model, criterion), part in compared.groupby(["model", "criterion"], sort=False):
        worst = part.loc[part.difference.abs().idxmax()]
        tested = part.differs.notna()
        rows.append(
            {
                "model": model,
                "criterion": criterion,
                "largest difference [95 % interval]": _interval(worst),
                "at": _where(worst),
                "cells that differ at 95 %": f"{int(part.differs.fillna(False).sum())} of"
                f" {int(tested.sum())}"
                if tested.any()
                else "untested (one seed)",
                f"cells beyond {tolerance:g}": f"{int((_bound(part) > tolerance).sum())} of"
                f" {len(part)}",
            }
        )
    return pd.DataFrame(rows)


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


def _crossfall_figure(
    table: pd.DataFrame, criterion: str, head: Headline, baseline: str, out: Path
) -> Path:
    """The criterion over crossfall on the headline set-up and speed, one column per IRI: each
    model's value with its seed-spread band (top), its difference from the baseline with its
    paired 95 % interval (bottom)."""
    rows = table[
        (table.criterion == criterion)
        & (table.variant == head.variant)
        & (table.speed_kmh == head.speed_kmh)
    ]
    iris = sorted(rows.iri.unique())
    fig, axes = plt.subplots(
        2, len(iris), figsize=(max(7.0, 3.2 * len(iris)), 6.5), sharex=True, sharey="row",
        squeeze=False,
    )  # fmt: skip
    unit = rows.unit.iloc[0]
    for column, iri in enumerate(iris):
        top, bottom = axes[0, column], axes[1, column]
        for model in dict.fromkeys(rows.model):
            part = rows[(rows.model == model) & (rows.iri == iri)].sort_values("crossfall_pct")
            style = {"lw": 2.2, "color": "black"} if model == baseline else {"lw": 1.2}
            line = top.plot(part.crossfall_pct, part.value, "o-", ms=3, label=model, **style)[0]
            spread = part.seed_spread.fillna(0.0)
            top.fill_between(
                part.crossfall_pct, part.value - spread, part.value + spread,
                color=line.get_color(), alpha=0.15,
            )  # fmt: skip
            if model != baseline:
                colour = line.get_color()
                bottom.plot(part.crossfall_pct, part.difference, "o-", ms=3, color=colour)
                bottom.fill_between(
                    part.crossfall_pct, part.ci_low.fillna(part.difference),
                    part.ci_high.fillna(part.difference), color=colour, alpha=0.2,
                )  # fmt: skip
        bottom.axhline(0.0, color="black", lw=1.0)
        top.set_title(f"IRI {iri:g} m/km")
        bottom.set_xlabel("crossfall [%]")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel(criterion)
    axes[1, 0].set_ylabel(f"difference from {baseline} [{unit}]")
    axes[0, 0].legend(fontsize=7)
    bands = (
        "bands: +-1 seed sigma (top), the paired 95 % interval of the difference (bottom)"
        if spread_known(rows)
        else "one road seed: no seed spread, no intervals"
    )
    fig.suptitle(
        f"{criterion}, {head.variant} set-up at {head.speed_kmh:g} km/h\n{bands}", fontsize=10
    )
    fig.tight_layout()
    path = out / f"fig_{criterion}.png"
    save_figure_atomically(fig, path, dpi=100)
    plt.close(fig)
    return path


def _exponent_figure(table: pd.DataFrame, head: Headline, baseline: str, out: Path) -> Path | None:
    """Each model's difference from the baseline in the low side's damage per pass against the
    pavement-damage exponent, with its interval, at the steepest headline crossfall."""
    crossfall = max(head.crossfalls)
    criteria = [f"F{n}_L_mean" for n in EXPONENTS]
    rows = _at_headline(table, head, criteria)
    rows = rows[(rows.crossfall_pct == crossfall) & (rows.model != baseline)]
    if rows.empty:
        return None
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for model in dict.fromkeys(rows.model):
        part = rows[rows.model == model].set_index("criterion").loc[criteria]
        below = (part.difference - part.ci_low).fillna(0.0)
        above = (part.ci_high - part.difference).fillna(0.0)
        ax.errorbar(EXPONENTS, part.difference, yerr=[below, above], fmt="o-", ms=3, capsize=3,
                    label=model)  # fmt: skip
    ax.axhline(0.0, color="black", lw=1.0)
    ax.set_xticks(EXPONENTS)
    ax.set(
        xlabel="damage exponent n (mean of the left path's aggregate F^n)",
        ylabel=f"difference from {baseline} [%]",
        title=f"damage per pass, {head.variant} set-up, {head.speed_kmh:g} km/h, IRI"
        f" {head.iri:g}, {crossfall:g} % (95 % intervals)",
    )
    return _saved(fig, ax, out / "fig_exponents.png")


def _saved(fig, ax, path: Path) -> Path:
    """A one-axes figure finished (small title, grid, legend) and written atomically."""
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=100)
    plt.close(fig)
    return path


def _answer_figure(table: pd.DataFrame, baseline: str, tolerance: float, out: Path) -> Path:
    """Per model, the bound of its A4_L_p95 difference in every cell (sorted by set-up): where
    it stays inside the tolerance band and where it leaves it."""
    rows = table[(table.criterion == DAMAGE) & (table.model != baseline)].copy()
    rows["bound"] = np.where(rows.difference < 0, -1.0, 1.0) * _bound(rows)
    cells = rows[CELL].drop_duplicates()
    order = {name: k for k, name in enumerate(VARIANTS)}
    cells = cells.sort_values(CELL, key=lambda c: c.map(order) if c.name == "variant" else c)
    cells = cells.reset_index(drop=True)
    position = {tuple(c): k for k, c in enumerate(cells.itertuples(index=False))}
    fig, ax = plt.subplots(figsize=(max(8.0, 0.16 * len(cells)), 4.5))
    for model in dict.fromkeys(rows.model):
        part = rows[rows.model == model]
        x = [position[tuple(r)] for r in part[CELL].itertuples(index=False)]
        ax.plot(x, part.bound, "o", ms=3, label=model)
    ax.axhspan(-tolerance, tolerance, color="green", alpha=0.12, label=f"+-{tolerance:g} %")
    starts = cells.groupby("variant", sort=False).head(1)
    ax.set_xticks(starts.index, starts.variant, rotation=30, fontsize=8)
    ax.set(
        ylabel=f"{DAMAGE} difference, far end of the 95 % interval [%]",
        title=f"Where each model answers (inside the band) against {baseline}, cell by cell",
    )
    return _saved(fig, ax, out / "fig_answer.png")


def report_files(
    table: pd.DataFrame,
    baseline: str,
    fmus: dict[str, dict],
    validations: dict[str, ModelValidation],
    out: Path,
    geometry_note: str = "",
    grid_text: str = "",
    tolerance: float = DEFAULT_TOLERANCE,
) -> dict[str, str]:
    """Writes figures/ in out and returns the texts of report.md and report.html, which the
    command writes with its other files (folder.write_files). geometry_note says what road
    geometry every run followed ("" on straight roads of the grid's crossfall)."""
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    head = headline(table)
    criteria = set(table.criterion)
    drawn = [c for c in KEY_CRITERIA if c in criteria]
    for criterion in drawn:
        _crossfall_figure(table, criterion, head, baseline, figures)
    exponents = _exponent_figure(table, head, baseline, figures)
    _answer_figure(table, baseline, tolerance, figures)
    provenance = pd.DataFrame(
        [
            {"model": m, "FMU": info["path"], "sha256": info["sha256"][:16]}
            | {"settings": info.get("settings", "-"), "vehicle": info["vehicle"]}
            for m, info in fmus.items()
        ]
    )
    at = " and ".join(f"{c:g} %" for c in head.crossfalls)
    where = f"{head.variant} set-up, {head.speed_kmh:g} km/h, IRI {head.iri:g} m/km"
    lines = [
        f"# Vehicle models against {baseline}",
        "",
        future_work_5(table, baseline, validations, grid_text, tolerance),
        "",
        *(f"- {line}" for line in model_answers(table, baseline, validations, tolerance)),
        "",
        *([geometry_note, ""] if geometry_note else []),
        "![where each model answers](figures/fig_answer.png)",
        "",
        "## How far each model is from the multibody reference (`harness validate`)",
        "",
        markdown_table(_validation_table(validations))
        if validations
        else "Not run (--no-validation).\n",
        f"## The models against {baseline} at {at} crossfall",
        "",
        f"{where}: the difference from {baseline} over the road seeds (in points for `pd_*`, in"
        " % otherwise) with its paired 95 % interval in brackets; the baseline's own value in"
        " its row. Every cell and criterion: comparison.csv.",
        "",
        markdown_table(_headline_table(table, head, baseline, (DAMAGE, SPLIT))),
        "### Per axle and per pass",
        "",
        f"`{FRONT_AXLE}`, `{REAR_AXLE}`: the 95th percentile of F^4 of the front and rear left"
        f" tyre (per axle), over (half its axle's level-road load)^4; `{PER_PASS}`: the mean of"
        " the left path's aggregate F^4 (damage per pass), over its static aggregate (both"
        " normalised by the model's own static loads).",
        "",
        markdown_table(_headline_table(table, head, baseline, (PER_PASS, FRONT_AXLE, REAR_AXLE))),
        f"### Other damage exponents ({where}, {max(head.crossfalls):g} %)",
        "",
        "Damage per pass of each path, the mean of sum_axles F^n over the static aggregate, for"
        " the exponents pavement studies use (Future Work 8).",
        "",
        markdown_table(_exponent_table(table, head, baseline)),
        *(["![exponents](figures/fig_exponents.png)", ""] if exponents else []),
        "## Where the models differ",
        "",
        markdown_table(_where_they_differ(table, baseline, tolerance)),
        "## Figures",
        "",
        *(line for c in drawn for line in (f"![{c}](figures/fig_{c}.png)", "")),
        "## Models",
        "",
        markdown_table(provenance),
    ]
    markdown = "\n".join(lines) + "\n"
    return {
        "report.md": markdown,
        "report.html": markdown_to_html(markdown, f"Models against {baseline}"),
    }
