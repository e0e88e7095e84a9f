"""The first paragraph of the curve study's report: the answer to Future Work 4 in numbers,
each sentence from this run's tables (never fixed numbers), skipped where the grid lacks what
it speaks of, so that it is true for whatever grid was run."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..model_compare.report import nearest_level
from .analysis import CELL, DRIVEN, ROLLOVER

#: The roughness the answer speaks of (the nearest the grid has): the dissertation's middle road.
HEADLINE_IRI = 2.0


def at(table: pd.DataFrame, **where) -> pd.DataFrame:
    """The rows of table whose columns equal the values given (inf equals inf: the straight)."""
    mask = np.ones(len(table), dtype=bool)
    for column, value in where.items():
        mask &= (table[column] == value).to_numpy()
    return table[mask]


def one(table: pd.DataFrame, **where) -> pd.Series | None:
    """The first row at(table, **where), or None."""
    rows = at(table, **where)
    return rows.iloc[0] if len(rows) else None


def _pct(ratio: float) -> str:
    """A ratio to the straight road in words: '35 % above', '60 % below', '13.2 times'."""
    if ratio >= 2.0:
        return f"{ratio:.1f} times that of"
    change = 100.0 * (ratio - 1.0)
    return f"{abs(change):.0f} % {'above' if change >= 0 else 'below'}"


def headline_curve(balances: pd.DataFrame, speeds: list[float]) -> pd.Series | None:
    """The curve the answer speaks of: of those whose L/R difference vanishes inside the speeds
    driven, the steepest superelevation, then the balance speed nearest the middle speed; else
    the steepest superelevation and the tightest curve."""
    if balances.empty:
        return None
    middle = float(np.median(speeds))
    found = balances[np.isfinite(balances.found_kmh)]
    pool = found if len(found) else balances
    pool = pool[pool.superelevation_pct == pool.superelevation_pct.max()]
    order = (pool.balance_kmh - middle).abs() if len(found) else pool.radius_m
    return pool.loc[order.idxmin()]


class Answer:
    """The first paragraph's sentences, each from the tables, skipped where the grid lacks it."""

    def __init__(self, tables: dict[str, pd.DataFrame], context: dict) -> None:
        self.t, self.context = tables, context
        self.vehicle = context["names"][0]
        self.iri = nearest_level(tables["cells"].iri, HEADLINE_IRI)
        rows = at(tables["balance"], model=self.vehicle, iri=self.iri)
        self.curve = headline_curve(rows, context["grid"]["speeds"])

    def _cell(self, **where) -> pd.Series | None:
        return one(self.t["cells"], model=self.vehicle, iri=self.iri, status=DRIVEN, **where)

    def _fastest(self, model: str, radius: float, e: float) -> pd.Series | None:
        rows = at(self.t["cells"], model=model, iri=self.iri, status=DRIVEN, radius_m=radius)
        rows = rows[rows.superelevation_pct == e]
        return rows.loc[rows.speed_kmh.idxmax()] if len(rows) else None

    def opening(self) -> str:
        start = (
            "**Future Work 4** asks whether the centripetal forces in curves offset the wheel-path"
            " load difference that high road crossfall causes."
        )
        c = self.curve
        if c is None:
            return start + " This grid has no curve with a road tilted into it (e > 0)."
        where = (
            f" For {self.vehicle} on IRI {self.iri:g} m/km, on a left curve of radius"
            f" {c.radius_m:g} m with superelevation {c.superelevation_pct:g} %, the L/R"
            " difference of the p95 fourth-power aggregate force (`pd_A4_p95`, + = the inner,"
            " low path ahead)"
        )
        fast = self._fastest(self.vehicle, c.radius_m, c.superelevation_pct)
        if not math.isfinite(c.found_kmh):
            text = f"{start}{where}"
            straight = (
                self._cell(
                    radius_m=math.inf,
                    superelevation_pct=c.superelevation_pct,
                    speed_kmh=fast.speed_kmh,
                )
                if fast is not None
                else None
            )
            if straight is not None:
                text += (
                    f" is {fast.pd_A4_p95:+.1f} % at {fast.speed_kmh:g} km/h against"
                    f" {straight.pd_A4_p95:+.1f} % on the straight road of the same crossfall, and"
                )
            return (
                f"{text} vanishes {c.note} ({c.speeds_driven} km/h driven; the balance speed"
                f" sqrt(g R e) is {c.balance_kmh:.1f} km/h)."
            )
        speeds = at(self.t["cells"], model=self.vehicle, iri=self.iri, status=DRIVEN)
        near = nearest_level(speeds.speed_kmh, c.balance_kmh)
        straight = self._cell(
            radius_m=math.inf, superelevation_pct=c.superelevation_pct, speed_kmh=near
        )
        reverses = fast is not None and fast.speed_kmh > c.found_kmh
        text = start + " On a road tilted into the curve they offset it"
        text += ", and reverse it beyond a speed." if reverses else "."
        text += where
        if straight is not None:
            text += (
                f" falls from {straight.pd_A4_p95:+.1f} % on the straight road of the same"
                f" crossfall (at {near:g} km/h)"
            )
        text += (
            f" to 0 at {c.found_kmh:.1f} km/h, against the balance speed sqrt(g R e) ="
            f" {c.balance_kmh:.1f} km/h"
        )
        if reverses:
            text += (
                f", and reverses beyond it, to {fast.pd_A4_p95:+.1f} % at {fast.speed_kmh:g}"
                " km/h (the outer path ahead)"
            )
        return text + "."

    def adverse(self) -> str:
        levels = sorted(self.t["cells"].superelevation_pct.unique())
        if not levels or levels[0] >= 0:
            return ""
        e = levels[0]
        radius = self.curve.radius_m if self.curve is not None else None
        curve = self._fastest(self.vehicle, radius, e) if radius is not None else None
        if curve is None:
            driven = at(self.t["cells"], model=self.vehicle, iri=self.iri, status=DRIVEN)
            driven = driven[np.isfinite(driven.radius_m) & (driven.superelevation_pct == e)]
            if driven.empty:
                return ""
            curve = driven.loc[driven.pd_A4_p95.abs().idxmax()]
        straight = self._cell(radius_m=math.inf, superelevation_pct=e, speed_kmh=curve.speed_kmh)
        if straight is None:
            return ""
        adds = np.sign(curve.pd_A4_p95) == np.sign(straight.pd_A4_p95) and abs(
            curve.pd_A4_p95
        ) > abs(straight.pd_A4_p95)
        verb = "adds to it" if adds else "does not add to it"
        return (
            f"On adverse crossfall ({e:g} %, the road tilted away from the centre) the curve"
            f" {verb}: the difference, {straight.pd_A4_p95:+.1f} % on the straight road (the"
            f" outer, right path low), is {curve.pd_A4_p95:+.1f} % at {curve.radius_m:g} m and"
            f" {curve.speed_kmh:g} km/h."
        )

    def outer_path(self) -> str:
        relative = at(self.t["relative"], model=self.vehicle, iri=self.iri)
        if relative.empty:
            return ""
        text = ""
        c = self.curve
        fast = (
            self._fastest(self.vehicle, c.radius_m, c.superelevation_pct) if c is not None else None
        )
        if fast is not None:
            row = one(
                relative,
                radius_m=c.radius_m,
                superelevation_pct=c.superelevation_pct,
                speed_kmh=fast.speed_kmh,
            )
            if row is not None:
                text += (
                    f"On that curve at {fast.speed_kmh:g} km/h the outer (right) path's p95 A4 is"
                    f" {_pct(row.ratio_R)} the straight road of the same crossfall, the inner"
                    f" path's {_pct(row.ratio_L)} it; "
                )
        top = relative.loc[relative.ratio_R.idxmax()]
        text += (
            f"the outer path's largest rise on the grid is to {top.ratio_R:.2f} times the straight"
            f" road's ({top.radius_m:g} m, {top.superelevation_pct:g} %, {top.speed_kmh:g} km/h)."
        )
        return text[0].upper() + text[1:]

    def balance_check(self) -> str:
        b = self.t["balance"]
        if b.empty:
            return ""
        lo, hi = (float(f(self.context["grid"]["speeds"])) for f in (min, max))
        inside = b[(b.balance_kmh >= lo) & (b.balance_kmh <= hi)]
        found = inside[np.isfinite(inside.found_kmh)]
        text = ""
        if len(inside):
            off = found.found_minus_balance_kmh.abs()
            text = (
                f"Of the {len(inside)} curve{'s' if len(inside) > 1 else ''} (vehicles, radii,"
                f" superelevations, IRIs) whose sqrt(g R e) lies within {lo:g}-{hi:g} km/h,"
                f" {len(found)} ha{'ve' if len(found) != 1 else 's'} the L/R difference vanish"
                " among the speeds driven"
            )
            if len(found):
                corrected = (found.corrected_kmh - found.balance_kmh).abs()
                text += (
                    f", at most {off.max():.1f} km/h from it (mean"
                    f" {found.found_minus_balance_kmh.mean():+.1f})"
                )
                if corrected.notna().any():
                    text += (
                        f", at most {corrected.max():.1f} km/h once the level straight road's own"
                        " L/R difference (the two tracks' roughness) is subtracted"
                    )
            text += ". "
        statics = self.t["static_balance"]
        standing = statics[statics.status == "stands"]
        if len(standing):
            worst = float(standing.dF_over_weight.abs().max())
            to = "exactly (0 N)" if worst == 0.0 else f"to {worst:.1e} of the weight"
            signs = standing.outer_heavier_above.all() and standing.inner_heavier_below.all()
            curves = "the curve" if len(standing) == 1 else f"all {len(standing)} curves"
            text += (
                "The static L/R load difference from the FMUs' t = 0 outputs vanishes at sqrt(g R"
                f" e) {to} on {curves}, the inner path heavier below it and the outer above"
                f"{'' if signs else ' (not at every speed: tables)'}."
            )
        return text

    def others(self) -> str:
        c = self.curve
        if c is None:
            return ""
        sentences = []
        for model in self.context["names"][1:]:
            row = one(
                self.t["balance"],
                model=model,
                iri=self.iri,
                radius_m=c.radius_m,
                superelevation_pct=c.superelevation_pct,
            )
            if row is None:
                continue
            fast = self._fastest(model, c.radius_m, c.superelevation_pct)
            ratio = (
                one(
                    self.t["relative"],
                    model=model,
                    iri=self.iri,
                    radius_m=c.radius_m,
                    superelevation_pct=c.superelevation_pct,
                    speed_kmh=fast.speed_kmh,
                )
                if fast is not None
                else None
            )
            zero = f"at {row.found_kmh:.1f} km/h" if math.isfinite(row.found_kmh) else f"{row.note}"
            text = f"{model} on the same curve: the L/R difference vanishes {zero}"
            if ratio is not None:
                text += (
                    f", its outer path's p95 A4 at {fast.speed_kmh:g} km/h is"
                    f" {_pct(ratio.ratio_R)} the straight road"
                )
            sentences.append(text + ".")
        return " ".join(sentences)

    def rollover(self) -> str:
        statics = self.t["statics"]
        grid = statics[~statics.at_balance]
        refused = grid[grid.status == ROLLOVER]
        limits = self.t["thresholds"].groupby("model", sort=False).net_lateral_g
        span = "; ".join(
            f"{low:.2f}-{high:.2f} g for {m}"
            if f"{low:.2f}" != f"{high:.2f}"
            else f"{low:.2f} g for {m}"
            for m, (low, high) in limits.agg(["min", "max"]).iterrows()
        )
        text = (
            f"{len(refused)} of {len(grid)} set-ups (vehicle, radius, superelevation, speed) are"
            " beyond rollover and were not driven: the FMU refuses a static equilibrium with a"
            " wheel at or below 0 N, which the net lateral acceleration v^2/R - g e reaches at"
            f" {span} (the static rollover threshold)."
        )
        failed = self.t["failed"]
        rolled = failed[failed.status.str.startswith("rolled over")] if len(failed) else failed
        if len(rolled):
            where = ", ".join(
                f"{r.model} {r.radius_m:g} m, {r.superelevation_pct:g} %, {r.speed_kmh:g} km/h,"
                f" IRI {r.iri:g}"
                for r in rolled.drop_duplicates(CELL).head(3).itertuples()
            )
            text += (
                f" {len(rolled)} run{'s' if len(rolled) > 1 else ''} that stood statically rolled"
                f" over on the rough road (the inner wheels left it and the FMU's roll diverged;"
                f" {where}{' ...' if len(rolled.drop_duplicates(CELL)) > 3 else ''}): reported,"
                " not averaged."
            )
        return text

    def scope(self) -> str:
        seeds = self.context["grid"]["seeds"]
        return (
            f"Left curves only (a right curve is the mirror image); means over {len(seeds)} road"
            f" seed{'s' if len(seeds) > 1 else ''} of {self.context['length_m']:g} m test"
            " sections, the seed spread beside each value in the tables."
        )

    def text(self) -> str:
        parts = [
            self.opening(),
            self.adverse(),
            self.outer_path(),
            self.balance_check(),
            self.others(),
            self.rollover(),
            self.scope(),
        ]
        return " ".join(p.strip() for p in parts if p.strip())
