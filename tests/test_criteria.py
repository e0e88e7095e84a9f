"""Damage criteria against their definitions (source Eqs. 2-5 and 35, and the power laws of
other exponents of Future Work 8) on synthetic traces."""

from __future__ import annotations

import numpy as np
import pytest

from harness.runs.criteria import (
    EXPONENTS,
    STATIC_A1_N,
    STATIC_A4_N4,
    align_to_stations,
    axle_groups,
    contact_stress_damage,
    criteria,
    dafc,
    group_criteria,
    per_wheel,
    percentage_difference,
    power_law_columns,
    power_law_criteria,
    static_aggregate,
    static_aggregates,
)
from harness.runs.run import COMMON_COLUMNS, RESULT_COLUMNS


def _traces(n=2000, dx=0.01, **constant):
    x = np.arange(n) * dx - 5.0
    return x, {t: np.full(n, constant.get(t, 30000.0)) for t in ("fl", "fr", "rl", "rr")}


TWO_AXLES = (0.0, 3.5)


def test_static_normalisers_are_the_published_static_loads():
    assert STATIC_A1_N == 30588 + 39029
    assert pytest.approx(30588.0**4 + 39029.0**4, rel=2e-3) == STATIC_A4_N4


def test_constant_forces_give_zero_dlc_and_exact_aggregates():
    x, forces = _traces(fl=30588.0, fr=30588.0, rl=39029.0, rr=39029.0)
    c = criteria(align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0)))
    assert c["dlc_fl"] == 0.0 and c["mean_rr"] == 39029.0
    for key in ("mean", "p95", "p99"):
        assert c[f"A1_L_{key}"] == pytest.approx(1.0)
        assert c[f"A4_R_{key}"] == pytest.approx((30588.0**4 + 39029.0**4) / 3.2e18)
        assert c[f"pd_A1_{key}"] == 0.0


def test_rear_trace_is_read_one_wheelbase_later():
    """A pulse under the front at station 2 m and under the rear at the same station meet."""
    x, forces = _traces()
    forces["fl"][np.argmin(np.abs(x - 2.0))] += 1000.0
    forces["rl"][np.argmin(np.abs(x - 5.5))] += 1000.0  # rear at 2 m when front at 5.5 m
    section = align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0))
    total = section.forces["fl"] + section.forces["rl"]
    assert section.stations_m[np.argmax(total)] == pytest.approx(2.0)
    assert total.max() == pytest.approx(62000.0)


def test_dlc_is_std_over_mean_and_eq35_is_relative_to_the_mean():
    x, forces = _traces()
    forces["fl"] = 30000.0 + 3000.0 * np.sin(np.arange(x.size))
    c = criteria(align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0)))
    keep = (x >= 0) & (x <= 10.0 + 1e-9)
    assert c["dlc_fl"] == pytest.approx(np.std(forces["fl"][keep]) / np.mean(forces["fl"][keep]))
    assert percentage_difference(110.0, 90.0) == pytest.approx(20.0)


def test_dafc_and_contact_stress_follow_eqs_4_and_5():
    a4 = np.array([1.0, 3.0]) * 1e18
    assert dafc(a4, static_a4=2e18) == pytest.approx(1.65 * 1e18 / 2e18 + 1)
    d = contact_stress_damage([np.array([2e4]), np.array([4e4])], 1, (0.05, 0.1))
    assert d[0] == pytest.approx(2e4 / 0.05 + 4e4 / 0.1)


def test_a_run_too_short_for_the_rear_axle_is_refused():
    x, forces = _traces(n=1200)
    with pytest.raises(ValueError, match="rear axle needs the road"):
        align_to_stations(forces, x, TWO_AXLES, (0.0, 5.0))


