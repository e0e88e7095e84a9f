"""harness real-road: the truck over a real road from an OpenCRG file, end to end.

The demo road's run (1.5 km at 80 km/h, the default speed) is shared by the tests that read its
outputs; the physics is checked against the demo plan's own radii and superelevation, not
against what the command computes.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import math
import signal

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT

from harness import cli
from harness.road.opencrg import (
    CURVATURE_CHORD_M,
    DEMO_PLAN,
    generated_curved_road,
    read_crg,
)
from harness.vehicles.fmu_runner import FmuRunner

CRG = ROOT / "tests" / "data" / "opencrg" / "handmade_curved_banked_sloped.crg"
OUTPUTS = ("criteria.csv", "traces.csv", "figure.png", "report.md")
DEMO_SPEED_M_S = 80 / 3.6
G_M_S2 = 9.81
WHEELS = ("fl", "fr", "rl", "rr")


@contextlib.contextmanager
def signals_kept():
    """cli.main installs the harness's signal handlers; the test session's are put back."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    with signals_kept():
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exit_:
            code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def demo_run(truck_fmu, tmp_path_factory):
    """The command as documented, without --road and --speed: the demo road at 80 km/h."""
    out = tmp_path_factory.mktemp("real_road") / "demo"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), signals_kept():
        code = cli.main(["real-road", "--out", str(out), "--fmu", str(truck_fmu)])
    assert code == 0, printed.getvalue()
    return out


def test_the_hand_made_sample_at_a_safe_speed_runs_with_its_geometry(capsys, truck_fmu, tmp_path):
    """handmade_curved_banked_sloped.crg (22 m, 1 m between cross sections, radius 91 m, banking
    up to 11 %) at 40 km/h: every output is written, the row names both files by sha256 and has
    the file's curves (left and right) and crossfall; stations are resampled to 0.05 m."""
    out = tmp_path / "hand_made"
    code, printed, err = run_cli(
        capsys, "real-road", "--out", out, "--road", CRG, "--fmu", truck_fmu, "--speed", 40
    )
    assert code == 0, err
    for name in OUTPUTS:
        assert (out / name).stat().st_size > 0, name
        assert str(out / name) in printed
    row = pd.read_csv(out / "criteria.csv").iloc[0]
    assert row["road_sha256"] == sha256(CRG)
    assert row["fmu_sha256"] == sha256(truck_fmu)
    assert row["speed_kmh"] == 40 and row["lane_offset_m"] == 0
    assert row["curvature_max_1_m"] == pytest.approx(0.011, rel=1e-6)  # 1/91 m, to the left
    assert row["curvature_min_1_m"] == pytest.approx(-0.011, rel=1e-6)  # and to the right
    assert row["crossfall_min_pct"] == pytest.approx(-11.0, abs=1e-6)  # banking 0.11 m/m
    assert row["u_increment_m"] == 1.0 and row["spacing_m"] == pytest.approx(0.05)
    assert not math.isnan(row["pd_A4_p95"])
    traces = pd.read_csv(out / "traces.csv")
    assert np.allclose(np.diff(traces["u_m"]), 0.05)
    assert (traces["crossfall"] != 0).any() and (traces["curvature_1_m"] != 0).any()
    # The file's first half curves left with the right side lower: both push the load right.
    assert row["mean_fr"] > row["mean_fl"] and row["mean_rr"] > row["mean_rl"]
    # At the start the truck stands in the left-hand curve on a level cross section (the FMU
    # starts in static equilibrium; the first station is one step on): V^2 kappa to the right,
    # an overturning moment of the left-right transfer at least a rigid truck's, V^2 kappa times
    # the sum of m h.
    first = traces.iloc[0]
    assert first["u_m"] == pytest.approx(0.05) and first["crossfall"] == 0
    p = FmuRunner(truck_fmu).defaults()
    rigid = p["m_s"] * p["h_s"] + p["m_uf"] * p["h_u_f"] + p["m_ur"] * p["h_u_r"]  # [kg m]
    moment = (first["Fz_fr_N"] - first["Fz_fl_N"]) * p["track_f"] / 2
    moment += (first["Fz_rr_N"] - first["Fz_rl_N"]) * p["track_r"] / 2
    assert moment > (40 / 3.6) ** 2 * first["curvature_1_m"] * rigid > 0


