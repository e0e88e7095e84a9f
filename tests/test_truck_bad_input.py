"""Bad input to Truck9DoF: clear errors naming the culprit, no NaN out, the process survives."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from helpers import STEP_80
from truck9dof_lib.parameters import PARAMETERS

from harness.fmu_runner import FmuRunError

POSITIVE = [p.name for p in PARAMETERS if p.must_be_positive]


def _initialised_instance(truck_fmu, name: str):
    """An instance driven by hand through fmpy, just out of initialisation, and its refs."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(truck_fmu))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(truck_fmu)),
        modelIdentifier="Truck9DoF",
        instanceName=name,
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("track", ["left", "right"])
def test_non_finite_road_is_discarded_with_a_message(truck_runner, bad, track):
    road = {"left": np.zeros(500), "right": np.zeros(500)}
    road[track][200] = bad
    with pytest.raises(FmuRunError, match=r"discard.*non-finite road input at t = 0\.09"):
        truck_runner.run(road["left"], road["right"], STEP_80)


def test_outputs_stay_finite_after_a_discarded_step(truck_fmu):
    """Drive the FMU by hand: the discarded step leaves the last good outputs in place."""
    fmu, vr = _initialised_instance(truck_fmu, "nan")
    fmu.doStep(0.0, 1e-3)
    before = fmu.getReal([vr["Fz_fl"], vr["roll_s"]])
    fmu.setReal([vr["road_left"]], [float("nan")])
    with pytest.raises(Exception, match="discard"):
        fmu.doStep(1e-3, 1e-3)
    assert fmu.getReal([vr["Fz_fl"], vr["roll_s"]]) == before
    fmu.setReal([vr["road_left"]], [0.0])
    fmu.doStep(1e-3, 1e-3)  # still usable
    assert np.isfinite(fmu.getReal([vr["Fz_fl"]])).all()
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_non_positive_parameter_fails_initialisation_naming_it(truck_runner, name, value):
    with pytest.raises(FmuRunError, match=rf"rejected its set-up.*parameter '{name}' must be > 0"):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, {name: value})


@pytest.mark.parametrize("crossfall", [0.151, -0.2, 1.0])
def test_crossfall_beyond_15_percent_is_refused(truck_runner, crossfall):
    with pytest.raises(FmuRunError, match="parameter 'crossfall'.*beyond"):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, {"crossfall": crossfall})


@pytest.mark.parametrize(
    "overrides",
    [{"h_s": 4.0}, {"k_f": 2e4, "k_r": 4e4}, {"spring_track_f": 0.4, "spring_track_r": 0.4}],
)
def test_roll_unstable_set_up_is_refused(truck_runner, overrides):
    with pytest.raises(FmuRunError, match="roll-unstable set-up.*overturning stiffness"):
        truck_runner.run(np.zeros(10), np.zeros(10), STEP_80, overrides)


def test_fixed_parameter_cannot_change_after_initialisation(truck_fmu):
    fmu, vr = _initialised_instance(truck_fmu, "fixed")
    fmu.setReal([vr["speed"]], [10.0])
    with pytest.raises(Exception, match="discard"):
        fmu.doStep(0.0, 1e-3)
    fmu.freeInstance()


def test_process_survives_many_failed_initialisations(truck_fmu):
    """pythonfmu releases a failed slave twice; the FMU guards against it. Prove no crash."""
    script = textwrap.dedent(f"""
        import gc, numpy as np
        from harness.fmu_runner import FmuRunner, FmuRunError
        runner = FmuRunner({str(truck_fmu)!r})
        for i in range(30):
            try:
                runner.run(np.zeros(5), np.zeros(5), 1e-3, {{"m_s": -1.0}})
            except FmuRunError:
                pass
            gc.collect()
        out = runner.run(np.zeros(2000), np.zeros(2000), 1e-3).outputs
        print("alive", round(out["Fz_fl"][-1]))
    """)
    from conftest import ROOT

    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "alive 30616" in done.stdout
