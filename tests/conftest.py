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
def truck_runner(truck_fmu):
    from harness.fmu_runner import FmuRunner

    return FmuRunner(truck_fmu)
