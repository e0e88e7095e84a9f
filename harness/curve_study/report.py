"""The curve study's report: the answer to Future Work 4 in its first paragraph, from the numbers
of this run, then the balance speed, the static check, the left/right difference and each
path's damage relative to the straight road, and the set-ups beyond rollover."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..markdown import markdown_table, markdown_to_html
from ..runs.code_version import code_version
from .analysis import DRIVEN, ROLLOVER, balance, cells, relative_damage, static_balance
from .answer import Answer, at
from .figures import balance_figure, difference_figure, radius_title, relative_damage_figure
from .statics import gravity_m_s2


def _cell_text(value: float, spread: float, status: str, lost: float, digits: int = 1) -> str:
    """A table cell: 'mean ± sd', 'rollover' (not driven), the failure of every seed, or the
    mean of the seeds driven marked with how many rolled over or failed."""
    if status == ROLLOVER:
        return "rollover"
    if status != DRIVEN:
        return "rolled over" if status.startswith("rolled over") else "failed"
    text = f"{value:.{digits}f}"
    if math.isfinite(spread):
        text += f" ± {spread:.{digits}f}"
    if isinstance(lost, float) and lost > 0:
        text += f" ({lost:g} seed{'s' if lost > 1 else ''} lost)"
    return text


def _grid_table(rows: pd.DataFrame, value: str, spread: str, digits: int = 1) -> str:
    """rows of one model and IRI as radius x superelevation rows against speed columns."""
    if rows.empty:
        return "(none)\n"
    lost = rows["failed_seeds"] if "failed_seeds" in rows else pd.Series(np.nan, rows.index)
    rows = rows.assign(
        text=[
            _cell_text(v, s, st, n, digits)
            for v, s, st, n in zip(rows[value], rows[spread], rows.status, lost.astype(float))
        ],
        curve=[radius_title(r) for r in rows.radius_m],
    )
    order = rows.sort_values(["radius_m", "superelevation_pct"], ascending=[False, True])
    table = order.pivot_table(
        index=["curve", "superelevation_pct"],
        columns="speed_kmh",
        values="text",
        aggfunc="first",
        sort=False,
    ).reset_index()
    return markdown_table(
        table.rename(
            columns=lambda c: (
                f"{c:g} km/h" if isinstance(c, float) else {"superelevation_pct": "e %"}.get(c, c)
            )
        ).fillna("")
    )


def _explanation(tables: dict[str, pd.DataFrame], iri: float) -> str:
    """Why the runs' balance speed is not exactly sqrt(g R e), with this run's numbers."""
    c = tables["cells"]
    level = c[np.isinf(c.radius_m) & (c.superelevation_pct == 0) & (c.status == DRIVEN)]
    text = (
        "Why the runs' balance speed differs from sqrt(g R e): at sqrt(g R e) no lateral force is"
        " left, and the vehicle runs as on a level straight road (both vehicles have no"
        " eccentricity, so their static loads balance exactly, table below); what remains is the"
        " road's own left/right difference: the two wheel tracks are different random profiles,"
        " so `pd_A4_p95` on a level straight road is not 0 but scatters around it"
    )
    if len(level):
        at = level[level.iri == iri]
        text += (
            f" ({at.pd_A4_p95.mean():+.1f} % mean, {at.pd_A4_p95.abs().max():.1f} % at most over"
            f" the speeds at IRI {iri:g}; rougher roads more)"
        )
    text += (
        ". That offset divided by the slope of `pd_A4_p95` over speed moves the root; subtracting"
        " the level straight road's value at each speed (same roads, `corrected_kmh`) removes it."
        " The root is interpolated in v^2 between the two speeds around the sign change: the"
        " lateral acceleration is linear in v^2, the p95 of a fourth power is not linear in it,"
        " so a coarse speed grid leaves an interpolation error too (the static root, of an"
        " exactly linear quantity, comes out exact)."
    )
    return text


def _provenance(results: pd.DataFrame, context: dict) -> list[str]:
    grid = context["grid"]
    shas = ", ".join(
        f"{name} {runner.sha256}" for name, runner in zip(context["names"], context["runners"])
    )
    codes = sorted(set(results.harness_code)) if len(results) else [code_version()]
    pairs = zip(context["names"], context["runners"])
    vehicles = "; ".join(f"{name} ({runner.layout.describe()})" for name, runner in pairs)
    return [
        f"- Vehicles: {vehicles}.",
        f"- FMU sha256: {shas}.",
        f"- Grid: left-curve radii {', '.join(f'{r:g}' for r in grid['radii'])} m and the straight"
        f" road; superelevation {', '.join(f'{e:g}' for e in grid['superelevations'])} % (+ ="
        " tilted into the curve, crossfall +e; - = adverse); speeds"
        f" {', '.join(f'{v:g}' for v in grid['speeds'])} km/h; IRI"
        f" {', '.join(f'{i:g}' for i in grid['iris'])} m/km; road seeds"
        f" {', '.join(str(s) for s in grid['seeds'])}; test section {context['length_m']:g} m;"
        f" g = {', '.join(f'{gravity_m_s2(r):g}' for r in context['runners'])} m/s2.",
        f"- {len(results)} runs; harness code {', '.join(c[:16] for c in codes)}; every run in"
        " `results.csv`, every table in `tables/`.",
        "- Left curves only: a right curve is the mirror image (left and right paths swapped)."
        " On a left curve the left path is the inner one and the right path the outer one;"
        " crossfall + = left side lower, so superelevation e is crossfall +e and adverse"
        " crossfall -e.",
    ]


def report_files(
    results: pd.DataFrame,
    statics: pd.DataFrame,
    thresholds: pd.DataFrame,
    failed: pd.DataFrame,
    context: dict,
    out: Path,
) -> tuple[dict[str, str], str]:
    """report.md and report.html (texts), with tables/ and figures/ written; and the answer."""
    grid = context["grid"]
    gravity = {n: gravity_m_s2(r) for n, r in zip(context["names"], context["runners"])}
    cell_table = cells(results, statics, failed, grid["iris"])
    tables = {
        "cells": cell_table,
        "balance": balance(cell_table, results, statics, gravity),
        "static_balance": static_balance(statics),
        "relative": relative_damage(results),
        "statics": statics,
        "thresholds": thresholds,
        "failed": failed,
    }
    files = {
        "cells": "cells.csv",
        "balance": "balance_speed.csv",
        "static_balance": "static_balance.csv",
        "relative": "relative_damage.csv",
        "statics": "static_states.csv",
        "thresholds": "rollover_threshold.csv",
        "failed": "failed_runs.csv",
    }
    for key, name in files.items():
        write_atomically(out / "tables" / name, tables[key].to_csv(index=False))
    answer = Answer(tables, context)
    text = answer.text()
    iri = answer.iri
    lines = [
        "# Future Work 4: centripetal forces in curves against road crossfall",
        "",
        text,
        "",
        *_provenance(results, context),
        "",
        "## The balance speed",
        "",
        _explanation(tables, iri),
        "",
        f"`found_kmh`: where the seed-mean `pd_A4_p95` vanishes (IRI {iri:g} m/km here, every IRI"
        " in `tables/balance_speed.csv`); `found_sd_kmh`: the spread of each seed's root;"
        " `corrected_kmh`: with the level straight road's value subtracted; `static_root_kmh`:"
        " the static L/R load difference's root over the same speeds.",
        "",
    ]
    b = at(tables["balance"], iri=iri)
    if len(b):
        shown = b[
            [
                "model",
                "radius_m",
                "superelevation_pct",
                "balance_kmh",
                "found_kmh",
                "found_sd_kmh",
                "corrected_kmh",
                "static_root_kmh",
                "note",
            ]
        ]
        lines += [
            markdown_table(shown, "{:.4g}"),
            f"![balance speed]({balance_figure(tables['balance'], out)})",
            "",
        ]
    lines += [
        "## Static check: the L/R load difference at sqrt(g R e)",
        "",
        "From each FMU's static equilibrium at t = 0 on the curve at exactly sqrt(g R e)"
        " (rigid-body statics: no lateral specific force, equal left and right loads), and the"
        " sign at the grid's speeds below (inner path heavier) and above (outer path heavier).",
        "",
        markdown_table(tables["static_balance"], "{:.4g}")
        if len(tables["static_balance"])
        else "(no curve with e > 0)\n",
    ]
    for model in context["names"]:
        rows = at(cell_table, model=model, iri=iri)
        lines += [
            f"## {model}: L/R difference of p95 A4 [%], IRI {iri:g} m/km",
            "",
            "Seed mean ± spread; + = the inner (left) path carries more; 'rollover': beyond"
            " rollover, not driven.",
            "",
            _grid_table(rows, "pd_A4_p95", "pd_A4_p95_sd"),
            f"![L/R difference]({difference_figure(cell_table, model, iri, out)})",
            "",
        ]
    for model in context["names"]:
        rel = at(tables["relative"], model=model, iri=iri)
        lines += [
            f"## {model}: outer (right) path's p95 A4 over the straight road's, IRI {iri:g} m/km",
            "",
            "Same crossfall, speed and roads; the inner path's ratio is in"
            " `tables/relative_damage.csv` and the figure (dashed).",
            "",
            _grid_table(rel.assign(status=DRIVEN), "ratio_R", "ratio_R_sd", digits=2),
        ]
        if len(rel):
            figure = relative_damage_figure(tables["relative"], model, iri, out)
            lines += [f"![relative damage]({figure})", ""]
    grid_statics = statics[~statics.at_balance]
    refused = grid_statics[grid_statics.status == ROLLOVER]
    lines += [
        "## Beyond rollover",
        "",
        "A set-up is not driven where the FMU refuses its static equilibrium on the curve (a"
        " wheel's static load at or below 0 N: the vehicle would tip over standing, before any"
        " roughness). The static threshold, where the lightest wheel's load reaches 0 N (from"
        " two static states; the loads are linear in v^2/R):",
        "",
        markdown_table(tables["thresholds"], "{:.3g}"),
    ]
    if len(refused):
        summary = (
            refused.groupby(["model", "radius_m", "superelevation_pct"], sort=False)
            .speed_kmh.agg(lambda s: ", ".join(f"{v:g}" for v in sorted(s)))
            .reset_index()
            .rename(columns={"speed_kmh": "speeds beyond rollover [km/h]"})
        )
        lines += [markdown_table(summary, "{:g}")]
    else:
        lines += ["No set-up of the grid is beyond rollover.", ""]
    lifted = cell_table[(cell_table.status == DRIVEN) & (cell_table.liftoff_s > 0)]
    if len(lifted):
        lines += [
            f"{len(lifted)} driven cells have a wheel off the road part of the time (`liftoff_s`"
            " in `tables/cells.csv`): near the threshold the inner path carries almost nothing"
            " and `pd_A4_p95` approaches -200 %.",
            "",
        ]
    if len(failed):
        shown = failed.assign(
            message=[m[:160] + ("..." if len(m) > 160 else "") for m in failed.message]
        )
        lines += [
            "## Runs that rolled over or failed on the road",
            "",
            "Set-ups that stand statically but whose run did not end: near the threshold the"
            " inner wheels leave the rough road and the roll diverges (the FMU discards the step:"
            " the vehicle rolls over), or the criteria have no value. They are reported, not"
            " stored (a rerun tries them again) and left out of the seed means, which say how many"
            " seeds they lost; every message in `tables/failed_runs.csv`.",
            "",
            markdown_table(shown, "{:g}"),
        ]
    markdown = "\n".join(lines) + "\n"
    title = "Future Work 4: curves against crossfall"
    return {"report.md": markdown, "report.html": markdown_to_html(markdown, title)}, text
