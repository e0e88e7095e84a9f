"""Damage criteria against their definitions (source Eqs. 2-5 and 35) on synthetic traces."""

from __future__ import annotations

import numpy as np
import pytest

from harness.runs.criteria import (
    STATIC_A1_N,
    STATIC_A4_N4,
    align_to_stations,
    axle_groups,
    contact_stress_damage,
    criteria,
    dafc,
    group_criteria,
    percentage_difference,
    static_aggregates,
)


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
