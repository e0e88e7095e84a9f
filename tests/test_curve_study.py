"""`harness curve-study` (Future Work 4): its answers against rigid-body statics and the
definitions, recomputed from its own results.csv, and its refusals.

Physics the tests hold the study to: on a left curve of radius R with superelevation e the
lateral specific force vanishes at v^2 = g R e, so there the static left/right loads are equal;
the wheel loads' sum is the weight times the normal specific force, cos(psi) + (v^2/R/g) sin(psi)
with tan(psi) = e; a curve always moves load to the outer (right) path against the straight
road of the same crossfall; and a vehicle cannot stand beyond a lateral acceleration that a
rigid vehicle of its track and CoG height would still survive."""

from __future__ import annotations

import json
import math
import signal

import numpy as np
import pandas as pd
import pytest
from helpers import harness_command, interrupt, run_harness

from harness import cli
from harness.curve_study.analysis import balance, zero_crossing_kmh
from harness.curve_study.statics import balance_speed_kmh
from harness.vehicles.fmu_runner import FmuRunner

G = 9.81
#: The end-to-end grid: sqrt(g R e) = 71.3 km/h lies between 50 and 80 km/h on the 1000 m
#: curve; the 100 m curve at 80 km/h (4.9 m/s2) is beyond either vehicle's rollover.
GRID = ("--radii", "100,1000", "--superelevations", "-2,4", "--speeds", "50,80", "--iris", "2")
GRID += ("--seeds", "0", "--length", "30", "--no-progress")


def by_hand_kmh(radius_m: float, e: float) -> float:
    """sqrt(g R e) in km/h, by hand."""
    return math.sqrt(G * radius_m * e) * 3.6


