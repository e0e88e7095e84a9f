"""The compare report's answer to Future Work 5 on hand-made tables: which cells a model answers,
is off or undecided in (report.answer), how the region is said (report.region) and the yes/no
sentence (report.future_work_5)."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from harness.model_compare.report import (
    DAMAGE,
    SPLIT,
    ModelValidation,
    answer,
    future_work_5,
    region,
)

IRIS, CROSSFALLS = (2.0, 8.0), (0.0, 2.0, 5.0)


def table(intervals) -> pd.DataFrame:
    """A comparison table of model m against base on 2 IRIs x 3 crossfalls; intervals(iri,
    crossfall) gives m's (low, high) on DAMAGE; SPLIT is always within 0.5 points."""
    rows = []
    for iri, crossfall in itertools.product(IRIS, CROSSFALLS):
        cell = {"variant": "base", "speed_kmh": 80.0, "iri": iri, "crossfall_pct": crossfall}
        low, high = intervals(iri, crossfall)
        for model, criterion, (lo, hi) in (
            ("m", DAMAGE, (low, high)),
            ("m", SPLIT, (-0.5, 0.5)),
            ("base", DAMAGE, (0.0, 0.0)),
            ("base", SPLIT, (0.0, 0.0)),
        ):
            rows.append(
                {"model": model, **cell, "criterion": criterion, "ci_low": lo, "ci_high": hi}
                | {"difference": (lo + hi) / 2, "unit": "points" if criterion == SPLIT else "%"}
                | {"differs": lo > 0 or hi < 0, "seeds": 10, "value": 1.0}
            )
    return pd.DataFrame(rows)


VALIDATION = {"m": ModelValidation(False, 132, 110, "-", "-")}


def test_a_model_inside_the_tolerance_everywhere_is_a_yes():
    t = table(lambda iri, c: (-1.0, 1.5))
    a = answer(t, "m", 2.0)
    assert a.answering == 6 and a.failing.empty and a.undecided.empty
    text = future_work_5(t, "base", VALIDATION, "six cells")
    assert "The answer: **yes**, for m (validation: 110 of 132 metrics over their limits)" in text


def test_off_where_the_whole_interval_is_beyond_and_undecided_where_it_straddles():
    """On IRI 8 the interval lies beyond 2 % at 5 % crossfall (off), straddles 2 % at 2 %
    (undecided); the rest answers."""
    intervals = {(8.0, 5.0): (-9.0, -4.0), (8.0, 2.0): (-3.0, -1.0)}
    t = table(lambda iri, c: intervals.get((iri, c), (-0.5, 0.5)))
    a = answer(t, "m", 2.0)
    assert a.answering == 4
    assert list(map(tuple, a.failing[["iri", "crossfall_pct"]].to_numpy())) == [(8.0, 5.0)]
    assert list(map(tuple, a.undecided[["iri", "crossfall_pct"]].to_numpy())) == [(8.0, 2.0)]
    text = future_work_5(t, "base", VALIDATION, "six cells")
    assert "**yes at IRI 2 m/km (3 of the 3 cells there) and 1 other cell, no at 1 cell**" in text
    assert "(undecided at 1 cell)" in text


def test_a_region_is_said_through_the_factor_that_holds_it():
    t = table(lambda iri, c: (-9.0, -4.0) if c > 0 else (-0.5, 0.5))
    a = answer(t, "m", 2.0)
    assert region(a.failing, t) == "crossfall 2, 5 % (4 of the 4 cells there)"
    everywhere = table(lambda iri, c: (-9.0, -4.0))
    off = answer(everywhere, "m", 2.0).failing
    assert region(off, everywhere) == "6 cells (base 80 km/h IRI 2 0 %; base 80 km/h IRI 2 2 %;" \
        " base 80 km/h IRI 2 5 % and 3 more)"  # fmt: skip
    assert "**no at 6 cells**" in future_work_5(everywhere, "base", VALIDATION, "six cells")
    assert region(off.iloc[:0], everywhere) == "no cell"


def test_with_one_seed_nothing_is_decided():
    """Without an interval no cell answers and none is off, whatever the point estimate."""
    t = table(lambda iri, c: (np.nan, np.nan))
    t["difference"] = 0.1
    a = answer(t, "m", 2.0)
    assert a.answering == 0 and a.failing.empty and len(a.undecided) == 6
    assert "**yes where decided** (undecided at 6 cells)" in future_work_5(t, "base", {}, "grid")


def test_the_worst_cell_is_named_with_its_interval():
    t = table(lambda iri, c: (-9.0, -4.0) if (iri, c) == (8.0, 5.0) else (-0.5, 0.5))
    worst = answer(t, "m", 2.0).worst[DAMAGE]
    assert (worst.iri, worst.crossfall_pct, worst.difference) == (8.0, 5.0, -6.5)
