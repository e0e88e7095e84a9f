"""comparison.csv's statistics: each model's per-seed difference from the baseline on the same
road seed, its 95 % paired-t interval, and what the table calls a difference."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from harness.model_compare.table import (
    CELL,
    COLUMNS,
    CRITERIA,
    compared_criteria,
    comparison_table,
    spread_known,
    two_significant,
)
from harness.runs.criteria import EXPONENTS

#: Student's t, 97.5 % quantile, from a printed table (2 and 9 degrees of freedom).
T_2, T_9 = 4.302653, 2.262157


def synthetic(
    values: dict[str, list[float]], criterion: str = "A4_L_p95", **cell: object
) -> pd.DataFrame:
    """Results of models on one cell, one value per seed for criterion (others constant)."""
    where = {"variant": "base", "speed_kmh": 80.0, "iri": 2.0, "crossfall_pct": 5.0, **cell}
    rows = []
    for model, per_seed in values.items():
        for seed, value in enumerate(per_seed):
            row = {"model": model, **where}
            row.update({c: 1.0 for c in CRITERIA}, seed=seed)
            row[criterion] = value
            rows.append(row)
    return pd.DataFrame(rows)


def row_of(table: pd.DataFrame, model: str, criterion: str = "A4_L_p95") -> pd.Series:
    rows = table[(table.model == model) & (table.criterion == criterion)]
    assert len(rows) == 1
    return rows.iloc[0]


# ----- the interval ---------------------------------------------------------------------------
def _interval_of(differences: list[float], criterion: str = "pd_A4_p95") -> pd.Series:
    """comparison_table's row for a model whose per-seed difference from the baseline is each
    of differences (a pd_ criterion: the differences are in points, value minus baseline)."""
    base = [50.0 + 3.0 * k for k in range(len(differences))]  # roads differ from each other
    results = synthetic(
        {"m": [b + d for b, d in zip(base, differences)], "base": base}, criterion=criterion
    )
    return row_of(comparison_table(results, baseline="base"), "m", criterion)


def test_the_paired_interval_is_mean_plus_minus_t_times_the_standard_error():
    """n = 3: d = 1, 2, 3, mean 2, s = 1: 2 +- 4.302653 / sqrt(3). n = 10: mean 0.25, the
    squares of the deviations sum to 0.425, s = sqrt(0.425 / 9): 0.25 +- 2.262157 s / sqrt(10)."""
    row = _interval_of([1.0, 2.0, 3.0])
    assert row.difference == pytest.approx(2.0)
    assert row.ci_low == pytest.approx(2.0 - T_2 / math.sqrt(3), rel=1e-6)
    assert row.ci_high == pytest.approx(2.0 + T_2 / math.sqrt(3), rel=1e-6)
    assert row.seeds == 3 and not row.differs and row.verdict == "within 4.5 points"
    row = _interval_of([0.3, -0.1, 0.5, 0.2, 0.4, 0.0, 0.6, 0.1, 0.3, 0.2])
    half = T_9 * math.sqrt(0.425 / 9) / math.sqrt(10)
    assert row.difference == pytest.approx(0.25)
    assert (row.ci_low, row.ci_high) == (
        pytest.approx(0.25 - half, rel=1e-6),
        pytest.approx(0.25 + half, rel=1e-6),
    )
    assert row.ci_low > 0  # this one excludes 0


def test_identical_differences_have_a_zero_width_interval_and_one_seed_none():
    row = _interval_of([1.5, 1.5, 1.5])
    assert (row.ci_low, row.ci_high) == (pytest.approx(1.5), pytest.approx(1.5))
    row = _interval_of([0.7])
    assert row.difference == pytest.approx(0.7) and math.isnan(row.ci_low)
    assert row.verdict == "untested (one seed)" and pd.isna(row.differs)


def test_a_pair_without_a_relative_difference_leaves_the_row_undefined():
    """A baseline of 0 on one road has no relative difference: the interval is not computed on
    the other seeds as if they were all (n would be wrong), and the verdict says why."""
    results = synthetic({"m": [1.0, 1.1, 1.2, 1.3], "base": [0.0, 1.0, 1.1, 1.2]})
    row = row_of(comparison_table(results, baseline="base"), "m")
    assert math.isnan(row.ci_low) and pd.isna(row.differs)
    assert row.verdict == "undefined (a baseline value is 0 or missing)"


def test_bounds_are_said_to_two_significant_figures():
    assert [two_significant(x) for x in (0.3849, 4.34, 12.3, 123.0, 0.0012345, 9.96, 0.0)] == [
        "0.38",
        "4.3",
        "12",
        "120",
        "0.0012",
        "10",
        "0",
    ]


# ----- the table ------------------------------------------------------------------------------
def test_a_constant_relative_gap_differs_with_a_zero_width_interval():
    """10 % above the baseline on every seed: d = 10, 10, 10 %; the baseline itself is not a
    difference."""
    results = synthetic({"far": [2.2, 2.42, 2.31], "base": [2.0, 2.2, 2.1]})
    table = comparison_table(results, baseline="base")
    assert list(table.columns) == COLUMNS
    assert not {"significant", "spread_in_unit"} & set(table.columns)
    far = row_of(table, "far")
    assert far.difference == pytest.approx(10.0, rel=1e-9) and far.unit == "%"
    assert (far.ci_low, far.ci_high) == (pytest.approx(10.0), pytest.approx(10.0))
    assert far.differs and far.verdict == "differs at 95 %"
    assert far.value == pytest.approx(np.mean([2.2, 2.42, 2.31]))
    assert far.seed_spread == pytest.approx(np.std([2.2, 2.42, 2.31], ddof=1))
    assert far.baseline == pytest.approx(2.1) and far.seeds == 3
    base = row_of(table, "base")
    assert base.difference == 0.0 and not base.differs and base.verdict == "baseline"
    assert table.differs.dtype == "boolean" and spread_known(table)


def test_a_small_gap_of_one_sign_differs_although_the_roads_spread_more():
    """The roads move both models by +-15 %; the model stays 0.9-1.2 % above the baseline on
    each. Pairing removes the road-to-road spread: the gap differs, where the old yardstick
    (|difference| against the larger seed spread) called it insignificant."""
    base = [2.0, 2.6, 1.7]
    gaps = [1.0, 1.2, 0.9]  # % on each seed
    model = [b * (1 + g / 100) for b, g in zip(base, gaps)]
    row = row_of(comparison_table(synthetic({"model": model, "base": base}), "base"), "model")
    half = T_2 * np.std(gaps, ddof=1) / math.sqrt(3)
    assert row.difference == pytest.approx(np.mean(gaps), rel=1e-9)
    assert row.ci_low == pytest.approx(np.mean(gaps) - half, rel=1e-6)
    assert row.ci_high == pytest.approx(np.mean(gaps) + half, rel=1e-6)
    assert row.differs and row.verdict == "differs at 95 %"
    spread_pct = 100 * row.seed_spread / row.baseline
    assert spread_pct > 10 * abs(row.difference)  # the old rule: not significant


def test_a_large_mean_gap_whose_sign_changes_from_road_to_road_does_not_differ():
    """d = +30, -13.6, +19.0 %: a mean gap of 11.8 %, but the interval holds 0; the verdict
    bounds the gap by the interval's larger end."""
    base, model = [2.0, 2.2, 2.1], [2.6, 1.9, 2.5]
    d = [100 * (m - b) / b for m, b in zip(model, base)]
    row = row_of(comparison_table(synthetic({"model": model, "base": base}), "base"), "model")
    half = T_2 * np.std(d, ddof=1) / math.sqrt(3)
    assert row.difference == pytest.approx(np.mean(d)) and row.difference > 10
    assert row.ci_low == pytest.approx(np.mean(d) - half, rel=1e-6) and row.ci_low < 0
    assert not row.differs  # False, not NA: bool(NA) would raise
    bound = max(abs(np.mean(d) - half), abs(np.mean(d) + half))
    assert row.verdict == f"within {two_significant(bound)} %"
    assert row.verdict == "within 68 %"  # 11.8 +- 56.4: -44.6 to 68.2 %


