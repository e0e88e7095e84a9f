"""Static loads of Truck9DoF against the dissertation's Tables E.1-E.3 and against statics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import SPEED_80, STEP_80, appendix_e, flat_road
from truck9dof_lib.equations import TruckEquations
from truck9dof_lib.parameters import DEFAULTS

CROSSFALLS_PCT = (0, 1, 2, 3, 4, 5)


@pytest.fixture(scope="module")
def flat_runs(truck_runner):
    """1 s on a smooth road (roughness zero) at each crossfall, 80 km/h."""
    left, right = flat_road(1.0)
    return {
        cf: truck_runner.run(left, right, STEP_80, {"speed": SPEED_80, "crossfall": cf / 100})
        for cf in CROSSFALLS_PCT
    }


@pytest.mark.parametrize("crossfall_pct", CROSSFALLS_PCT)
def test_mean_tyre_forces_match_tables_e1_e2(flat_runs, crossfall_pct):
    """Published mean forces at the smoothest road (IRI 0.5), every speed: within 0.3 %."""
    result = flat_runs[crossfall_pct]
    for table, tyres in (("E.1", ("fl", "fr")), ("E.2", ("rl", "rr"))):
        published = appendix_e(table)
        rows = published[(published.crossfall_pct == crossfall_pct) & (published.iri == 0.5)]
        assert len(rows) >= 6, "transcribed table lost its rows"
        for group, tyre in zip(sorted(rows.group.unique()), tyres):
            ours = result.outputs[f"Fz_{tyre}"].mean()
            for value in rows[rows.group == group].value:
                assert ours == pytest.approx(value, rel=3e-3), (table, group, crossfall_pct)


@pytest.mark.parametrize("crossfall_pct", CROSSFALLS_PCT[1:])
def test_left_right_difference_matches_table_e3(flat_runs, crossfall_pct):
    """Eq. 35 percentage difference of the mean forces against Table E.3 at IRI 0.5.

    Within 0.1 points of the median over the five speeds, and 0.3 points of every speed (the
    published 120 km/h rear value carries a dynamic offset of 0.2-0.3 points).
    """
    out = flat_runs[crossfall_pct].outputs
    published = appendix_e("E.3")
    rows = published[(published.crossfall_pct == crossfall_pct) & (published.iri == 0.5)]
    for axle, (left, right) in (("front", ("fl", "fr")), ("rear", ("rl", "rr"))):
        fl, fr = out[f"Fz_{left}"].mean(), out[f"Fz_{right}"].mean()
        ours = 100 * (fl - fr) / ((fl + fr) / 2)
        values = rows[rows.group == axle].value
        assert ours == pytest.approx(values.median(), abs=0.1), (axle, crossfall_pct)
        for value in values:
            assert ours == pytest.approx(value, abs=0.3), (axle, crossfall_pct)


def test_issue_example_at_two_percent(flat_runs):
    out = flat_runs[2].outputs
    assert out["Fz_fl"][-1] == pytest.approx(32050, rel=3e-3)
    assert out["Fz_fr"][-1] == pytest.approx(29125, rel=3e-3)
    assert out["Fz_rl"][-1] == pytest.approx(41540, rel=3e-3)
    assert out["Fz_rr"][-1] == pytest.approx(36516, rel=3e-3)


@pytest.mark.parametrize("crossfall_pct", CROSSFALLS_PCT)
def test_tyres_carry_the_weight_on_the_tilted_road(flat_runs, crossfall_pct):
    """Normal forces sum to W cos(psi) and lateral forces to -W sin(psi), to round-off."""
    out = flat_runs[crossfall_pct].outputs
    psi = math.atan(crossfall_pct / 100)
    weight = (DEFAULTS["m_s"] + DEFAULTS["m_uf"] + DEFAULTS["m_ur"]) * DEFAULTS["g"]
    normal = sum(out[f"Fz_{t}"][-1] for t in ("fl", "fr", "rl", "rr"))
    lateral = out["Fy_f"][-1] + out["Fy_r"][-1]
    assert normal == pytest.approx(weight * math.cos(psi), rel=1e-9)
    assert lateral == pytest.approx(-weight * math.sin(psi), rel=1e-9, abs=1e-6)


def _rigid_tyre_values(**overrides) -> dict[str, float]:
    return {**DEFAULTS, "k_t_f": 1e13, "k_t_r": 1e13, **overrides}


def _suspension_roll_stiffness(v) -> float:
    return sum(2 * v[f"k_{s}"] * (v[f"spring_track_{s}"] / 2) ** 2 for s in "fr")


def test_body_roll_on_crossfall_matches_closed_form():
    """Rigid tyres: roll = -m g h' sin(psi) / (K_roll - m g h'), the inverted-pendulum result."""
    v = _rigid_tyre_values(crossfall=0.05)
    eq = TruckEquations(v)
    roll = eq.static_state(np.zeros(4))[2]
    overturning = v["m_s"] * v["g"] * (v["h_s"] - v["h_rc_f"])
    expected = (
        -overturning * math.sin(math.atan(0.05)) / (_suspension_roll_stiffness(v) - overturning)
    )
    assert roll == pytest.approx(expected, rel=2e-3)


def test_eccentric_load_roll_matches_closed_form():
    """Rigid tyres: a CoG e to the left rolls the body by -e m g / (K_roll - m g h')."""
    v = _rigid_tyre_values(eccentricity=0.3)
    roll = TruckEquations(v).static_state(np.zeros(4))[2]
    overturning = v["m_s"] * v["g"] * (v["h_s"] - v["h_rc_f"])
    expected = -0.3 * v["m_s"] * v["g"] / (_suspension_roll_stiffness(v) - overturning)
    assert roll == pytest.approx(expected, rel=1e-6)


def test_anti_roll_bars_reduce_body_roll():
    v = {**DEFAULTS, "crossfall": 0.05}
    soft = TruckEquations(v).static_state(np.zeros(4))[2]
    stiff = TruckEquations({**v, "k_arb_f": 3e3 * 180 / math.pi, "k_arb_r": 5e3 * 180 / math.pi})
    assert abs(stiff.static_state(np.zeros(4))[2]) < 0.8 * abs(soft)


def test_raising_the_whole_road_moves_the_truck_rigidly():
    """A constant 10 mm under every wheel lifts every body 10 mm and changes no force."""
    eq = TruckEquations({**DEFAULTS, "crossfall": 0.03})
    level = eq.static_state(np.zeros(4))
    raised = eq.static_state(np.full(4, 0.01))
    for i in (0, 3, 5):  # z_s, z_uf, z_ur
        assert raised[i] - level[i] == pytest.approx(0.01, abs=1e-12)
    forces = eq.Cz @ raised + eq.Dz @ np.full(4, 0.01) - eq.Cz @ level
    assert np.allclose(forces, 0.0, atol=1e-6)


def test_cornering_coefficient_fits_table_b1():
    """C_c default equals the least-squares slope of all of Table B.1 (N per N per rad)."""
    import pandas as pd
    from conftest import ROOT

    table = pd.read_csv(ROOT / "reference_data" / "table_b1.csv")
    x = table.load_n * np.radians(table.slip_deg)
    slope = float((x * table.lateral_n).sum() / (x * x).sum())
    assert DEFAULTS["C_c"] == pytest.approx(slope, rel=2e-3)
    assert math.degrees(1) ** -1 * DEFAULTS["C_c"] == pytest.approx(0.150, abs=1e-3)
