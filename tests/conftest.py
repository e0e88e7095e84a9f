"""Shared fixtures: the FMUs are built from the current sources once per test session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "fmu_src"))

import build  # noqa: E402


@pytest.fixture(scope="session")
def truck_fmu(tmp_path_factory) -> Path:
    """Truck9DoF.fmu built from this checkout (never a stale build/ copy)."""
    dest = tmp_path_factory.mktemp("fmu")
    return build.build("Truck9DoF", build.fmu_sources()["Truck9DoF"], dest)


@pytest.fixture(scope="session")
def vehicle_fmus(tmp_path_factory, truck_fmu) -> dict[str, Path]:
    """Every project FMU built from this checkout, Truck9DoF's being truck_fmu."""
    dest = tmp_path_factory.mktemp("vehicles")
    built = {"Truck9DoF": truck_fmu}
    for name, script in build.fmu_sources().items():
        if name not in built:
            built[name] = build.build(name, script, dest)
    return built


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    """Truck9DoFNative.fmu, generated and compiled from this checkout."""
    return build.build_native("Truck9DoFNative", tmp_path_factory.mktemp("native"))


@pytest.fixture(scope="session")
def truck_runner(truck_fmu):
    from harness.fmu_runner import FmuRunner

    return FmuRunner(truck_fmu)


@pytest.fixture(scope="session")
def road_fmu(tmp_path_factory) -> Path:
    """RoadProfile.fmu compiled from this checkout, shipping build.py's default road."""
    return build.build_road(tmp_path_factory.mktemp("road"))
