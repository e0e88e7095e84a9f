"""Shared fixtures: the FMUs are built from the current sources once per test session."""

from __future__ import annotations

import shutil
import subprocess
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
def native_fmus(tmp_path_factory, native_fmu, road_fmu) -> dict[str, Path]:
    """Every native FMU (build.NATIVE_FMUS and RoadProfile) built from this checkout, once per
    session; Truck9DoFNative's being native_fmu."""
    dest = tmp_path_factory.mktemp("natives")
    built = {"Truck9DoFNative": native_fmu, build.ROAD_FMU: road_fmu}
    for name in build.NATIVE_FMUS:
        if name not in built:
            built[name] = build.build_native(name, dest)
    return built


@pytest.fixture(scope="session")
def truck_runner(truck_fmu):
    from harness.vehicles.fmu_runner import FmuRunner

    return FmuRunner(truck_fmu)


@pytest.fixture(scope="session")
def road_fmu(tmp_path_factory) -> Path:
    """RoadProfile.fmu compiled from this checkout, shipping build.py's default road."""
    return build.build_road(tmp_path_factory.mktemp("road"))


@pytest.fixture(scope="session")
def light_truck_fmu(tmp_path_factory) -> Path:
    """Truck9DoF.fmu built by build.py from a copy of this checkout with a 7.5 t body instead of
    12.5 t: another build of the same model identifier."""
    root = tmp_path_factory.mktemp("light")
    tree = root / "tree"
    shutil.copytree(
        ROOT / "fmu_src", tree / "fmu_src", ignore=shutil.ignore_patterns("__pycache__")
    )
    shutil.copy(ROOT / "build.py", tree)
    parameters = tree / "fmu_src" / "truck9dof_lib" / "parameters.py"
    source = parameters.read_text()
    assert 'ParameterSpec("m_s", 12500.0,' in source
    parameters.write_text(
        source.replace('ParameterSpec("m_s", 12500.0,', 'ParameterSpec("m_s", 7500.0,')
    )
    done = subprocess.run(
        [sys.executable, "build.py", "--dest", str(root / "build"), "Truck9DoF"],
        cwd=tree,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return root / "build" / "Truck9DoF.fmu"
