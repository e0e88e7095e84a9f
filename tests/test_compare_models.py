"""`harness compare`: the comparison table's arithmetic, the command end to end on a tiny grid,
and the FMUs it must refuse or tell apart."""

from __future__ import annotations

import shutil
import zipfile

import numpy as np
import pandas as pd
import pytest
from helpers import build_test_fmu, run_harness

from harness.model_compare.grid import compare_specs
from harness.model_compare.table import CELL, CRITERIA, comparison_table

TINY = ("--speeds", "80", "--iris", "2", "--crossfalls", "0,5", "--seeds", "0,1")


def synthetic(values: dict[str, list[float]], criterion: str = "A4_L_p95") -> pd.DataFrame:
    """Results of models on one cell, one value per seed for criterion (others constant)."""
    rows = []
    for model, per_seed in values.items():
        for seed, value in enumerate(per_seed):
            row = {"model": model, "speed_kmh": 80.0, "iri": 2.0, "crossfall_pct": 5.0}
            row.update({c: 1.0 for c in CRITERIA}, seed=seed)
            row[criterion] = value
            rows.append(row)
    return pd.DataFrame(rows)


def test_a_gap_beyond_the_seed_spread_is_significant_and_one_within_it_is_not():
    results = synthetic(
        {"far": [2.2, 2.42, 2.31], "near": [2.01, 2.19, 2.06], "base": [2.0, 2.2, 2.1]}
    )
    table = comparison_table(results, baseline="base")
    cell = table[table.criterion == "A4_L_p95"].set_index("model")
    assert cell.loc["far", "difference"] == pytest.approx(10.0, rel=1e-9)  # +10 %, paired
    assert cell.loc["far", "unit"] == "%"
    assert cell.loc["far", "significant"]  # 10 % against a spread of 100*0.1/2.1 = 4.8 %
    assert not cell.loc["near", "significant"]  # 1.6 % against 4.8 %
    assert cell.loc["base", "difference"] == 0.0 and not cell.loc["base", "significant"]
    assert cell.loc["far", "seed_spread"] == pytest.approx(np.std([2.2, 2.42, 2.31], ddof=1))


def test_left_right_differences_are_compared_in_points():
    results = synthetic({"model": [51.0, 53.0], "base": [50.0, 52.0]}, criterion="pd_A4_p95")
    cell = comparison_table(results, baseline="base")
    cell = cell[(cell.criterion == "pd_A4_p95") & (cell.model == "model")].iloc[0]
    assert cell.difference == pytest.approx(1.0) and cell.unit == "points"
    assert cell.spread_in_unit == pytest.approx(np.std([51, 53], ddof=1))


def test_the_default_grid_is_the_base_grid_at_80_with_a_speed_slice():
    specs = compare_specs([80], [0.5, 1, 2, 3, 4], range(6), [0, 1, 2], {}, "source", 1000, True)
    cells = {(s.speed_kmh, s.iri, s.crossfall_pct) for s in specs}
    assert len([c for c in cells if c[0] == 80]) == 30
    assert {c[0] for c in cells} == {40, 60, 80, 100, 120}
    assert {c for c in cells if c[0] != 80} == {
        (v, 2.0, c) for v in (40, 60, 100, 120) for c in (0, 2, 5)
    }
    assert len(specs) == 3 * len(cells)


