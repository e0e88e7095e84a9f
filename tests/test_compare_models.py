"""`harness compare`: the command end to end on a tiny grid, and the FMUs it must refuse or tell
apart (the comparison table's statistics: test_paired_statistics.py)."""

from __future__ import annotations

import re
import shutil
import zipfile

import pandas as pd
import pytest
from helpers import build_test_fmu, run_harness

from harness.model_compare.grid import DEFAULT_SEEDS, VARIANTS, compare_specs, default_cells
from harness.model_compare.table import CELL, CRITERIA

TINY = ("--speeds", "80", "--iris", "2", "--crossfalls", "0,5", "--seeds", "0,1")


def test_the_default_grid_spans_what_decides_the_answer():
    """Speed 40-120 km/h, IRI 0.5-8, crossfall 0-5 %, soft/base/stiff springs, CoG 1.5/2/2.5 m,
    on ten seeds: each level in at least three cells, without the whole product."""
    cells = default_cells()
    assert {c.speed_kmh for c in cells} == {40, 60, 80, 100, 120}
    assert {c.iri for c in cells} == {0.5, 2, 4, 8}
    assert {c.crossfall_pct for c in cells} == {0, 2, 5}
    assert set(VARIANTS) == {c.variant for c in cells} and len(cells) == 51
    assert VARIANTS["soft"] == {"k_f": 1e5, "k_r": 2e5} and VARIANTS["h_s 2.5 m"] == {"h_s": 2.5}
    specs = compare_specs(cells, DEFAULT_SEEDS, {"m_s": 1e4}, "source", 1000)
    assert len(specs) == 510 and len(DEFAULT_SEEDS) >= 10
    soft = next(s for s in specs if s.variant == "soft")
    assert dict(soft.overrides) == {"k_f": 1e5, "k_r": 2e5, "m_s": 1e4}
    quick = default_cells(quick=True)  # the stiff suspension too: where the quarter car is off
    assert len(quick) < len(cells) / 3
    assert {c.variant for c in quick} == {"base", "soft", "stiff", "h_s 2.5 m"}


#: Four models of three FMUs: a quarter car on the truck's and on rigid-body loads, the textbook
#: half car, the truck.
TINY_MODELS = (
    ("QuarterCar", ()),
    ("QuarterCar", ("--with", "static_loads=rigid")),
    ("PitchPlane", ("--with", "half_car=textbook")),
    ("Truck9DoF", ()),
)
LABELS = ("QuarterCar", "QuarterCar (static_loads=rigid)", "PitchPlane (half_car=textbook)")


