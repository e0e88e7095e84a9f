"""`harness trailer-study`: its answers against the definitions, from its own results.csv, and
its refusals. A two-axle model (PitchPlane) stands in for the N-axle vehicle where only the
command's workings are tested; tests/test_semitrailer*.py drive the semitrailer itself."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers import run_harness

from harness.runs.criteria import percentage_difference

GRID = ("--iris", "2", "--crossfalls", "0,5", "--seeds", "0,1", "--length", "100")


@pytest.fixture(scope="module")
def study(vehicle_fmus, truck_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("trailer")
    done = run_harness(
        "trailer-study",
        "--fmu",
        str(vehicle_fmus["PitchPlane"]),
        "--baseline",
        str(truck_fmu),
        "--out",
        str(out),
        "--payload-heights",
        "none",
        "--no-progress",
        *GRID,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return out, done


def test_the_split_per_group_is_eq35_of_the_groups_aggregates(study):
    out, _ = study
    results = pd.read_csv(out / "results.csv")
    split = pd.read_csv(out / "tables" / "split_per_axle_group.csv")
    rows = results[(results.model == "PitchPlane") & (results.crossfall_pct == 5)]
    for g in (1, 2):
        by_seed = [
            percentage_difference(r[f"A4_L_p95_g{g}_N4"], r[f"A4_R_p95_g{g}_N4"])
            for _, r in rows.iterrows()
        ]
        cell = split[(split.model == "PitchPlane") & (split.group == str(g))]
        cell = cell[cell.crossfall_pct == 5].iloc[0]
        assert cell.pd_A4_p95 == pytest.approx(np.mean(by_seed), rel=1e-9)
        assert cell.pd_A4_p95_sd == pytest.approx(np.std(by_seed, ddof=1), rel=1e-6)


def test_the_crossfall_shares_add_up_and_follow_the_added_damage(study):
    out, _ = study
    results = pd.read_csv(out / "results.csv")
    shares = pd.read_csv(out / "tables" / "crossfall_damage_shares.csv")
    assert shares.share_of_added_pct.sum() == pytest.approx(100.0)
    assert shares.share_of_flat_damage_pct.sum() == pytest.approx(100.0)
    rows = results[results.model == "PitchPlane"]
    added = [
        rows[rows.crossfall_pct == 5][f"A4_L_mean_g{g}_N4"].mean()
        - rows[rows.crossfall_pct == 0][f"A4_L_mean_g{g}_N4"].mean()
        for g in (1, 2)
    ]
    assert shares.added_A4_L_mean_N4.tolist() == pytest.approx(added, rel=1e-9)
    assert all(a > 0 for a in added)  # the low path gains on every axle


def test_the_paired_difference_is_per_seed(study):
    out, _ = study
    results = pd.read_csv(out / "results.csv").set_index(["model", "crossfall_pct", "seed"])
    paired = pd.read_csv(out / "tables" / "against_baseline.csv")
    row = paired[paired.crossfall_pct == 5].iloc[0]
    differences = [
        results.loc[("PitchPlane", 5, s), "pd_A4_p95"]
        - results.loc[("Truck9DoF", 5, s), "pd_A4_p95"]
        for s in (0, 1)
    ]
    assert row.difference_points == pytest.approx(np.mean(differences), rel=1e-9)


def test_the_report_answers_in_its_first_paragraph(study):
    out, done = study
    report = (out / "report.md").read_text()
    first = report.split("\n\n")[1]
    assert first.startswith("**Future Work 3**") and "axle 2" in first and "Truck9DoF" in first
    assert first in done.stdout
    assert (out / "report.html").is_file()
    for figure in ("split_per_axle_group.png", "crossfall_damage_shares.png"):
        assert (out / "figures" / figure).stat().st_size > 10_000


@pytest.mark.parametrize(
    "options, message",
    [
        (("--crossfalls", "2,5"), "must include 0"),
        (("--crossfalls", "0"), "and another crossfall"),
        (("--payload-heights", "2"), "no parameter 'trailer_payload_h'"),
        (("--seeds", "0,x"), "'x' is not a number"),
    ],
)
def test_refusals_are_one_line_and_leave_nothing(
    vehicle_fmus, truck_fmu, tmp_path, options, message
):
    out = tmp_path / "out"
    done = run_harness(
        "trailer-study",
        "--fmu",
        str(vehicle_fmus["PitchPlane"]),
        "--baseline",
        str(truck_fmu),
        "--out",
        str(out),
        "--iris",
        "2",
        "--seeds",
        "0",
        *options,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not out.exists()


def test_the_same_fmu_twice_is_refused(truck_fmu, tmp_path):
    done = run_harness(
        "trailer-study",
        "--fmu",
        str(truck_fmu),
        "--baseline",
        str(truck_fmu),
        "--out",
        str(tmp_path / "o"),
    )
    assert done.returncode == 2 and "are the same FMU" in done.stderr


def test_a_folder_with_someone_elses_results_is_refused(vehicle_fmus, truck_fmu, tmp_path):
    (tmp_path / "results.csv").write_text("mine\n")
    done = run_harness(
        "trailer-study",
        "--fmu",
        str(vehicle_fmus["PitchPlane"]),
        "--baseline",
        str(truck_fmu),
        "--out",
        str(tmp_path),
        "--payload-heights",
        "none",
        *GRID,
    )
    assert done.returncode == 2 and "was not written by trailer-study" in done.stderr
    assert (tmp_path / "results.csv").read_text() == "mine\n"