def test_left_right_differences_are_compared_in_points():
    """pd_* are in % already: d = value - baseline in points, on each seed."""
    results = synthetic({"model": [51.0, 53.0], "base": [50.0, 52.0]}, criterion="pd_A4_p95")
    row = row_of(comparison_table(results, baseline="base"), "model", "pd_A4_p95")
    assert row.difference == pytest.approx(1.0) and row.unit == "points"
    assert (row.ci_low, row.ci_high) == (pytest.approx(1.0), pytest.approx(1.0))
    assert row.differs and row.verdict == "differs at 95 %"
    results = synthetic({"m": [51.0, 52.5, 49.0], "base": [50.0, 52.0, 50.0]}, "pd_A4_p95")
    row = row_of(comparison_table(results, baseline="base"), "m", "pd_A4_p95")
    d = [1.0, 0.5, -1.0]
    half = T_2 * np.std(d, ddof=1) / math.sqrt(3)
    assert row.difference == pytest.approx(np.mean(d))
    assert row.ci_high == pytest.approx(np.mean(d) + half, rel=1e-6)
    assert not row.differs and row.verdict == "within 2.8 points"


def test_with_one_seed_nothing_is_tested():
    """One seed: no spread, no interval; `differs` NA (empty in the CSV, not False as if
    tested) and the verdict says so; the baseline is still the baseline."""
    rows = []
    for model, gaps in (("model", (1.01, 1.10)), ("base", (1.0, 1.0))):
        for crossfall, gap in zip((0.0, 2.0), gaps):
            rows.append(synthetic({model: [2.0 * gap]}, crossfall_pct=crossfall))
    table = comparison_table(pd.concat(rows, ignore_index=True), baseline="base")
    model, base = table[table.model == "model"], table[table.model == "base"]
    assert model.differs.isna().all() and (model.verdict == "untested (one seed)").all()
    assert model.ci_low.isna().all() and model.ci_high.isna().all()
    assert table.seed_spread.isna().all() and not spread_known(table)
    gap = model[model.criterion == "A4_L_p95"].set_index("crossfall_pct").difference
    assert gap.to_dict() == {0.0: pytest.approx(1.0), 2.0: pytest.approx(10.0)}
    assert (~base.differs).all() and (base.verdict == "baseline").all()
    written = pd.read_csv(pd.io.common.StringIO(table.to_csv(index=False)), keep_default_na=False)
    assert (written[written.model == "model"].differs == "").all()