def test_the_vehicles_own_static_aggregate_is_half_axle_loads_to_the_power():
    """Both paths share it: sum over axles of (axle load / 2)^n, loads per wheel fl, fr, ..."""
    a1, a4 = static_aggregates([31000.0, 29000.0, 40000.0, 38000.0, 20000.0, 20000.0])
    assert a1 == 30000.0 + 39000.0 + 20000.0
    assert a4 == pytest.approx(30000.0**4 + 39000.0**4 + 20000.0**4, rel=1e-15)


def test_aggregates_of_n_axles_sum_every_axle_at_the_station_it_stands_on():
    """Three axles at 0, 3.5 and 4.8 m (not whole samples: interpolated). A pulse at station
    2 m under each axle adds up at 2 m only, and the absolute A1 there is the sum."""
    x = np.arange(3000) * 0.01 - 5.0
    labels = ("1l", "1r", "2l", "2r", "3l", "3r")
    forces = {t: np.full(x.size, 20000.0) for t in labels}
    for label, position in (("1l", 0.0), ("2l", 3.5), ("3l", 4.8)):
        k = int(np.argmin(np.abs(x - (2.0 + position))))
        forces[label][k] += 1000.0
    section = align_to_stations(forces, x, (0.0, 3.5, 4.8), (0.0, 10.0), labels)
    total = sum(section.side("L"))
    assert section.stations_m[np.argmax(total)] == pytest.approx(2.0)
    assert total.max() == pytest.approx(63000.0)
    values = criteria(section, static=(60000.0, 3 * 20000.0**4))
    assert values["A1_R_mean_N"] == pytest.approx(60000.0)
    assert values["A1_R_mean"] == pytest.approx(1.0)
    assert values["A4_R_p99"] == pytest.approx(1.0)
    assert values["static_A1_N"] == 60000.0
    assert set(f"mean_{t}" for t in labels) <= set(values)


def test_axle_groups_follow_the_96_inch_tandem_rule():
    """6x4 tractor-semitrailer: steer | tandem 1.37 m | tridem 1.31 m, 5.3 m apart."""
    positions = [0.0, 3.8, 5.17, 11.0, 12.31, 13.62]
    assert axle_groups(positions) == [[0], [1, 2], [3, 4, 5]]
    assert axle_groups([0.0, 3.5]) == [[0], [1]]
    assert axle_groups([0.0, 2.4384]) == [[0, 1]]
    assert axle_groups([0.0, 2.45]) == [[0], [1]]


def test_group_aggregates_sum_the_groups_axles_only():
    x = np.arange(3000) * 0.01 - 5.0
    labels = ("1l", "1r", "2l", "2r", "3l", "3r")
    forces = {t: np.full(x.size, 10000.0 * (1 + int(t[0]))) for t in labels}
    forces["3l"] = forces["3l"] * 1.1
    section = align_to_stations(forces, x, (0.0, 3.5, 4.8), (0.0, 10.0), labels)
    values = group_criteria(section, [[0], [1, 2]])
    assert values["A4_L_mean_g1_N4"] == pytest.approx(20000.0**4)
    assert values["A4_R_p95_g2_N4"] == pytest.approx(30000.0**4 + 40000.0**4)
    assert values["A4_L_p95_g2_N4"] == pytest.approx(30000.0**4 + 44000.0**4)
    assert values["pd_A4_mean_g1"] == 0.0
    assert values["pd_A4_p95_g2"] == pytest.approx(
        percentage_difference(30000.0**4 + 44000.0**4, 30000.0**4 + 40000.0**4)
    )


# ----- power laws of other exponents (Future Work 8) ------------------------------------------
def test_the_exponents_and_their_columns_come_from_one_list():
    assert EXPONENTS == (2, 4, 6, 8, 12)
    columns = power_law_columns(("fl", "fr", "rl", "rr"))
    assert columns[:4] == ["F2_L_mean", "F2_L_p95", "F2_R_mean", "F2_R_p95"]
    assert len(columns) == len(EXPONENTS) * (4 + 4 + 2)
    assert {"F12_R_p95", "F12_p95_rr", "pd_F12_mean", "pd_F8_p95"} <= set(columns)
    assert [c for c in columns if per_wheel(c)] == [
        f"F{n}_p95_{t}" for n in EXPONENTS for t in ("fl", "fr", "rl", "rr")
    ]