@pytest.fixture(scope="module")
def study(vehicle_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("curves")
    done = run_harness(
        "curve-study",
        "--fmu",
        str(vehicle_fmus["Truck9DoF"]),
        "--fmu",
        str(vehicle_fmus["TractorSemitrailer"]),
        "--out",
        str(out),
        *GRID,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return out, done


def _table(out, name: str) -> pd.DataFrame:
    return pd.read_csv(out / "tables" / name)


# --- the balance speed: sqrt(g R e) and the root finder ---------------------------------------


@pytest.mark.parametrize(
    "radius, e_pct, expected_kmh",
    [(1000.0, 8.0, 100.85), (400.0, 4.0, 45.10), (250.0, 8.0, 50.43), (100.0, 2.0, 15.95)],
)
def test_the_balance_speed_is_sqrt_g_r_e(radius, e_pct, expected_kmh):
    # v = sqrt(9.81 * 1000 * 0.08) = 28.014 m/s = 100.85 km/h, and so on, worked by hand.
    assert balance_speed_kmh(radius, e_pct, G) == pytest.approx(expected_kmh, abs=0.01)


@pytest.mark.parametrize("radius, e_pct", [(math.inf, 4.0), (400.0, 0.0), (400.0, -2.0)])
def test_no_balance_speed_without_a_road_tilted_into_a_curve(radius, e_pct):
    assert math.isnan(balance_speed_kmh(radius, e_pct, G))


def test_the_root_of_a_difference_linear_in_v_squared_is_exact():
    """A static load transfer is k (g e - v^2/R): its zero is sqrt(g R e) exactly, whatever the
    speeds around it; interpolating in v (not v^2) would miss it by 0.7 km/h here."""
    v0 = by_hand_kmh(400.0, 0.06)  # 55.24 km/h
    speeds = [40.0, 60.0, 80.0, 100.0, 120.0]
    values = [3e3 * (1.0 - (v / v0) ** 2) for v in speeds]
    assert zero_crossing_kmh(speeds, values) == pytest.approx(v0, abs=1e-9)
    assert zero_crossing_kmh(speeds[::-1], values[::-1]) == pytest.approx(v0, abs=1e-9)


def test_the_root_finder_takes_grid_zeros_ignores_gaps_and_reports_none():
    assert zero_crossing_kmh([40, 60, 80], [5.0, 0.0, -5.0]) == 60.0
    assert math.isnan(zero_crossing_kmh([40, 60, 80], [5.0, 3.0, 1.0]))
    assert math.isnan(zero_crossing_kmh([40], [5.0]))
    # a refused (NaN) speed is skipped, not read as a crossing
    v = zero_crossing_kmh([40, 60, 80], [4.0, math.nan, -4.0])
    assert v == pytest.approx(math.sqrt((40**2 + 80**2) / 2))
    # seed noise crossing back and forth: the first crossing from + to - counts
    assert zero_crossing_kmh([40, 60, 80, 100], [-1.0, 2.0, -2.0, 1.0]) == pytest.approx(
        math.sqrt((60**2 + 80**2) / 2)
    )


def _synthetic(radius: float, e_pct: float, offset: float, seeds=(0, 1)):
    """Results, cells and statics of one vehicle on one curve whose pd_A4_p95 is
    50 (1 - v^2 / v0^2) + offset(seed) at v0 = sqrt(g R e), and whose static load transfer is
    exactly linear in v^2 with the same root."""
    v0 = balance_speed_kmh(radius, e_pct, G)
    speeds = [40.0, 60.0, 80.0, 100.0, 120.0]
    rows = []
    for seed in seeds:
        for v in speeds:
            pd_value = 50.0 * (1.0 - (v / v0) ** 2) + offset * (seed - 0.5)
            rows.append(
                {
                    "model": "M",
                    "curvature_1_m": 1.0 / radius,
                    "crossfall_pct": e_pct,
                    "speed_kmh": v,
                    "iri": 2.0,
                    "seed": seed,
                    "pd_A4_p95": pd_value,
                }
            )
    results = pd.DataFrame(rows)
    cells = (
        results.groupby("speed_kmh", as_index=False)
        .pd_A4_p95.mean()
        .assign(model="M", radius_m=radius, superelevation_pct=e_pct, iri=2.0, status="driven")
    )
    statics = pd.DataFrame(
        {
            "model": "M",
            "radius_m": radius,
            "superelevation_pct": e_pct,
            "speed_kmh": speeds,
            "at_balance": False,
            "status": "stands",
            "dF_LR_N": [1e4 * (G * e_pct / 100 - (v / 3.6) ** 2 / radius) for v in speeds],
            "dF_over_weight": 0.0,
        }
    )
    return results, cells, statics, v0


def test_the_balance_table_finds_a_known_root_and_its_seed_spread():
    results, cells, statics, v0 = _synthetic(1000.0, 6.0, offset=10.0)
    row = balance(cells, results, statics, {"M": G}).iloc[0]
    assert row.balance_kmh == pytest.approx(v0)  # 87.4 km/h
    assert row.found_kmh == pytest.approx(v0, abs=1e-9)  # the seeds' offsets cancel in the mean
    assert row.static_root_kmh == pytest.approx(v0, abs=1e-9)
    # each seed's root: 50 (1 - v^2/v0^2) = -+5  ->  v = v0 sqrt(1 +- 0.1)
    roots = [v0 * math.sqrt(1.1), v0 * math.sqrt(0.9)]
    assert row.found_sd_kmh == pytest.approx(np.std(roots, ddof=1), rel=1e-9)
    assert row.seeds_with_root == 2


def test_a_balance_beyond_the_speeds_is_reported_as_such():
    results, cells, statics, v0 = _synthetic(4000.0, 8.0, offset=0.0)  # v0 = 201.7 km/h
    row = balance(cells, results, statics, {"M": G}).iloc[0]
    assert math.isnan(row.found_kmh) and row.note.startswith("above 120 km/h")


# --- the command end to end ---------------------------------------------------------------


@pytest.mark.slow
def test_two_vehicles_of_other_axle_counts_print_no_pandas_warning(study):
    """Issue 25, item 16: every curve-study run of the 4x2 truck beside the 6-axle
    tractor-semitrailer printed pandas' PerformanceWarning ("DataFrame is highly fragmented",
    their results having other per-wheel columns) on stderr, three times."""
    _, done = study
    lines = done.stderr.strip().splitlines()
    assert "Warning" not in done.stderr, done.stderr
    assert all(line.startswith(("warning: ", "Truck9DoF", "TractorSemitrailer")) for line in lines)


@pytest.mark.slow
def test_the_report_answers_in_numbers_in_its_first_paragraph(study):
    out, done = study
    report = (out / "report.md").read_text()
    first = report.split("\n\n")[1]
    assert first.startswith("**Future Work 4**") and first in done.stdout
    assert "radius 1000 m with superelevation 4 %" in first
    assert f"sqrt(g R e) = {by_hand_kmh(1000, 0.04):.1f} km/h" in first  # 71.3 km/h
    found = _table(out, "balance_speed.csv").set_index(["model", "radius_m"])
    assert f"to 0 at {found.loc[('Truck9DoF', 1000.0), 'found_kmh']:.1f} km/h" in first
    assert "adverse crossfall (-2 %" in first and "beyond rollover" in first
    assert (out / "report.html").read_text().count("<img") >= 5
    for name in ("balance_speed.png", "difference_Truck9DoF.png", "relative_damage_Truck9DoF.png"):
        assert (out / "figures" / name).stat().st_size > 10_000
    for name in ("cells", "balance_speed", "static_balance", "relative_damage"):
        assert len(_table(out, f"{name}.csv"))
    sha = json.loads((out / "curve-study.json").read_text())["files"]
    assert set(sha) == {"results.csv", "report.md", "report.html"}


@pytest.mark.slow
def test_the_runs_balance_near_sqrt_g_r_e_and_the_statics_exactly_there(study):
    out, _ = study
    rows = _table(out, "balance_speed.csv")
    curve = rows[rows.radius_m == 1000]
    v0 = by_hand_kmh(1000, 0.04)
    assert len(curve) == 2  # both vehicles
    # dynamic: the two tracks' own roughness and the 50-80 km/h bracket leave a little
    assert (curve.found_kmh - v0).abs().max() < 3.0
    # static: the load transfer is linear in v^2, its root over the grid is sqrt(g R e)
    assert curve.static_root_kmh.to_numpy() == pytest.approx([v0, v0], abs=1e-6)
    checks = _table(out, "static_balance.csv")
    assert (checks.dF_over_weight.abs() < 1e-9).all() and (checks.status == "stands").all()
    assert checks.outer_heavier_above.all() and checks.inner_heavier_below.all()


@pytest.mark.slow
def test_static_loads_carry_the_normal_specific_force_and_shift_with_the_net_lateral(study):
    out, _ = study
    states = _table(out, "static_states.csv")
    standing = states[states.status == "stands"]
    for model, rows in standing.groupby("model"):
        level = rows[np.isinf(rows.radius_m) & (rows.superelevation_pct == 4)].iloc[0]
        weight = (level.load_L_N + level.load_R_N) * math.sqrt(1 + 0.04**2)  # / cos(psi)
        for r in rows.itertuples():
            psi = math.atan(r.superelevation_pct / 100)
            a = (r.speed_kmh / 3.6) ** 2 / r.radius_m if np.isfinite(r.radius_m) else 0.0
            normal = weight * (math.cos(psi) + a / G * math.sin(psi))
            assert r.load_L_N + r.load_R_N == pytest.approx(normal, rel=1e-9), (model, r)
            lateral = G * math.sin(psi) - a * math.cos(psi)  # + = toward the left (low) side
            if abs(lateral) > 1e-6:
                assert np.sign(r.dF_LR_N) == np.sign(lateral), (model, r)


@pytest.mark.slow
def test_a_set_up_beyond_rollover_is_reported_not_driven(study, vehicle_fmus):
    out, done = study
    cells = _table(out, "cells.csv")
    refused = cells[cells.status == "beyond rollover"]
    assert set(zip(refused.model, refused.radius_m, refused.speed_kmh)) == {
        (m, 100.0, 80.0) for m in ("Truck9DoF", "TractorSemitrailer")
    }
    results = pd.read_csv(out / "results.csv")
    assert not ((results.curvature_1_m == 0.01) & (results.speed_kmh == 80)).any()
    report = (out / "report.md").read_text()
    assert "## Beyond rollover" in report and "Traceback" not in done.stderr
    # the threshold lies below what a rigid vehicle of the truck's track and CoG could take
    # (a rigid truck tips about its outer wheels at t / (2 h): its suspension lets it go sooner)
    limits = _table(out, "rollover_threshold.csv")
    truck = limits[limits.model == "Truck9DoF"]
    p = FmuRunner(vehicle_fmus["Truck9DoF"]).defaults()
    masses = (p["m_s"], p["m_uf"], p["m_ur"])
    cog_m = np.dot(masses, (p["h_s"], p["h_u_f"], p["h_u_r"])) / sum(masses)  # 1.82 m
    rigid_g = max(p["track_f"], p["track_r"]) / (2 * cog_m)  # 0.55 g
    assert ((truck.net_lateral_g > 0.2) & (truck.net_lateral_g < rigid_g)).all()
    # and it is where the FMU began to refuse: 50 km/h stood, 80 km/h did not
    a_net = {v: (v / 3.6) ** 2 / 100 - G * 0.04 for v in (50, 80)}
    at4 = limits[limits.superelevation_pct == 4]
    assert (a_net[50] < at4.net_lateral_m_s2).all() and (a_net[80] > at4.net_lateral_m_s2).all()


@pytest.mark.slow
def test_a_curve_moves_damage_to_the_outer_path_against_the_straight_road(study):
    out, _ = study
    results = pd.read_csv(out / "results.csv")
    relative = _table(out, "relative_damage.csv")
    keys = ["model", "crossfall_pct", "speed_kmh", "seed"]
    straight = results[results.curvature_1_m == 0].set_index(keys)
    for r in relative.itertuples():
        curve = results[
            (results.model == r.model)
            & np.isclose(results.curvature_1_m, 1 / r.radius_m)
            & (results.crossfall_pct == r.superelevation_pct)
            & (results.speed_kmh == r.speed_kmh)
        ].iloc[0]
        base = straight.loc[(r.model, r.superelevation_pct, r.speed_kmh, 0)]
        assert r.ratio_R == pytest.approx(curve.A4_R_p95_N4 / base.A4_R_p95_N4, rel=1e-12)
        assert r.ratio_L == pytest.approx(curve.A4_L_p95_N4 / base.A4_L_p95_N4, rel=1e-12)
        assert r.ratio_R > 1.0 > r.ratio_L  # v^2/R always pushes toward the outer path
    # on the straight road the low side carries more: left for +4 %, right for -2 %
    assert (straight.xs(4.0, level="crossfall_pct").pd_A4_p95 > 0).all()
    assert (straight.xs(-2.0, level="crossfall_pct").pd_A4_p95 < 0).all()


# --- refusals and resuming ----------------------------------------------------------------


@pytest.fixture
def run_cli(capsys):
    """cli.main in this process; the signal handlers it installs are put back afterwards."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}

    def run(*argv) -> tuple[int, str]:
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exit_:
            code = exit_.code
        return code, capsys.readouterr().err

    yield run
    for number, handler in saved.items():
        signal.signal(number, handler)


@pytest.mark.parametrize(
    "options, message",
    [
        (("--radii", "0"), "0 is not a radius > 0 m"),
        (("--radii", "-100"), "-100 is not a radius > 0 m (left curves only"),
        (("--radii", "5"), "tighter than the 10 m allowed"),
        (("--superelevations", "20"), "20 % is beyond the +-15 %"),
        (("--superelevations=-16,0",), "-16 % is beyond the +-15 %"),
        (("--speeds", "300"), "at most 250 km/h"),
        (("--iris", "0"), "--iris: an IRI must be within 0.001..100 m/km"),
        (("--seeds", "0,x"), "'x' is not a number"),
        (("--length", "0"), "--length must be > 0 m"),
        (("--fmu", "nowhere/Truck.fmu"), "no FMU at nowhere/Truck.fmu"),
    ],
)
def test_bad_options_are_one_line_exit_2_and_leave_nothing(
    run_cli, vehicle_fmus, tmp_path, options, message
):
    out = tmp_path / "out"
    fmu = ("--fmu", vehicle_fmus["Truck9DoF"]) if "--fmu" not in options else ()
    code, err = run_cli("curve-study", *fmu, "--out", out, "--quick", *options)
    assert code == 2, err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_an_fmu_that_ignores_curvature_and_the_same_fmu_twice_are_refused(
    run_cli, vehicle_fmus, tmp_path
):
    import build

    foreign = build.build_example("ForeignTruck", tmp_path / "foreign")
    code, err = run_cli("curve-study", "--fmu", foreign, "--out", tmp_path / "a", "--quick")
    assert code == 2 and "has no road_curvature/road_crossfall inputs" in err, err
    truck = vehicle_fmus["Truck9DoF"]
    code, err = run_cli("curve-study", "--fmu", truck, "--fmu", truck, "--out", tmp_path / "b")
    assert code == 2 and "are the same FMU" in err, err
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_folder_with_someone_elses_results_is_refused(run_cli, vehicle_fmus, tmp_path):
    (tmp_path / "results.csv").write_text("mine\n")
    fmu = vehicle_fmus["Truck9DoF"]
    code, err = run_cli("curve-study", "--fmu", fmu, "--out", tmp_path, "--quick")
    assert code == 2 and "was not written by curve-study" in err, err
    assert (tmp_path / "results.csv").read_text() == "mine\n"
    assert not (tmp_path / "runs").exists()


@pytest.mark.slow
def test_ctrl_c_keeps_the_stored_runs_and_the_same_command_resumes(vehicle_fmus, tmp_path):
    out = tmp_path / "curves"
    command = harness_command(
        "curve-study",
        "--fmu",
        vehicle_fmus["Truck9DoF"],
        "--out",
        out,
        *("--radii", "1000", "--superelevations", "4", "--speeds", "50,60,70,80"),
        *("--iris", "2", "--seeds", "0", "--length", "20", "--workers", "1", "--no-progress"),
    )
    code, stderr, _, _ = interrupt(command, out / "runs", whole_group=False, after_runs=2)
    assert code == 130, stderr
    assert "runs stored, resume with the same command" in stderr and "Traceback" not in stderr
    stored = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert 2 <= len(stored) < 8 and not (out / "report.md").exists()
    done = run_harness(*command[3:], timeout=300)
    assert done.returncode == 0, done.stderr
    after = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert len(after) == 8  # straight and 1000 m at four speeds
    assert all(after[name] == data for name, data in stored.items())  # kept, not redone
    assert len(pd.read_csv(out / "results.csv")) == 8
