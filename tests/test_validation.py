"""Reference traces and `harness validate`: integrity, the truck passes, nonsense fails."""

from __future__ import annotations

import shutil

import pytest
from conftest import ROOT
from helpers import build_test_fmu as build_fmu
from helpers import run_harness as harness

from harness.reference.cases import CASES
from harness.reference.traces import TRACES, TraceError, load_case, load_manifest, sha256


def build_test_fmu(name: str, dest) -> str:
    return build_fmu(name, dest, ("StaticTruck.py",) if name == "NaNTruck" else ())


def test_manifest_covers_every_case_and_checksums_hold():
    manifest = load_manifest()
    assert [c["name"] for c in manifest["cases"]] == [c.name for c in CASES]
    model_sha256 = sha256(ROOT / "harness" / "reference" / "multibody.py")
    for case in manifest["cases"]:
        assert case["generator"]["tool"] == "exudyn"
        assert case["generator"]["model_sha256"] == model_sha256, case["name"]
    for name, digest in manifest["files"].items():
        assert sha256(TRACES / name) == digest, name
    total = sum((TRACES / name).stat().st_size for name in manifest["files"])
    assert total < 50e6


def test_a_changed_trace_is_refused(tmp_path):
    copy = tmp_path / "traces"
    shutil.copytree(TRACES, copy)
    path = copy / "cf2_iri2_80kmh_ref.csv"
    text = path.read_text().splitlines()
    text[100] = text[100].replace("3", "4", 1)
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(TraceError, match="does not match its sha256"):
        load_case("cf2_iri2_80kmh", copy)


def test_reference_statics_agree_with_the_published_loads():
    """The multibody model's level-road and crossfall loads: Tables E.1-E.2 within 0.3 %."""
    case = load_case("cf2_iri2_80kmh")
    first = case.reference.iloc[0]
    assert first.Fz_fl == pytest.approx(32050, rel=3e-3)
    assert first.Fz_fr == pytest.approx(29125, rel=3e-3)
    assert first.Fz_rl == pytest.approx(41540, rel=3e-3)
    assert first.Fz_rr == pytest.approx(36516, rel=3e-3)


@pytest.fixture(scope="module")
def truck_validation(truck_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    return out, harness("validate", "--fmu", str(truck_fmu), "--out", str(out))


@pytest.mark.slow
def test_truck9dof_passes_validation(truck_validation):
    out, done = truck_validation
    assert done.returncode == 0, done.stdout + done.stderr
    report = (out / "report.md").read_text()
    for table in ("D.1", "D.2", "D.3", "D.4", "D.5", "D.6", "D.7", "D.8"):
        assert f"Table {table}" in report
    assert "**PASS**" in report and "300 mm eccentric load" in report
    html = (out / "report.html").read_text()
    assert "<table>" in html and html.count("<img") == len(CASES)
    for case in CASES:
        assert (out / "figures" / f"{case.name}.png").stat().st_size > 20_000


@pytest.mark.slow
def test_static_nonsense_fails_validation(tmp_path):
    fmu = build_test_fmu("StaticTruck", tmp_path)
    done = harness("validate", "--fmu", fmu, "--out", str(tmp_path / "out"))
    assert done.returncode == 1
    assert "over their limit" in done.stdout and "force_fl" in done.stderr


def test_non_finite_output_fails_validation(tmp_path):
    fmu = build_test_fmu("NaNTruck", tmp_path)
    done = harness("validate", "--fmu", fmu, "--out", str(tmp_path / "out"))
    assert done.returncode == 1 and "non-finite Fz_fl" in done.stderr


def test_contract_breach_fails_validation(tmp_path):
    fmu = build_test_fmu("BrokenTruck", tmp_path)
    done = harness("validate", "--fmu", fmu, "--out", str(tmp_path / "out"))
    assert done.returncode == 1 and "breaks the interface contract" in done.stderr