def test_power_law_columns_are_per_path_in_every_row_and_per_wheel_only_for_their_layout():
    """results.csv and the run store: F{n}_{L,R}_* and pd_F* are common to all vehicles,
    F{n}_p95_{label} is per wheel, like mean_ and dlc_."""
    assert {"F4_L_mean", "F12_R_p95", "pd_F6_p95"} <= set(COMMON_COLUMNS)
    assert not [c for c in COMMON_COLUMNS if c.startswith(("F4_p95_", "mean_", "dlc_"))]
    assert "F4_p95_fl" in RESULT_COLUMNS and "F4_p95_1l" not in RESULT_COLUMNS
    assert RESULT_COLUMNS.index("pd_A4_p99") < RESULT_COLUMNS.index("F2_L_mean")
    assert per_wheel("F2_p95_3r") and per_wheel("mean_1l")
    assert not per_wheel("F2_L_p95") and not per_wheel("pd_F2_p95")


def test_constant_forces_at_the_half_axle_loads_give_one_for_every_exponent():
    """The static loads differ left to right (31/29 and 40/38 kN): each wheel is normalised by
    its half-axle load, so forces at 30 and 39 kN give 1, and the paths do not differ."""
    x, forces = _traces(fl=30000.0, fr=30000.0, rl=39000.0, rr=39000.0)
    section = align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0))
    values = power_law_criteria(section, [31000.0, 29000.0, 40000.0, 38000.0])
    assert list(values) == power_law_columns(section.labels)
    for name, value in values.items():
        assert value == (0.0 if name.startswith("pd_") else pytest.approx(1.0, rel=1e-12)), name


def _two_level(n_samples=2000, high=2.0, half=30000.0):
    """fl at the half-axle load, and `high` times it on every 10th station of the section
    (x = 0, 0.1, .., 10 m: 101 of the 1001 stations); every other wheel at it."""
    x, forces = _traces(n=n_samples, fl=half, fr=half, rl=half, rr=half)
    index = np.arange(x.size)
    forces["fl"] = np.where((index - 500) % 10 == 0, high * half, half)
    return align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0))


def test_a_two_level_trace_gives_its_mean_and_p95_by_hand():
    """Left path: (F_fl^n + F_rl^n) / (2 * 30 kN^n) is 1 on 900 stations and (2^n + 1) / 2 on
    101: its mean is (900 + 101 (2^n + 1) / 2) / 1001; its p95 (np.percentile, linear, at rank
    0.95 * 1000 = 950 of the sorted 1001) is (2^n + 1) / 2, and fl's own F^n p95 is 2^n."""
    section = _two_level()
    assert section.stations_m.size == 1001
    values = power_law_criteria(section, [30000.0] * 4)
    for n in EXPONENTS:
        peak = (2.0**n + 1.0) / 2.0
        mean = (900.0 + 101.0 * peak) / 1001.0
        assert values[f"F{n}_L_mean"] == pytest.approx(mean, rel=1e-12)
        assert values[f"F{n}_L_p95"] == pytest.approx(peak, rel=1e-12)
        assert values[f"F{n}_R_mean"] == pytest.approx(1.0, rel=1e-12)
        assert values[f"F{n}_p95_fl"] == pytest.approx(2.0**n, rel=1e-12)
        assert values[f"F{n}_p95_rl"] == pytest.approx(1.0, rel=1e-12)
        assert values[f"pd_F{n}_mean"] == pytest.approx(100.0 * (mean - 1.0) / ((mean + 1) / 2))
        assert values[f"pd_F{n}_p95"] == pytest.approx(100.0 * (peak - 1.0) / ((peak + 1) / 2))