@pytest.fixture(scope="module")
def tiny(vehicle_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    fmus = [vehicle_fmus[m] for m in ("QuarterCar", "PitchPlane", "Truck9DoF")]
    args = [a for fmu in fmus for a in ("--fmu", str(fmu))]
    done = run_harness(
        "compare", *args, *TINY, "--length", "200", "--out", str(out), "--no-progress"
    )
    return out, done


@pytest.mark.slow
def test_compare_end_to_end_answers_future_work_5(tiny):
    out, done = tiny
    assert done.returncode == 0, done.stderr[-3000:]
    table = pd.read_csv(out / "comparison.csv")
    assert set(table.model) == {"QuarterCar", "PitchPlane", "Truck9DoF"}
    assert len(table) == 3 * 2 * len(CRITERIA)  # models x cells x criteria
    assert (table[table.model == "Truck9DoF"].difference == 0).all()
    results = pd.read_csv(out / "results.csv")
    assert len(results) == 3 * 2 * 2 and set(results.model) == set(table.model)
    # The first paragraph gives the numbers of comparison.csv.
    report = (out / "report.md").read_text()
    first = report.split("\n\n")[1]
    assert first.startswith("**Future Work 5**")
    for model in ("QuarterCar", "PitchPlane"):
        gap = table[
            (table.model == model) & (table.criterion == "A4_L_p95") & (table.crossfall_pct == 5)
        ].difference.iloc[0]
        assert f"{model} puts the left-side p95 fourth-power aggregate force" in first
        assert f"{gap:+.1f} %" in first
    assert "with crossfall (0 to 5 %)" in first
    # Validation of each model: the truck passes, the models without roll do not.
    assert "| Truck9DoF | pass |" in report
    assert "| QuarterCar | FAIL |" in report
    assert (out / "validation" / "QuarterCar" / "report.html").is_file()
    assert (out / "report.html").stat().st_size > 5000
    assert (out / "figures" / "fig_A4_L_p95.png").stat().st_size > 20_000


@pytest.mark.slow
def test_a_rerun_is_answered_from_the_store(tiny, vehicle_fmus):
    out, _ = tiny
    stored = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    fmus = [vehicle_fmus[m] for m in ("QuarterCar", "Truck9DoF")]
    args = [a for fmu in fmus for a in ("--fmu", str(fmu))]
    done = run_harness(
        "compare",
        *args,
        *TINY,
        "--length",
        "200",
        "--out",
        str(out),
        "--no-validation",
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == stored
    assert set(pd.read_csv(out / "comparison.csv").model) == {"QuarterCar", "Truck9DoF"}


def test_an_fmu_that_breaks_the_contract_is_refused_before_any_run(truck_fmu, tmp_path):
    broken = build_test_fmu("BrokenTruck", tmp_path)
    out = tmp_path / "out"
    done = run_harness(
        "compare", "--fmu", broken, "--fmu", str(truck_fmu), *TINY, "--out", str(out), timeout=120
    )
    assert done.returncode == 2
    assert "breaks the interface contract: missing output 'Fz_rr'" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not out.exists()


def test_one_fmu_given_twice_is_refused(truck_fmu, tmp_path):
    copy = tmp_path / "again.fmu"
    shutil.copy(truck_fmu, copy)
    done = run_harness("compare", "--fmu", copy, "--fmu", truck_fmu, "--out", tmp_path / "o")
    assert done.returncode == 2 and "are the same FMU" in done.stderr


def test_a_single_fmu_is_refused(truck_fmu, tmp_path):
    done = run_harness("compare", "--fmu", truck_fmu, "--out", tmp_path / "o")
    assert done.returncode == 2 and "needs two --fmu or more" in done.stderr


def test_a_plain_pythonfmu_fmu_beside_one_of_its_identifier_is_refused(truck_fmu, tmp_path):
    """Built without build.py, its Python module would be named like the other's."""
    plain = tmp_path / "plain" / "Truck9DoF.fmu"
    plain.parent.mkdir()
    with zipfile.ZipFile(truck_fmu) as source, zipfile.ZipFile(plain, "w") as target:
        for item in source.infolist():
            if item.filename != "resources/slaveclass.txt":
                target.writestr(item, source.read(item))
    done = run_harness("compare", "--fmu", plain, "--fmu", truck_fmu, "--out", tmp_path / "o")
    assert done.returncode == 2 and "share the model identifier Truck9DoF" in done.stderr


@pytest.mark.slow
def test_two_builds_of_one_model_are_compared_side_by_side(truck_fmu, light_truck_fmu, tmp_path):
    out = tmp_path / "out"
    done = run_harness(
        "compare",
        "--fmu",
        light_truck_fmu,
        "--fmu",
        truck_fmu,
        "--speeds",
        "80",
        "--iris",
        "2",
        "--crossfalls",
        "0",
        "--seeds",
        "0",
        "--length",
        "100",
        "--out",
        out,
        "--no-validation",
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    results = pd.read_csv(out / "results.csv")
    assert results.model.nunique() == 2 and all(m.startswith("Truck9DoF ") for m in results.model)
    light, heavy = results.sort_values("mean_fl").mean_fl
    assert heavy - light == pytest.approx(5000 * 9.81 * 1.55 / 3.5 / 2, rel=1e-3)
    assert set(pd.read_csv(out / "comparison.csv").columns[: len(CELL) + 1]) == {"model", *CELL}


@pytest.mark.parametrize("command", ["sweep", "compare"])
def test_an_fmu_without_a_wheelbase_is_refused_before_any_run(truck_fmu, tmp_path, command):
    fmu = build_test_fmu("NoWheelbaseTruck", tmp_path)
    fmus = ("--fmu", fmu) if command == "sweep" else ("--fmu", fmu, "--fmu", str(truck_fmu))
    done = run_harness(command, *fmus, *TINY, "--length", "100", "--out", tmp_path / "o")
    assert done.returncode == 2, done.stderr
    assert "needs the wheelbase" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert not list((tmp_path / "o").glob("runs/*.json"))
