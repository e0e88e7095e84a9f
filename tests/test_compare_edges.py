"""`harness compare` at its edges: one road seed (no seed spread to test against), an --out
folder holding another command's or a user's files, and a validation interrupted by Ctrl-C."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import signal
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest
from helpers import run_harness, sweep_command

from harness import cli
from harness.model_compare import validation
from harness.runs import sweep

GRID = ("--speeds", "80", "--iris", "2", "--crossfalls", "0,2", "--length", "100")
OUTPUTS = ("report.md", "report.html", "comparison.csv")


def compare_args(fmus: list[Path], out: Path, *options: str) -> list:
    fmu_options = [a for fmu in fmus for a in ("--fmu", fmu)]
    return ["compare", *fmu_options, *GRID, "--out", out, "--no-progress", *options]


@pytest.mark.slow
def test_one_seed_is_said_once_on_stderr_and_in_the_report(vehicle_fmus, tmp_path):
    fmus = [vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]]
    args = compare_args(fmus, tmp_path, "--seeds", "0", "--workers", "1", "--no-validation")
    done = run_harness(*args, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("seed-to-seed spread is unknown") == 1
    assert "warning: with one road seed" in done.stderr and "at least 2 seeds" in done.stderr
    for name in ("report.md", "report.html"):
        report = (tmp_path / name).read_text()
        assert "Significance: with one road seed the seed-to-seed spread is unknown" in report
        assert "cells) differ at 95 %" not in report
    table = pd.read_csv(tmp_path / "comparison.csv", keep_default_na=False)
    model = table[table.model == "QuarterCar"]
    assert (model.differs == "").all() and (model.verdict == "untested (one seed)").all()


@pytest.mark.parametrize("name", ["report.md", "report.html", "comparison.csv", "results.csv"])
def test_a_folder_with_files_compare_did_not_write_is_refused_before_any_run(
    truck_fmu, vehicle_fmus, tmp_path, name
):
    own = tmp_path / name
    own.write_text("my own notes\n")
    done = run_harness(*compare_args([vehicle_fmus["QuarterCar"], truck_fmu], tmp_path))
    assert done.returncode == 2
    assert done.stderr.startswith(f"error: --out {tmp_path}: {own} was not written by compare")
    assert "compare.json" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert own.read_text() == "my own notes\n" and not (tmp_path / "runs").exists()


@pytest.mark.slow
def test_a_sweeps_results_are_not_overwritten(truck_fmu, vehicle_fmus, tmp_path):
    swept = run_harness(*sweep_command(truck_fmu, tmp_path)[3:], timeout=300)
    assert swept.returncode == 0, swept.stderr
    results = (tmp_path / "results.csv").read_bytes()
    runs = sorted((tmp_path / "runs").iterdir())
    done = run_harness(*compare_args([vehicle_fmus["QuarterCar"], truck_fmu], tmp_path))
    assert done.returncode == 2 and f"{tmp_path / 'results.csv'} was not written" in done.stderr
    assert (tmp_path / "results.csv").read_bytes() == results
    assert sorted((tmp_path / "runs").iterdir()) == runs


@contextlib.contextmanager
def in_process() -> Iterator:
    """cli.main in this process, stdout dropped and stderr returned; the signal handlers it
    installs are put back afterwards."""
    saved = {number: signal.getsignal(number) for number in (signal.SIGINT, signal.SIGTERM)}

    def run(*argv) -> tuple[int, str]:
        stderr = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
            code = cli.main([str(a) for a in argv])
        return code, stderr.getvalue()

    try:
        yield run
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)


REAL_EVALUATE = validation.evaluate
#: Each FMU's validation metrics, computed once per test session (they are deterministic).
EVALUATED: dict[Path, tuple] = {}


class CountedValidations:
    """validation.evaluate, counting the FMUs it is asked for, and raising KeyboardInterrupt
    (what Ctrl-C raises) when asked for the one named stop_at."""

    def __init__(self, stop_at: str | None = None) -> None:
        self.calls: list[str] = []
        self.stop_at = stop_at

    def __call__(self, fmu: Path, vehicle_file: Path | None = None, overrides=None):
        self.calls.append(fmu.stem)
        if fmu.stem == self.stop_at:
            raise KeyboardInterrupt
        if fmu not in EVALUATED:
            EVALUATED[fmu] = REAL_EVALUATE(fmu, vehicle_file=vehicle_file, overrides=overrides)
        return EVALUATED[fmu]


def compare_validated(fmus: list[Path], out: Path, counted: CountedValidations) -> tuple[int, str]:
    """compare on the two-seed tiny grid, in this process, through counted validations."""
    with pytest.MonkeyPatch.context() as patch, in_process() as run:
        patch.setattr(validation, "evaluate", counted)
        return run(*compare_args(fmus, out, "--seeds", "0,1", "--workers", "1"))


@pytest.fixture(scope="module")
def resumed(vehicle_fmus, tmp_path_factory):
    """compare interrupted in the validation of its second model and run again, and the same
    compare uninterrupted in another folder: (exit codes, stderrs, validation calls, folders)."""
    fmus = [vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]]
    out, whole = tmp_path_factory.mktemp("resumed"), tmp_path_factory.mktemp("whole")
    codes, stderrs, calls = [], [], []
    for folder, stop_at in ((out, "Truck9DoF"), (out, None), (whole, None)):
        counted = CountedValidations(stop_at)
        code, stderr = compare_validated(fmus, folder, counted)
        codes.append(code)
        stderrs.append(stderr)
        calls.append(counted.calls)
    return codes, stderrs, calls, out, whole


@pytest.mark.slow
def test_a_rerun_after_ctrl_c_reuses_the_finished_validations(resumed):
    codes, stderrs, calls, out, whole = resumed
    assert codes == [130, 0, 0], stderrs
    assert "interrupted; 1 of 2 validations stored, resume with the same command" in stderrs[0]
    assert calls == [["QuarterCar", "Truck9DoF"], ["Truck9DoF"], ["QuarterCar", "Truck9DoF"]]
    assert "QuarterCar: validation stored earlier, reused" in stderrs[1]
    for name in OUTPUTS:
        assert (out / name).read_text() == (whole / name).read_text(), name
    assert "| QuarterCar | FAIL |" in (out / "report.md").read_text()


@pytest.mark.slow
def test_a_damaged_stored_validation_is_named_and_computed_again(resumed, vehicle_fmus, tmp_path):
    *_, out, whole = resumed
    shutil.copytree(out, tmp_path, dirs_exist_ok=True)
    damaged = next(
        path
        for path in (tmp_path / "validation" / "runs").glob("*.json")
        if "QuarterCar" in json.loads(path.read_text())["row"]["report"]
    )
    damaged.write_text(damaged.read_text()[:-20])
    counted = CountedValidations()
    fmus = [vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]]
    code, stderr = compare_validated(fmus, tmp_path, counted)
    assert code == 0, stderr
    assert f"warning: {damaged}: it is not valid JSON" in stderr
    assert "the validation is computed again" in stderr
    assert counted.calls == ["QuarterCar"]
    assert (tmp_path / "report.md").read_text() == (whole / "report.md").read_text()


@pytest.mark.slow
def test_compares_own_folder_is_refused_once_a_user_edits_its_report(
    resumed, vehicle_fmus, tmp_path
):
    *_, out, _ = resumed
    shutil.copytree(out, tmp_path, dirs_exist_ok=True)
    report = tmp_path / "report.md"
    report.write_text(report.read_text() + "\nMy conclusions.\n")
    edited = report.read_text()
    done = run_harness(
        *compare_args([vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]], tmp_path)
    )
    assert done.returncode == 2
    assert f"{report} was not written by compare (its sha256 is not among those" in done.stderr
    assert report.read_text() == edited


@pytest.mark.slow
def test_vehicles_of_different_axle_counts_compare_per_wheel_path(vehicle_fmus, tmp_path):
    """A 6-axle semitrailer against the 4x2 truck: only the per-path criteria are compared
    (each vehicle normalised by its own static aggregate, the absolute damage beside), and the
    report says so instead of answering Future Work 5."""
    out = tmp_path / "cmp"
    fmus = [vehicle_fmus["TractorSemitrailer"], vehicle_fmus["Truck9DoF"]]
    args = compare_args(fmus, out, "--seeds", "0,1", "--no-validation")
    done = run_harness(*args, timeout=900)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(out / "comparison.csv")
    criteria = set(table.criterion)
    assert {"A4_L_p95", "pd_A4_p95", "A4_L_p95_N4"} <= criteria
    assert not any(c.startswith(("mean_", "dlc_")) for c in criteria)
    results = pd.read_csv(out / "results.csv")
    assert set(results.groupby("model").axles.first()) == {6, 2}
    absolute = table[(table.criterion == "A4_L_p95_N4") & (table.model == "TractorSemitrailer")]
    assert (absolute.difference > 0).all()  # 42 t on six axles does more damage per pass
    report = (out / "report.md").read_text()
    assert "compared per wheel path" in report and "Future Work 5" not in report.split("\n\n")[1]


@pytest.mark.slow
def test_a_six_and_a_five_axle_vehicle_compare_per_path_and_a_missing_reference_is_said(
    vehicle_fmus, tmp_path
):
    """Axle 4 of the 5-axle semitrailer is its first trailer axle, of the 6-axle one its
    second: their per-wheel columns share names, not axles, so only the paths are compared. The
    5-axle vehicle has no reference traces: its validation says so, and compare goes on."""
    out = tmp_path / "cmp"
    fmus = [vehicle_fmus["Tractor4x2Semitrailer"], vehicle_fmus["TractorSemitrailer"]]
    done = run_harness(*compare_args(fmus, out, "--seeds", "0,1"), timeout=900)
    assert done.returncode == 0, done.stderr
    criteria = set(pd.read_csv(out / "comparison.csv").criterion)
    assert "pd_A4_p95" in criteria
    assert not any(c.startswith(("mean_", "dlc_")) for c in criteria)
    report = (out / "report.md").read_text()
    assert "could not run" in report and "no reference traces" in report


class StopAtRun:
    """sweep's run_one, raising KeyboardInterrupt (what Ctrl-C raises) at its nth call."""

    def __init__(self, nth: int) -> None:
        self.nth, self.calls = nth, 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        if self.calls == self.nth:
            raise KeyboardInterrupt
        return REAL_RUN_ONE(*args, **kwargs)


REAL_RUN_ONE = sweep.run_one


def test_ctrl_c_in_the_second_models_runs_counts_the_whole_command(vehicle_fmus, tmp_path):
    """Issue 25, item 16: Ctrl-C in the second model's runs said "1 of 4 runs stored" (that
    model's sweep) with 5 of the command's 8 stored."""
    fmus = [vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]]
    args = compare_args(fmus, tmp_path, "--seeds", "0,1", "--workers", "1", "--no-validation")
    with pytest.MonkeyPatch.context() as patch, in_process() as run:
        patch.setattr(sweep, "run_one", StopAtRun(6))
        code, stderr = run(*args)
    stored = len(list((tmp_path / "runs").glob("*.json")))
    assert code == 130 and stored == 5, stderr
    assert stderr.strip().splitlines()[-1] == (
        "interrupted; 5 of 8 runs stored, resume with the same command"
    ), stderr