def test_f12_of_tyre_forces_of_40_kn_stays_finite():
    """(8e4 N)^12 is 7e58 N^12: finite in float64, and normalised to 2^12 whatever the scale."""
    section = _two_level(high=2.0, half=4.0e4)
    values = power_law_criteria(section, [4.0e4] * 4)
    assert all(np.isfinite(v) for v in values.values())
    assert values["F12_p95_fl"] == pytest.approx(4096.0, rel=1e-12)
    assert values["F12_L_p95"] == pytest.approx(4097.0 / 2.0, rel=1e-12)


def test_power_laws_are_normalised_by_the_vehicles_own_loads_under_either_normalisation():
    """F4 is A4 divided by the vehicle's own static A4: the same numbers as A4 under the
    vehicle's normalisation, and unchanged under the dissertation's."""
    x, forces = _traces()
    forces["fl"] = 30000.0 + 3000.0 * np.sin(np.arange(x.size))
    forces["rr"] = 38000.0 + 5000.0 * np.cos(0.3 * np.arange(x.size))
    section = align_to_stations(forces, x, TWO_AXLES, (0.0, 10.0))
    loads = [31000.0, 29000.0, 40000.0, 38000.0]
    own = criteria(section, static_aggregates(loads), loads)
    published = criteria(section, static_wheel_loads_n=loads)
    for key in ("mean", "p95"):
        for side in ("L", "R"):
            assert own[f"F4_{side}_{key}"] == pytest.approx(own[f"A4_{side}_{key}"], rel=1e-12)
            assert published[f"F4_{side}_{key}"] == own[f"F4_{side}_{key}"]
        assert own[f"pd_F4_{key}"] == pytest.approx(own[f"pd_A4_{key}"], rel=1e-9)
    assert published["A4_L_mean"] != pytest.approx(own["A4_L_mean"])
    assert "F4_L_mean" not in criteria(section)  # without static loads: no power-law columns
    half = np.array([30000.0, 39000.0])
    assert static_aggregate(loads, 6) == pytest.approx(np.sum(half**6), rel=1e-15)


def test_power_laws_of_n_axles_normalise_each_wheel_by_its_half_axle_load():
    """Three axles, static half loads 20, 30 and 40 kN; 1l carries 21 kN throughout, the rest
    their half-axle load: F{n}_p95_1l = 1.05^n, the left path (21^n + 30^n + 40^n) / (20^n +
    30^n + 40^n), the right path 1."""
    x = np.arange(3000) * 0.01 - 5.0
    labels = ("1l", "1r", "2l", "2r", "3l", "3r")
    half = {"1": 20000.0, "2": 30000.0, "3": 40000.0}
    forces = {t: np.full(x.size, half[t[0]]) for t in labels}
    forces["1l"] = np.full(x.size, 21000.0)
    section = align_to_stations(forces, x, (0.0, 3.5, 4.8), (0.0, 10.0), labels)
    loads = [21000.0, 19000.0, 30000.0, 30000.0, 41000.0, 39000.0]
    values = power_law_criteria(section, loads)
    assert set(values) == set(power_law_columns(labels)) and "F4_p95_fl" not in values
    for n in EXPONENTS:
        assert values[f"F{n}_p95_1l"] == pytest.approx(1.05**n, rel=1e-12)
        assert values[f"F{n}_p95_3l"] == pytest.approx(1.0, rel=1e-12)
        left = (21.0**n + 30.0**n + 40.0**n) / (20.0**n + 30.0**n + 40.0**n)
        assert values[f"F{n}_L_mean"] == pytest.approx(left, rel=1e-12)
        assert values[f"F{n}_L_p95"] == pytest.approx(left, rel=1e-12)
        assert values[f"F{n}_R_mean"] == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="4 static wheel loads for the 6 wheels"):
        power_law_criteria(section, loads[:4])
