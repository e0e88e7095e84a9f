"""The native FMUs are source FMUs a generic importer builds, and each FMU's GUID is its own.

- The sources/ of every native FMU compile with gcc and clang, -std=c11 -Wall -Wextra -Werror,
  with nothing but sources/ on the include path and no definitions from outside.
- `fmpy compile` (fmpy.build.build_platform_binary: CMake, reading <SourceFiles> /
  buildDescription.xml) and `ecos compile` rebuild the binary, and the rebuilt FMU gives
  bit-identical outputs.
- The GUID is a digest of the whole FMU but its binaries: two RoadProfile.fmu with different
  roads differ in GUID, and each runs.
"""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.build import build_platform_binary

from harness.road.generator import RoadSpec, generate
from harness.toolchain import road_fmu as road_package
from harness.vehicles import fmu_identity

#: A short case: 0.3 s at 1 ms with a 10 mm step under the left wheels (vehicles).
CASE = {"stop_time": 0.3, "step_size": 1e-3, "output_interval": 1e-3}


def _unzipped(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(where)
    return where


def _outputs(fmu: Path | str, name: str) -> np.ndarray:
    """Every output of the short case, as one array."""
    start = {} if name == "RoadProfile" else {"road_left": 0.01, "crossfall": 0.02}
    result = fmpy.simulate_fmu(str(fmu), start_values=start, **CASE)
    return np.column_stack([result[n] for n in result.dtype.names])


@pytest.fixture(
    scope="module",
    params=["Truck9DoFNative", "TractorSemitrailerNative", "QuarterCarNative", "RoadProfile"],
)
def source_fmu(request, native_fmus, tmp_path_factory) -> tuple[str, Path, Path]:
    """(name, FMU, its unzipped folder) of native FMUs of each kind of C."""
    name = request.param
    fmu = native_fmus[name]
    return name, fmu, _unzipped(fmu, tmp_path_factory.mktemp(name))


def _c_files(folder: Path) -> list[str]:
    root = ET.parse(folder / "modelDescription.xml").getroot()
    listed = [f.get("name") for f in root.iterfind("CoSimulation/SourceFiles/File")]
    described = ET.parse(folder / "sources" / "buildDescription.xml").getroot()
    in_build = [f.get("name") for f in described.iterfind(".//SourceFile")]
    assert listed == in_build, "modelDescription.xml and buildDescription.xml list other files"
    return listed


def test_sources_are_listed_and_complete(source_fmu):
    name, _, folder = source_fmu
    files = _c_files(folder)
    assert len(files) == 1 and (folder / "sources" / files[0]).is_file()
    guid = ET.parse(folder / "modelDescription.xml").getroot().get("guid")
    assert f'#define MODEL_GUID "{guid}"' in (folder / "sources" / "model_guid.h").read_text()


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
def test_sources_compile_strictly_with_no_definitions(source_fmu, compiler, tmp_path):
    if shutil.which(compiler) is None:
        pytest.skip(f"{compiler} is not installed (make installs it: apt-get install {compiler})")
    name, _, folder = source_fmu
    sources = folder / "sources"
    command = [compiler, "-std=c11", "-O1", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC"]
    command += [f"-I{sources}", *(str(sources / f) for f in _c_files(folder))]
    command += ["-o", str(tmp_path / f"{name}.so"), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def _without_binaries(folder: Path, where: Path) -> Path:
    shutil.copytree(folder, where)
    shutil.rmtree(where / "binaries")
    return where


def test_fmpy_compile_rebuilds_an_identical_fmu(source_fmu, tmp_path):
    name, fmu, folder = source_fmu
    rebuilt = _without_binaries(folder, tmp_path / "rebuilt")
    build_platform_binary(rebuilt)  # fmpy's CMake needs an absolute folder: tmp_path is
    assert (rebuilt / "binaries" / "linux64" / f"{name}.so").is_file()
    np.testing.assert_array_equal(_outputs(rebuilt, name), _outputs(fmu, name))


def _ecos_binary(tmp_path: Path) -> Path:
    ecospy = pytest.importorskip("ecospy", reason="ecospy (the ecos host) is not installed")
    ecos = tmp_path / "ecos"
    shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", ecos)
    ecos.chmod(0o755)
    return ecos


def test_ecos_compile_rebuilds_an_identical_fmu(source_fmu, tmp_path):
    """ecos 0.7.2 runs `cmake` without searching PATH (execve("cmake")): it finds it only in its
    working folder, so the test puts a link to the installed cmake there."""
    name, fmu, folder = source_fmu
    ecos = _ecos_binary(tmp_path)
    (tmp_path / "cmake").symlink_to(shutil.which("cmake"))
    source = tmp_path / "source.fmu"
    with zipfile.ZipFile(source, "w") as archive:  # the source FMU: no binaries
        for path in sorted(folder.rglob("*")):
            if path.is_file() and path.relative_to(folder).parts[0] != "binaries":
                archive.write(path, path.relative_to(folder).as_posix())
    out = tmp_path / "out"
    out.mkdir()
    command = [str(ecos), "compile", "--fmu", str(source), "--dest", str(out), "--force"]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    compiled = _unzipped(out / "source.fmu", tmp_path / "compiled")
    # ecos writes the binary under the FMI 3.0 platform name; FMI 2.0 hosts look in linux64.
    built = compiled / "binaries" / "x86_64-linux" / f"{name}.so"
    (compiled / "binaries" / "linux64").mkdir(exist_ok=True)
    shutil.copy(built, compiled / "binaries" / "linux64" / f"{name}.so")
    np.testing.assert_array_equal(_outputs(compiled, name), _outputs(fmu, name))


def _guid(fmu: Path) -> str:
    return fmpy.read_model_description(str(fmu), validate=False).guid


def test_road_fmus_with_other_roads_have_other_guids_and_run(road_fmu, tmp_path):
    other = tmp_path / "other.fmu"
    other.write_bytes(road_package.road_fmu_bytes(road_fmu, generate(RoadSpec(iri=4.0, seed=3))))
    assert _guid(other) != _guid(road_fmu)
    with zipfile.ZipFile(other) as archive:
        assert archive.read("resources/guid.txt").decode().strip() == _guid(other)
    assert not np.array_equal(_outputs(other, "RoadProfile"), _outputs(road_fmu, "RoadProfile"))


def test_road_fmu_refuses_a_guid_other_than_its_roads(road_fmu):
    from fmpy.fmi2 import FMU2Slave

    folder = fmpy.extract(str(road_fmu))
    slave = FMU2Slave(guid="{not-this-road}", unzipDirectory=folder, modelIdentifier="RoadProfile")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()
    slave.freeLibrary()


def test_guid_covers_model_description_sources_and_resources():
    entries = {
        "modelDescription.xml": f'<m guid="{fmu_identity.GUID_PLACEHOLDER}"/>'.encode(),
        "sources/a.c": b"int a;",
        "resources/road.csv": b"x,left,right\n",
        "binaries/linux64/a.so": b"\x7fELF",
    }
    guid = fmu_identity.fmu_guid(entries)
    for name, changed in [
        ("modelDescription.xml", entries["modelDescription.xml"] + b" "),
        ("sources/a.c", b"int b;"),
        ("resources/road.csv", b"x,left,right\n0,0,0\n"),
    ]:
        assert fmu_identity.fmu_guid({**entries, name: changed}) != guid, name
    # the binaries are compiled from the sources: they do not enter
    assert fmu_identity.fmu_guid({**entries, "binaries/linux64/a.so": b"other"}) == guid