def test_each_variant_is_a_cell_of_its_own():
    """The compare grid's variants (suspension, CoG) pair with the baseline's same variant."""
    results = pd.concat(
        [
            synthetic({"model": [2.2, 2.4], "base": [2.0, 2.0]}, variant="base"),
            synthetic({"model": [1.0, 1.0], "base": [1.0, 1.0]}, variant="soft"),
        ],
        ignore_index=True,
    )
    assert CELL == ["variant", "speed_kmh", "iri", "crossfall_pct"]
    table = comparison_table(results, baseline="base")
    rows = table[(table.model == "model") & (table.criterion == "A4_L_p95")].set_index("variant")
    assert rows.difference.to_dict() == {"base": pytest.approx(15.0), "soft": 0.0}


# ----- what is compared -----------------------------------------------------------------------
def test_the_power_law_criteria_are_compared_per_path_and_per_wheel_for_one_layout():
    assert CRITERIA.index("A4_R_p95_N4") < CRITERIA.index("F2_L_mean")
    for n in EXPONENTS:
        assert {f"F{n}_L_mean", f"F{n}_R_p95", f"pd_F{n}_p95", f"F{n}_p95_rr"} <= set(CRITERIA)
    same = synthetic({"model": [1.0, 1.0], "base": [1.0, 1.0]}).assign(axles=2)
    assert compared_criteria(same) == CRITERIA
    table = comparison_table(same, "base")
    assert len(table) == 2 * len(CRITERIA)


def test_vehicles_of_other_layouts_compare_the_power_laws_per_path_only():
    """A semitrailer's F4_p95_1l and a truck's F4_p95_fl are other wheels: neither is compared,
    as mean_ and dlc_ are not."""
    truck = synthetic({"truck": [1.0, 1.1]}).assign(axles=2, axle_groups="1|2")
    trailer = synthetic({"trailer": [1.2, 1.3]}).assign(axles=6, axle_groups="1|2-3|4-6")
    trailer = trailer.drop(columns=[c for c in trailer if c.endswith(("_fl", "_rr"))])
    trailer = trailer.assign(F4_p95_1l=1.0, mean_1l=1.0)
    criteria = compared_criteria(pd.concat([truck, trailer], ignore_index=True))
    assert {"F12_L_mean", "pd_F2_mean", "A4_L_p95", "A4_L_p95_N4"} <= set(criteria)
    assert not [c for c in criteria if c.startswith(("mean_", "dlc_", "F4_p95_", "F12_p95_"))]
