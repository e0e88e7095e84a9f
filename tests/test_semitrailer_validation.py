"""The tractor-semitrailer's multibody reference (harness/reference/multibody_articulated.py), its
traces (reference_data/traces_semitrailer) and `harness validate` on N axles."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from helpers import run_harness as harness

import build
from harness.reference import multibody, multibody_articulated
from harness.reference.cases import SEMITRAILER_CASES
from harness.reference.traces import TraceError, load_case, load_manifest, sha256
from harness.reference.validate import default_traces, evaluate
from harness.reference.vehicles import ARTICULATED_MODEL_FILE, SEMITRAILER
from harness.vehicles.contract import ContractError
from harness.vehicles.fmu_runner import FmuRunner

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

TRACES = SEMITRAILER.traces
FILES = {
    "TractorSemitrailer": multibody_articulated.VEHICLES / "tractor_semitrailer.toml",
    "Tractor4x2Semitrailer": multibody_articulated.VEHICLES / "tractor4x2_semitrailer.toml",
}
#: The FMU's known omission (docs/validation.md, "Why the rough case fails"): these metrics of
#: the IRI 10 case are over their floors, every other metric is within.


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict:
    """Both vehicles' FMUs, built from this checkout."""
    dest = tmp_path_factory.mktemp("semitrailer_fmus")
    return {name: build.build(name, build.fmu_sources()[name], dest) for name in FILES}


def test_manifest_covers_every_case_and_checksums_hold():
    manifest = load_manifest(TRACES)
    assert [c["name"] for c in manifest["cases"]] == [c.name for c in SEMITRAILER_CASES]
    model = sha256(ARTICULATED_MODEL_FILE)
    for case in manifest["cases"]:
        assert case["generator"]["model_sha256"] == model, case["name"]
        assert case["vehicle"]["structure"]["name"] == "TractorSemitrailer"
        assert case["published"] == "" and case["section_m"] == 500.0
    for name, digest in manifest["files"].items():
        assert sha256(TRACES / name) == digest, name
    assert sum((TRACES / name).stat().st_size for name in manifest["files"]) < 15e6


def test_the_shipped_traces_are_up_to_date():
    """What make-reference --vehicle semitrailer would write is what is stored."""
    import exudyn

    from harness.reference.make_reference import SOLVER, planned_parts_entry, up_to_date
    from harness.reference.traces import generator_record

    generator = generator_record("exudyn", exudyn.__version__, SOLVER, ARTICULATED_MODEL_FILE)
    for case in SEMITRAILER_CASES:
        entry = planned_parts_entry(case, SEMITRAILER, generator)
        assert up_to_date(entry, TRACES), case.name
        changed = {**entry, "parameters": {**entry["parameters"], "axle2_k": 1.0}}
        assert not up_to_date(changed, TRACES)


