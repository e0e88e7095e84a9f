"""FMI compliance of Truck9DoF: validators, units, contract, reproducible build, libcosim."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys

from conftest import ROOT
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import build
from harness.vehicles.contract import DIAGNOSTICS, TYRE_FORCES, check_contract


def test_fmpy_validation_reports_nothing(truck_fmu):
    assert validate_fmu(str(truck_fmu)) == []


def test_fmutool_check_is_clean(truck_fmu):
    fmutool = shutil.which("fmutool") or str(ROOT / ".venv" / "bin" / "fmutool")
    done = subprocess.run(
        [fmutool, "-input", str(truck_fmu), "-check"], capture_output=True, text=True, timeout=120
    )
    report = done.stdout + done.stderr
    assert done.returncode == 0, report
    assert "compliant with FMI-2.0" in report
    assert "No semantic error" in report
    assert not re.search(r"\bERROR\b", report), report


def test_every_variable_has_a_unit_and_description(truck_fmu):
    md = read_model_description(str(truck_fmu))
    defined = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.unit in defined, v.name
        assert v.description, v.name
    assert md.defaultExperiment.stepSize and md.defaultExperiment.stopTime
    names = {v.name for v in md.modelVariables}
    assert {"Fz_fl", "liftoff_time", "road_left", "speed", "C_c", "eccentricity"} <= names


def test_follows_the_interface_contract(truck_fmu):
    check = check_contract(read_model_description(str(truck_fmu)), truck_fmu.name)
    assert check.diagnostics == DIAGNOSTICS and check.has_liftoff
    assert TYRE_FORCES == ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")


def test_build_is_reproducible(truck_fmu, tmp_path):
    again = build.build("Truck9DoF", build.fmu_sources()["Truck9DoF"], tmp_path)
    assert build.sha256(again) == build.sha256(truck_fmu)


def test_fmpy_example_of_the_readme_runs(truck_fmu):
    done = subprocess.run(
        [sys.executable, str(ROOT / "docs" / "examples" / "run_with_fmpy.py"), str(truck_fmu)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert not done.stderr  # no warning (a missing input)
    forces = [float(v) for v in done.stdout.split(":")[-1].split()]
    assert forces[0] > forces[1] > 0  # the left wheel on the 10 mm step carries more
    # The README prints what the example gives: at 0.5 ms, as the libcosim example runs.
    printed = re.search(r"\n    (t = 1\.0 s, Fz_fl.*)\n", (ROOT / "README.md").read_text())[1]
    assert done.stdout.strip() == printed
