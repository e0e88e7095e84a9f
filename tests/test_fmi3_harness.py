"""The harness drives FMI 3.0 co-simulation vehicle FMUs (issue 16, section 4): each FMI 3.0
build in build/fmi3/ gives, through `FmuRunner`, `harness drive` and a `harness compare` cell,
the forces of its FMI 2.0 build in build/ to 1e-12 relative, and fails where it fails, with
the FMU's log.

Skipped, saying so, only where build/fmi3 holds no FMI 3.0 vehicle FMU."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import ROOT
from fmpy import read_model_description
from helpers import run_harness

from harness.vehicles.fmu_runner import FmuRunError, FmuRunner, FmuSetupError, file_sha256

BUILD = ROOT / "build"
FMI3 = BUILD / "fmi3"
#: Forces of the two builds, relative to the force (at least 1 kN); the same C core behind two
#: faces: measured identical.
RELATIVE_TOLERANCE = 1e-12


def _is_vehicle(path: Path) -> bool:
    """An FMU with the contract's road inputs (RoadProfile's FMI 3.0 build is a road)."""
    try:
        md = read_model_description(str(path), validate=False)
    except Exception:  # unreadable: let the test say what is wrong with it
        return True
    return any(v.name == "road_left" and v.causality == "input" for v in md.modelVariables)


def _fmi3_vehicles() -> list[Path]:
    return sorted(p for p in FMI3.glob("*.fmu") if _is_vehicle(p))


MISSING = (
    f"build/fmi3 is missing ({FMI3} holds no FMI 3.0 vehicle FMU): nothing to drive; the FMI 3.0"
    " builds of the native FMUs belong there"
)
VEHICLES = [pytest.param(p, id=p.stem) for p in _fmi3_vehicles()] or [
    pytest.param(None, id="build-fmi3-missing", marks=pytest.mark.skip(reason=MISSING))
]


def _twins(fmi3: Path) -> tuple[FmuRunner, FmuRunner]:
    fmi2 = BUILD / fmi3.name
    assert fmi2.is_file(), f"{fmi3} has no FMI 2.0 build at {fmi2}"
    three, two = FmuRunner(fmi3), FmuRunner(fmi2)
    assert (three.md.fmiVersion, two.md.fmiVersion) == ("3.0", "2.0")
    return three, two


def _relative_gap(a: dict, b: dict) -> float:
    return max(float(np.max(np.abs(a[k] - b[k]) / np.maximum(np.abs(b[k]), 1e3))) for k in b)


def _road(samples: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A rough dual-track road with a 15 mm kerb under the left track."""
    rng = np.random.default_rng(seed)
    left, right = np.cumsum(rng.normal(0, 4e-4, (2, samples)), axis=1)
    left[samples // 3 : samples // 3 + 40] += 0.015
    return left, right


@pytest.mark.parametrize("fmu", VEHICLES)
def test_an_fmi3_build_drives_as_its_fmi2_build(fmu):
    """Every output at every step, on a rough road with crossfall and, where the vehicle takes
    them, the road's crossfall and curvature; the same layout and static loads."""
    three, two = _twins(fmu)
    assert three.layout.road_inputs == two.layout.road_inputs
    assert three.layout.force_outputs == two.layout.force_outputs
    assert three.layout.geometry_inputs == two.layout.geometry_inputs
    assert three.defaults() == two.defaults()
    n, step = 4000, 4.5e-4
    left, right = _road(n)
    geometry = (np.linspace(0.0, 0.03, n), np.where(np.arange(n) > n // 2, 1 / 300, 0.0))
    outputs = two.output_names
    runs = [
        r.drive(left, right, step, 80 / 3.6, 0.02, outputs=outputs, geometry=geometry)
        for r in (three, two)
    ]
    assert runs[0].notes == runs[1].notes
    assert _relative_gap(runs[0].forces, runs[1].forces) <= RELATIVE_TOLERANCE
    assert _relative_gap(runs[0].outputs, runs[1].outputs) <= RELATIVE_TOLERANCE
    assert np.ptp(runs[1].forces[next(iter(runs[1].forces))]) > 1e3  # the road moved it
    static = [r.check_setup(80 / 3.6, 0.03).forces for r in (three, two)]
    assert _relative_gap(*static) <= RELATIVE_TOLERANCE


@pytest.mark.parametrize("fmu", VEHICLES)
def test_an_fmi3_build_fails_where_its_fmi2_build_fails_with_its_log(fmu):
    """A NaN road height in a step (the harness's own check bypassed) is a discard at that
    step; a speed of -1 m/s is refused at set-up. Both with the FMU's words."""
    three, two = _twins(fmu)
    road = np.zeros((200, 2))
    road[120, 0] = np.nan
    answers = []
    for runner in (three, two):
        with pytest.raises(FmuRunError) as failed:
            runner.run_inputs(("road_left", "road_right"), road, 1e-3, heights=0)
        with pytest.raises(FmuSetupError) as refused:
            runner.run_inputs(("road_left", "road_right"), road[:5], 1e-3, {"speed": -1.0})
        answers.append((str(failed.value), str(refused.value)))
    for (discarded, refused), version in zip(answers, ("3.0", "2.0")):
        where, said = discarded.split(" returned ", 1)
        assert where == f"{fmu.name} doStep at t = 0.12 s", version
        assert said.startswith("discard:") and "not a road height" in said, version
        assert refused.startswith(f"{fmu.name} rejected") and "speed" in refused, version
    assert answers[0][1].split(":")[0] == answers[1][1].split(":")[0]  # the same call refused


def _first_vehicle() -> Path:
    found = _fmi3_vehicles()
    if not found:
        pytest.skip(MISSING)
    truck = FMI3 / "Truck9DoFNative.fmu"
    return truck if truck in found else found[0]


CRITERIA = ("mean_fl", "dlc_fl", "mean_rr", "dlc_rr", "A4_L_p95", "A4_R_p95", "pd_A4_p95")


def _numbers(frame: pd.DataFrame) -> np.ndarray:
    """The row's numeric columns but the FMU's identity and the run's wall time, NaN (empty)
    columns dropped."""
    numbers = frame.drop(columns=["fmu_sha256", "wall_s"], errors="ignore")
    numbers = numbers.select_dtypes("number").dropna(axis=1)
    assert set(CRITERIA) <= set(numbers.columns)
    return numbers


def _largest_gap(three: pd.DataFrame, two: pd.DataFrame) -> float:
    a, b = _numbers(three), _numbers(two)
    assert list(a.columns) == list(b.columns)
    scale = np.maximum(np.abs(b.to_numpy()), 1e-300)
    return float(np.max(np.abs(a.to_numpy() - b.to_numpy()) / scale))


def test_harness_drive_with_an_fmi3_fmu_gives_the_fmi2_criteria(tmp_path):
    fmu = _first_vehicle()
    road = tmp_path / "road.csv"
    left, right = _road(8000)  # 80 m at 10 mm
    x = np.arange(8000) * 0.01
    pd.DataFrame({"x": x, "left": left - left[0], "right": right - right[0]}).to_csv(
        road, index=False
    )
    rows = []
    for path, name in ((fmu, "fmi3"), (BUILD / fmu.name, "fmi2")):
        out = tmp_path / f"{name}.csv"
        done = run_harness("drive", "--road", road, "--fmu", path, "--crossfall", "2", "--out", out)
        assert done.returncode == 0, done.stderr
        rows.append(pd.read_csv(out))
    assert rows[0].fmu_sha256[0] == file_sha256(fmu)
    assert _largest_gap(*rows) <= RELATIVE_TOLERANCE


def test_a_compare_cell_of_an_fmi3_fmu_against_its_fmi2_build(tmp_path):
    """One cell of `harness compare` with both builds: the same criteria in both rows."""
    fmu = _first_vehicle()
    out = tmp_path / "compare"
    done = run_harness(
        "compare", "--fmu", fmu, "--fmu", BUILD / fmu.name, "--out", out,
        "--speeds", "80", "--iris", "2", "--crossfalls", "2", "--seeds", "0",
        "--length", "30", "--workers", "1", "--no-progress", "--no-validation",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    results = pd.read_csv(out / "results.csv")
    three, two = (results[results.fmu_sha256 == file_sha256(p)] for p in (fmu, BUILD / fmu.name))
    assert len(three) == len(two) == 1
    assert _largest_gap(three, two) <= RELATIVE_TOLERANCE