def test_the_demo_road_reads_back_to_the_generated_heights_and_geometry(demo_run):
    """DIR/demo_road.crg, as written by the command, read back with read_crg: the generated
    surface's heights to 10 nm (OpenCRG holds the grid in single precision), the crossfall
    exactly (a double banking channel), the curvature to 1e-9 1/m except within the library's
    0.5 m chord of a kink of the plan (a clothoid's ends), and there within 5e-6 1/m."""
    written = demo_run / "demo_road.crg"
    row = pd.read_csv(demo_run / "criteria.csv").iloc[0]
    assert row["road"] == str(written) and row["road_sha256"] == sha256(written)
    profile, geometry = generated_curved_road()
    road = read_crg(written)
    assert road.u_range_m == (profile.x[0], profile.x[-1]) and road.encoding == "KDBI"
    u = road.profile.x + road.u_range_m[0]
    assert np.allclose(u, profile.x, rtol=0, atol=1e-9)
    assert np.max(np.abs(road.profile.left - profile.left)) < 1e-8
    assert np.max(np.abs(road.profile.right - profile.right)) < 1e-8
    crossfall, curvature = geometry.at(profile.x)
    assert np.max(np.abs(road.geometry.crossfall - crossfall)) < 1e-12
    error = np.abs(road.geometry.curvature_1_m - curvature)
    kinks = geometry.x_m[1:-1]
    near_kink = np.min(np.abs(profile.x[:, None] - kinks[None, :]), axis=1) <= CURVATURE_CHORD_M
    assert np.max(error[~near_kink]) < 1e-9
    assert np.max(error) < 5e-6


def _steady_windows(trim_m: float) -> list[tuple[float, float, float, float]]:
    """(u from, u to, curvature [1/m], crossfall [1]) of the demo plan's constant pieces, trimmed:
    the pieces whose curvature and crossfall end where the previous piece ended."""
    windows, start, kappa, fall = [], 0.0, 0.0, DEMO_PLAN[0][2]
    for length, end_kappa, end_fall in DEMO_PLAN:
        if end_kappa == kappa and end_fall == fall:
            windows.append((start + trim_m, start + length - trim_m, kappa, fall))
        start, kappa, fall = start + length, end_kappa, end_fall
    windows.append((start + trim_m, 1500.0 - trim_m, kappa, fall))  # the straight to the end
    return windows