@pytest.fixture(scope="module")
def tiny(vehicle_fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    args = [a for name, more in TINY_MODELS for a in ("--fmu", str(vehicle_fmus[name]), *more)]
    done = run_harness(
        "compare", *args, *TINY, "--length", "200", "--out", str(out), "--no-progress"
    )
    return out, done


@pytest.mark.slow
def test_compare_end_to_end_answers_future_work_5(tiny):
    out, done = tiny
    assert done.returncode == 0, done.stderr[-3000:]
    table = pd.read_csv(out / "comparison.csv")
    assert list(dict.fromkeys(table.model)) == [*LABELS, "Truck9DoF"]
    assert len(table) == 4 * 2 * len(CRITERIA)  # models x cells x criteria
    truck = table[table.model == "Truck9DoF"]
    assert (truck.difference == 0).all() and (truck.verdict == "baseline").all()
    results = pd.read_csv(out / "results.csv")
    assert len(results) == 4 * 2 * 2 and set(results.model) == set(table.model)
    rigid = results[results.model == LABELS[1]]
    assert (rigid.overrides.str.contains('"static_loads": 2.0')).all()
    # Rigid-body loads miss the roll's share of the transfer: the low side's damage is far low.
    damage = table[(table.criterion == "A4_L_p95") & (table.crossfall_pct == 5)]
    by_model = damage.set_index("model")
    assert by_model.loc[LABELS[1], "ci_high"] < -5.0  # 2 seeds: t(0.975, 1) = 12.7
    assert abs(by_model.loc[LABELS[0], "difference"]) < 2.0  # on the truck's own loads
    # The first paragraph answers yes or no per model, beside each model's validation.
    report = (out / "report.md").read_text()
    first = report.split("\n\n")[1]
    assert first.startswith("**Future Work 5**") and "The answer: " in first
    summary = first[first.index("The answer: ") :]
    clause = next(c for c in summary.split("; **") if f"{LABELS[1]} (" in c)
    assert "crossfall 5 %" in clause  # where rigid-body loads fail, named
    for label in LABELS:  # each model's validation beside its answer, as in its table row
        over, metrics = re.search(
            rf"\| {re.escape(label)} \| FAIL \| (\d+) of (\d+) \|", report
        ).groups()
        assert f"{label} (validation: {over} of {metrics} metrics over their limits)" in summary
    row = by_model.loc[LABELS[1]]
    details = report.split("\n\n")[2]
    assert details.startswith(f"- {LABELS[0]}: answers in ")
    assert f"{row.difference:+.1f} % [{row.ci_low:+.1f}, {row.ci_high:+.1f}]" in details
    # Validation of each model: the truck passes, the models without roll do not.
    assert "| Truck9DoF | pass |" in report
    assert "| QuarterCar | FAIL |" in report
    assert (out / "validation" / "QuarterCar_static_loads_rigid" / "report.html").is_file()
    assert (out / "report.html").stat().st_size > 5000
    for figure in ("fig_A4_L_p95_N4", "fig_answer", "fig_exponents", "fig_F4_p95_rl"):
        assert (out / "figures" / f"{figure}.png").stat().st_size > 20_000, figure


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
    assert done.returncode == 2 and "needs two models or more" in done.stderr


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


@pytest.mark.slow
def test_weigh_in_motion_loads_per_cell_carry_each_run(vehicle_fmus, tmp_path):
    """--per-cell sets FMU parameters per grid cell: a quarter car on given loads for each
    crossfall stands on them (its mean tyre force is the static load: the road's part has mean
    0 on a linear model that never lifts off)."""
    loads = pd.DataFrame(
        {
            "crossfall_pct": [0, 5],
            "Fz_given_fl": [30e3, 34e3],
            "Fz_given_fr": [30e3, 27e3],
            "Fz_given_rl": [39e3, 45e3],
            "Fz_given_rr": [39e3, 33e3],
        }
    )
    table = tmp_path / "wim.csv"
    loads.to_csv(table, index=False)
    quarter, truck = vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]
    given = ("--with", "static_loads=given", "--per-cell", table)
    out = tmp_path / "out"
    done = run_harness(
        "compare", "--fmu", quarter, *given, "--fmu", truck, *TINY, "--length", "200",
        "--out", out, "--no-validation", "--no-progress", timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    results = pd.read_csv(out / "results.csv")
    ours = results[results.model == "QuarterCar (static_loads=given, per cell: wim.csv)"]
    for row in loads.itertuples():
        cell = ours[ours.crossfall_pct == row.crossfall_pct]
        assert cell.mean_fl.to_numpy() == pytest.approx(row.Fz_given_fl, rel=2e-3)
        assert cell.mean_rr.to_numpy() == pytest.approx(row.Fz_given_rr, rel=2e-3)
    by_name = tmp_path / "named.csv"  # one row for every cell, a code by its name
    by_name.write_text("static_loads,Fz_given_fl\nrigid,31000\n")
    named = run_harness(
        "compare", "--fmu", quarter, "--per-cell", by_name, "--fmu", truck, *TINY,
        "--length", "100", "--out", tmp_path / "o3", "--no-validation", "--no-progress",
        timeout=300,
    )  # fmt: skip
    assert named.returncode == 0, named.stderr[-2000:]
    runs = pd.read_csv(tmp_path / "o3" / "results.csv")
    assert (
        runs[runs.model.str.startswith("QuarterCar (")]
        .overrides.str.contains('"static_loads": 2.0')
        .all()
    )
    loads.iloc[:1].to_csv(table, index=False)  # no row for 5 %
    again = run_harness(
        "compare", "--fmu", quarter, *given, "--fmu", truck, *TINY, "--out", tmp_path / "o2"
    )
    assert again.returncode == 2 and "no row for the cell crossfall_pct 5" in again.stderr


@pytest.mark.parametrize(
    "options, words",
    [
        (("--with", "static_loads=bogus"), "not a number (or one of its codes' names: truck,"),
        (("--with", "static_loads"), "expected NAME=VALUE"),
        (("--with", "no_such=1"), "has no parameter named no_such"),
        (("--with", "speed=20"), "'speed' has its own option"),
        (("--with", "half_car=textbook"), "has no parameter named half_car"),
        (("--per-cell", "missing.csv"), "not a readable CSV"),
        (("--per-cell", "{two_rows}"), "without cell columns"),
        (("--per-cell", "{speed}"), "column 'speed' is set by the grid (--speeds)"),
        (("--with", "k_f=3e5", "--variants", "base,soft"), "which the grid's set-up 'soft' varies"),
        (("--tolerance", "inf"), "--tolerance inf: must be a number > 0"),
    ],
)
def test_a_models_bad_settings_are_refused_before_any_run(vehicle_fmus, tmp_path, options, words):
    quarter, truck = vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]
    files = {"two_rows": "Fz_given_fl\n30000\n31000\n", "speed": "crossfall_pct,speed\n0,20\n"}
    for name, text in files.items():
        (tmp_path / f"{name}.csv").write_text(text)
    options = [o.format(**{n: tmp_path / f"{n}.csv" for n in files}) for o in options]
    done = run_harness(
        "compare", "--fmu", quarter, *options, "--fmu", truck, *TINY, "--out", tmp_path / "o"
    )
    assert done.returncode == 2 and words in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "o").exists()


def test_settings_before_any_fmu_and_one_model_given_twice_are_refused(vehicle_fmus, tmp_path):
    quarter, truck = vehicle_fmus["QuarterCar"], vehicle_fmus["Truck9DoF"]
    early = run_harness("compare", "--with", "static_loads=1", "--fmu", truck, "--out", tmp_path)
    assert early.returncode == 2 and "give it after the --fmu it belongs to" in early.stderr
    same = ("--fmu", quarter, "--with", "static_loads=rigid")
    twice = run_harness("compare", *same, *same, "--fmu", truck, "--out", tmp_path / "o")
    assert twice.returncode == 2 and "the same FMU with the same settings" in twice.stderr
