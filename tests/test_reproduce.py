"""The main job: `python -m harness reproduce --quick` end to end, and its acceptance checks."""

from __future__ import annotations

import json
import time

import pandas as pd
import pytest
from conftest import ROOT
from helpers import build_test_fmu, harness_command, interrupt
from helpers import run_harness as harness

from harness.runs.run import RESULT_COLUMNS, RunSpec
from harness.runs.sweep import ResultStore, execute
from harness.study.against_published import compare
from harness.study.tables import long_form
from harness.vehicles.contract import ContractError
from harness.vehicles.fmu_runner import FmuRunner


@pytest.fixture(scope="module")
def quick(native_fmu, tmp_path_factory):
    """reproduce --quick with its default, the native truck (the fast build; the pythonfmu
    Truck9DoF equals it within 1e-11 on every reference case, tests/test_native_fmu.py)."""
    out = tmp_path_factory.mktemp("reproduce")
    done = harness(
        "reproduce", "--quick", "--fmu", str(native_fmu), "--out", str(out), "--no-progress"
    )
    return out, done


@pytest.mark.slow
def test_quick_reproduction_passes_every_comparison(quick):
    out, done = quick
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    comparison = pd.read_csv(out / "comparison.csv")
    assert len(comparison) >= 900
    assert comparison.within.all()
    assert set(comparison.table) == {f"E.{i}" for i in range(1, 20)}


@pytest.mark.slow
def test_quick_reproduction_writes_tables_figures_and_results(quick):
    out, _ = quick
    for number in range(1, 50):
        assert (out / "tables" / f"E_{number}.csv").is_file(), number
        assert (out / "tables" / f"E_{number}.md").is_file(), number
    results = pd.read_csv(out / "results.csv")
    assert len(results) == 30 + 600
    assert list(results.columns[: len(RESULT_COLUMNS)]) == RESULT_COLUMNS
    assert results.fmu_sha256.nunique() == 1
    for name in (
        "fig_mean_forces",
        "fig_dlc",
        "fig_fourth_power_p95",
        "fig_parameter_studies",
        "fig_comparison",
    ):
        assert (out / "figures" / f"{name}.png").stat().st_size > 20_000
    assert "within tolerance" in (out / "README.md").read_text()


@pytest.mark.slow
def test_rerun_is_resumed_from_the_stored_runs(quick, native_fmu):
    out, _ = quick
    start = time.perf_counter()
    done = harness(
        "reproduce", "--quick", "--fmu", str(native_fmu), "--out", str(out), "--no-progress"
    )
    assert done.returncode == 0
    assert time.perf_counter() - start < 90


@pytest.mark.slow
def test_ctrl_c_stops_reproduce_at_once_and_what_it_stored_is_right(quick, native_fmu, tmp_path):
    """It used to run on for 60 s after SIGINT and twice stored a run 1e-4 N off."""
    reference, _ = quick
    out = tmp_path / "interrupted"
    command = harness_command(
        "reproduce", "--quick", "--workers", 1, "--fmu", native_fmu, "--out", out, "--no-progress"
    )
    code, stderr, seconds, _ = interrupt(command, out / "runs", whole_group=False, after_runs=3)
    assert code == 130 and seconds < 5.0, stderr
    assert stderr.strip().splitlines()[-1].endswith("runs stored, resume with the same command")
    assert "Traceback" not in stderr
    stored = sorted((out / "runs").glob("*.json"))
    assert 3 <= len(stored) < 630
    for path in stored:
        ours = json.loads(path.read_text())["row"]
        clean = json.loads((reference / "runs" / path.name).read_text())["row"]
        assert {k: v for k, v in ours.items() if k != "wall_s"} == {
            k: v for k, v in clean.items() if k != "wall_s"
        }
    assert not (out / "comparison.csv").exists()  # no tables from a partial study


@pytest.mark.slow
def test_rough_roads_agree_within_the_measured_spread(truck_fmu, tmp_path):
    """IRI 10 at the extreme speeds, with the seed-spread tolerances of reference_data/.

    Mean forces are held to 0.5 % here instead of 0.3 %: at 120 km/h the published mean forces
    fall with roughness (rear left -0.19 % from IRI 0.5 to 10), a drift that a linear model
    with unilateral tyres cannot show (clipping only raises the mean), on top of our +0.09 %
    static offset (g = 9.81 against the source's 9.80). See docs/validation.md.
    """
    specs = [RunSpec(speed_kmh=v, iri=10, crossfall_pct=c) for v in (40, 120) for c in (0, 5)]
    store = ResultStore(tmp_path)
    keys, failures = execute(truck_fmu, specs, store, workers=2, progress=False)
    assert not failures
    comparison = compare(long_form(store.load(keys)))
    assert len(comparison) > 60
    forces = comparison.table.isin(["E.1", "E.2"])
    assert comparison[~forces].within.all(), comparison[~forces & ~comparison.within]
    assert (comparison[forces].difference.abs() < 0.005).all()


def test_comparison_rejects_a_model_that_is_off(tmp_path):
    """The same published numbers, 5 % high everywhere: forces and aggregates must fail."""
    published = pd.read_csv(ROOT / "reference_data" / "appendix_e.csv")
    family = {"E.1": "mean_force", "E.4": "dlc", "E.15": "normalised", "E.16": "pd"}
    ours = published[published.table.isin(family) & (published.iri <= 4)].copy()
    ours["family"] = ours.table.map(family)
    ours["value"] = ours.value * 1.05
    result = compare(ours)
    assert not result[result.table.isin(["E.1", "E.15"])].within.any()
    assert result[result.table == "E.4"].within.all()  # 5 % is inside the 8 % DLC tolerance


def test_contract_breach_is_named(tmp_path):
    fmu = build_test_fmu("BrokenTruck", tmp_path)
    with pytest.raises(ContractError) as error:
        FmuRunner(fmu)
    message = str(error.value)
    assert "missing output 'Fz_rr'" in message
    assert "'speed' is an input, the contract needs parameter" in message


def test_reproduce_refuses_a_missing_fmu(tmp_path):
    done = harness(
        "reproduce",
        "--quick",
        "--fmu",
        str(tmp_path / "none.fmu"),
        "--out",
        str(tmp_path / "o"),
        timeout=120,
    )
    assert done.returncode == 2 and "no FMU at" in done.stderr