def test_the_demo_roads_curves_load_the_outer_wheels_in_proportion(demo_run, truck_fmu):
    """Quasi-static physics of the demo road's steady pieces at 80 km/h (the roughness averages
    out over 100-370 m). Per unit mass the truck feels the lateral specific force
    a = g sin(psi) - V^2 kappa cos(psi), psi = atan(crossfall), + = left: on the straights the
    2 % crossfall (0.20 m/s2 to the left), in the right-hand curve R 400 m with 6 % to the right
    +0.64 m/s2, in the left-hand curve R 300 m with 6 % to the left -1.06 m/s2. So:

    - the load moves to the side a points to: left > right on the straights and in the
      right-hand curve, right > left in the left-hand curve;
    - the outer wheels of each curve carry more than the same wheels on the straights, and the
      inner ones less (80 km/h is above both balance speeds, 55 and 48 km/h; at 60 km/h the
      right-hand curve's outer wheels would carry less than on the straights, whose crossfall
      points the other way);
    - a linear vehicle's left-right transfer is proportional to a: the same per m/s2 on every
      piece, within 5 %; so the superelevation takes its share of the curve (on a flat road the
      right-hand curve would move 6.3 times the straight's load, here 3.3 times);
    - the overturning moment of the transfer, sum of (F_l - F_r) track/2, is at least that of
      the truck as a rigid body, a times sum of m h; the body's roll to the outside adds to it.
    """
    assert pd.read_csv(demo_run / "criteria.csv").iloc[0]["speed_kmh"] == 80  # the default
    traces = pd.read_csv(demo_run / "traces.csv")
    u = traces["u_m"].to_numpy()
    pieces = []
    for start, end, kappa, fall in _steady_windows(trim_m=25.0):
        on = (u >= start) & (u <= end)
        psi = math.atan(fall)
        lateral = G_M_S2 * math.sin(psi) - DEMO_SPEED_M_S**2 * kappa * math.cos(psi)
        means = {w: float(traces.loc[on, f"Fz_{w}_N"].mean()) for w in WHEELS}
        pieces.append((kappa, lateral, means))
    assert [round(p[0], 6) for p in pieces] == [0, -0.0025, 0, 0.003333, 0]
    straights = [p for p in pieces if p[0] == 0]
    straight = {w: np.mean([p[2][w] for p in straights]) for w in WHEELS}
    for kappa, lateral, means in pieces:
        for left, right in (("fl", "fr"), ("rl", "rr")):
            assert np.sign(means[left] - means[right]) == np.sign(lateral)
        if kappa:
            outer, inner = ("fr", "rr"), ("fl", "rl")
            if kappa < 0:
                outer, inner = inner, outer
            for wheel in outer:
                assert means[wheel] > straight[wheel] + 1000.0, (kappa, wheel)
            for wheel in inner:
                assert means[wheel] < straight[wheel] - 1000.0, (kappa, wheel)
    for left, right in (("fl", "fr"), ("rl", "rr")):
        per_lateral = [(m[left] - m[right]) / a for _, a, m in pieces]
        assert max(per_lateral) / min(per_lateral) < 1.05, per_lateral
    p = FmuRunner(truck_fmu).defaults()
    rigid = p["m_s"] * p["h_s"] + p["m_uf"] * p["h_u_f"] + p["m_ur"] * p["h_u_r"]  # [kg m]
    for _, lateral, m in pieces:
        moment = (m["fl"] - m["fr"]) * p["track_f"] / 2 + (m["rl"] - m["rr"]) * p["track_r"] / 2
        assert moment / (lateral * rigid) > 1.0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--road", ROOT / "no_such_road.crg"), "no such file"),
        (("--road", ROOT / "README.md"), "not an OpenCRG file"),
        (("--road", CRG, "--speed", 40, "--lane-offset", 1.0), "leave the surface"),
        (("--road", CRG, "--track", 20), "--track must be"),
        (("--road", CRG, "--speed", 0), "--speed must be"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    capsys, truck_fmu, tmp_path, extra, message
):
    out = tmp_path / "out"
    code, _, err = run_cli(capsys, "real-road", "--out", out, "--fmu", truck_fmu, *extra)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err
    assert not out.exists()


def test_a_speed_that_rolls_the_truck_over_names_the_speed_it_can_take(capsys, truck_fmu, tmp_path):
    """At 80 km/h the sample's left-hand curve (R 91 m, right side 10 % lower: adverse) asks
    0.65 g of a truck whose static rollover threshold is about 0.3 g; the message names the
    station and a speed below which every station stands, and that speed runs."""
    out = tmp_path / "out"
    code, _, err = run_cli(capsys, "real-road", "--out", out, "--road", CRG, "--fmu", truck_fmu)
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert "radius 91 m" in err and "lateral acceleration" in err and "would roll over" in err
    assert not out.exists()
    suggested = float(err.rsplit("--speed ", 1)[1].split()[0])
    assert 20 <= suggested < 80
    code, _, err = run_cli(
        capsys, "real-road", "--out", out, "--road", CRG, "--fmu", truck_fmu, "--speed", suggested
    )
    assert code == 0, err


def test_help_explains_the_command(capsys):
    code, printed, _ = run_cli(capsys, "real-road", "--help")
    assert code == 0
    for words in ("demo_road.crg", "road_curvature", "--lane-offset", "criteria.csv", "0.05 m"):
        assert words in printed