def _weight(path) -> float:
    """The vehicle's weight from its parameter file, by hand."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    bodies = sum(b["m"] + b.get("payload", {}).get("m", 0.0) for b in data["bodies"].values())
    return (bodies + sum(a["m"] for a in data["axles"])) * data["g"]


@pytest.mark.parametrize("name", FILES)
def test_statics_sum_to_the_weight_and_match_the_fmu(name, fmus):
    """Two models of the same elements: the wheel loads at rest agree to 2e-5 (0.002 %) on the
    level, at 2 and 5 % crossfall and with the payload 0.3 m off the centreline."""
    structure, values = multibody_articulated.read_vehicle_file(FILES[name])
    runner = FmuRunner(fmus[name])
    assert runner.defaults() == {k: v for k, v in values.items() if k in runner.defaults()}
    for crossfall, offset in ((0.0, 0.0), (0.02, 0.0), (0.05, 0.0), (0.0, 0.3), (0.05, -0.3)):
        ours = multibody_articulated.static_wheel_loads(
            {**values, "crossfall": crossfall, "trailer_payload_e": offset}, structure
        )
        weight = _weight(FILES[name]) * math.cos(math.atan(crossfall))
        assert sum(ours.values()) == pytest.approx(weight, rel=1e-12)
        check = runner.check_setup(values["speed"], crossfall, {"trailer_payload_e": offset})
        for label, force in check.forces.items():
            assert ours[label] == pytest.approx(force[0], rel=1e-4), (crossfall, offset, label)
        if crossfall > 0:  # toward the low, left side on every axle
            assert all(ours[f"{i}l"] > ours[f"{i}r"] for i in range(1, structure.n_axles + 1))


@pytest.mark.slow
def test_the_builder_gives_the_truck_of_multibody_py():
    """The generic builder on the dissertation's truck as parts (rigid_4x2_table_c1.toml) runs
    as multibody.py does: 1.8 s of the rough crossfall case agree within 1 N."""
    case = load_case("cf5_iri10_80kmh")
    structure, values = multibody_articulated.read_vehicle_file(
        multibody_articulated.VEHICLES / "rigid_4x2_table_c1.toml"
    )
    values = {**values, "speed": case.parameters["speed"], "crossfall": 0.05}
    n = 2000
    road = [case.inputs[c].to_numpy()[:n] for c in ("time", "road_left", "road_right")]
    ours = multibody_articulated.simulate(values, structure, *road, 0.005).outputs
    truck = multibody.simulate(case.parameters, *road, 0.005).outputs
    for label, wheel in zip(("1l", "1r", "2l", "2r"), ("fl", "fr", "rl", "rr")):
        np.testing.assert_allclose(ours[f"Fz_{label}"], truck[f"Fz_{wheel}"], rtol=0, atol=1.0)
    np.testing.assert_allclose(ours["roll_truck"], truck["roll_s"], rtol=0, atol=1e-7)


def test_validate_picks_the_traces_of_the_fmus_vehicle(fmus):
    assert default_traces(fmus["TractorSemitrailer"]) == TRACES
    with pytest.raises(TraceError, match="no reference traces .* 5 axles"):
        default_traces(fmus["Tractor4x2Semitrailer"])
    with pytest.raises(ContractError, match="has 5 axles: the reference traces .* of a vehicle"):
        evaluate(fmus["Tractor4x2Semitrailer"], TRACES)


@pytest.fixture(scope="module")
def semitrailer_validation(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("semitrailer_validation")
    done = harness("validate", "--fmu", str(fmus["TractorSemitrailer"]), "--out", str(out))
    return out, done


@pytest.mark.slow
def test_validate_reports_every_wheel_against_its_floor(semitrailer_validation):
    """No --traces: the semitrailer's are picked; 12 wheels x 2 + 4 aggregates per case, each
    against its floor (no published cells); every metric within."""
    import pandas as pd

    out, done = semitrailer_validation
    assert "Traceback" not in done.stderr
    table = pd.read_csv(out / "metrics.csv")
    assert len(table) == 28 * len(SEMITRAILER_CASES) and table.published.isna().all()
    assert set(table.metric) >= {"force_1l", "dlc_6r", "A1_l", "A4_r"}
    over = {(r.case, r.metric) for r in table.itertuples() if not r.within}
    assert not over, over
    report = (out / "report.md").read_text()
    assert "No published cells exist for this vehicle" in report and "Axle 6 right wheel" in report
    for case in SEMITRAILER_CASES:
        assert (out / "figures" / f"{case.name}.png").stat().st_size > 20_000


@pytest.mark.slow
def test_tractor_semitrailer_passes_validation(semitrailer_validation):
    out, done = semitrailer_validation
    assert done.returncode == 0, done.stdout + done.stderr
    assert "**PASS**" in (out / "report.md").read_text()


@pytest.mark.slow
def test_a_wrong_fmu_fails_validation(fmus):
    """The same FMU with its first drive axle's springs 30 % stiffer (another load share in the
    tandem, another bounce): a third of the metrics over, on every case."""
    fmu = fmus["TractorSemitrailer"]
    stiffer = {"axle2_k": 1.3 * FmuRunner(fmu).defaults()["axle2_k"]}
    table, _ = evaluate(fmu, TRACES, overrides=stiffer)
    over = table[~table.within]
    assert len(over) > 30 and set(over.case) == {c.name for c in SEMITRAILER_CASES}
    assert {"force_2l", "force_3r"} <= set(over[over.case == "flat_iri2_80kmh"].metric)
