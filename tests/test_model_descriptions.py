"""What every FMU's modelDescription.xml declares, checked against what the FMU does.

- One variable naming convention and one list of log categories across all FMUs.
- min/max on every range-checked variable: a value beyond a declared bound is refused, and a
  parameter that refuses an absurd value declares a bound that excludes it.
- RoadProfile's DefaultExperiment plays its whole road, with step words written short.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pandas as pd
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from helpers import CATEGORIES

from harness.toolchain.road_fmu import DEFAULT_SPEED_M_S


@pytest.fixture(scope="module")
def every_fmu(vehicle_fmus, native_fmus) -> dict:
    return {**vehicle_fmus, **native_fmus}


def _root(fmu) -> ET.Element:
    with zipfile.ZipFile(fmu) as archive:
        return ET.fromstring(archive.read("modelDescription.xml"))


def test_one_naming_convention_and_one_list_of_log_categories(every_fmu):
    for name, fmu in every_fmu.items():
        root = _root(fmu)
        assert root.get("variableNamingConvention") == "flat", name
        assert [c.get("name") for c in root.iterfind("LogCategories/Category")] == CATEGORIES, name


class _Trial:
    """One instance, reset between trials: does exitInitializationMode take a parameter value?"""

    def __init__(self, fmu) -> None:
        self.md = read_model_description(str(fmu))
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=extract(str(fmu)),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
        )
        self.slave.instantiate()

    def accepts(self, vr: int, value: float) -> bool:
        self.slave.reset()
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        try:
            self.slave.setReal([vr], [value])
            self.slave.exitInitializationMode()
        except FMICallException:
            return False
        return True

    def close(self) -> None:
        self.slave.freeInstance()


@pytest.mark.parametrize("name", ["Truck9DoF", "QuarterCar", "TractorSemitrailerNative"])
def test_declared_ranges_are_where_the_fmu_refuses(every_fmu, name):
    trial = _Trial(every_fmu[name])
    try:
        for variable in trial.md.modelVariables:
            if variable.causality != "parameter":
                continue
            low, high = variable.min, variable.max
            low = -np.inf if low is None else float(low)
            high = np.inf if high is None else float(high)
            for bound, outward in ((high, 1.0), (low, -1.0)):
                if np.isfinite(bound):
                    beyond = bound + outward * 0.5 * max(1.0, abs(bound))
                    assert not trial.accepts(variable.valueReference, beyond), (
                        variable.name,
                        beyond,
                    )
            for absurd in (1e30, -1e30):
                if not trial.accepts(variable.valueReference, absurd):
                    assert not low <= absurd <= high, f"{variable.name} refuses {absurd}: no bound"
    finally:
        trial.close()


def test_road_default_experiment_plays_the_whole_road_in_short_words(native_fmus):
    fmu = native_fmus["RoadProfile"]
    experiment = _root(fmu).find("DefaultExperiment")
    with zipfile.ZipFile(fmu) as archive:
        x = pd.read_csv(io.BytesIO(archive.read("resources/profile.csv")))["x"].to_numpy()
    assert float(experiment.get("stopTime")) * DEFAULT_SPEED_M_S == pytest.approx(x[-1] - x[0])
    step = experiment.get("stepSize")
    assert step == "0.00045" and float(step) == pytest.approx(0.01 / DEFAULT_SPEED_M_S)
