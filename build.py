"""Build every FMU in fmu_src/ into build/<Name>.fmu.

Convention: `fmu_src/<Name>.py` defines the pythonfmu slave class `<Name>`, a VehicleSlave whose
`libraries` name the packages of fmu_src/ it imports (its physics, e.g. `quartercar_lib`);
those and `vehicle_fmi`, the FMI face all models share, are shipped in the FMU's resources.
pythonfmu's builder writes the archive and its modelDescription.xml; the FMU's binary is then our
own FMI layer (fmu_src/bridge/fmi2_python_bridge.c, compiled here with the system C compiler) in
place of pythonfmu 0.7's prebuilt one, whose status semantics, exit abort and per-instance leak
docs/fmi.md describes.

Inside the archive every shipped module gets a name of its own build (`truck9dof_lib` ->
`truck9dof_lib_<digest>`): a host process that loads two FMUs then never mixes their code, even
two builds of one model with one model identifier. The archive is written reproducibly (fixed
timestamps, sorted entries, a deterministic compile), so the same sources give the same FMU
sha256, which results are keyed by.

Every FMI 2.0 FMU but the examples ships its reference result, documentation/<Name>_ref.csv: the
standard case of harness/toolchain/reference_case.py run in fmpy on the FMU as built
(add_reference_result).

The example FMUs of examples/ (EXAMPLE_FMUS: ForeignTruck, a vehicle FMU with names and units of
its own) are built the same way, shipping truck9dof_lib and vehicle_fmi, with their vehicle file
copied beside them (build/ForeignTruck.toml).

Native FMUs also get an FMI 3.0 build, dest/fmi3/<Name>.fmu (build_fmi3): `build.py` with no
names builds them all, `build.py fmi3/<Name>` one.

Usage: python build.py [--dest build] [Name ... | fmi3/Name ...]
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import tostring

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
from harness.vehicles import fmu_identity  # noqa: E402
from harness.vehicles.fmu_archive import write_fixed_zip  # noqa: E402

FMU_SRC = ROOT / "fmu_src"
BRIDGE_SOURCE = FMU_SRC / "bridge" / "fmi2_python_bridge.c"
#: The FMI face every project FMU ships besides its own libraries.
SHARED_LIBRARY = "vehicle_fmi"
NATIVE = FMU_SRC / "native"
#: Native FMUs -> the Python model whose equations and variables they are generated from.
NATIVE_FMUS = {
    "Truck9DoFNative": "Truck9DoF",
    "TractorSemitrailerNative": "TractorSemitrailer",
    "Tractor4x2SemitrailerNative": "Tractor4x2Semitrailer",
    "QuarterCarNative": "QuarterCar",
    "PitchPlaneNative": "PitchPlane",
}
#: The C of a native vehicle (fmu_src/native): the truck's, one file for every N-axle vehicle
#: (a MultiAxleSlave), and one for every model built on vehicle_fmi/mechanical.py (QuarterCar,
#: PitchPlane), each with the header generate.py writes for it.
TRUCK_C = ("truck9dof_native.c", "truck9dof_model.h")
MULTIAXLE_C = ("multiaxle_native.c", "multiaxle_model.h")
MECHANICAL_C = ("mechanical_native.c", "mechanical_model.h")
#: Headers every native FMU ships under sources/, and those the vehicles add.
NATIVE_HEADERS = (
    *("fmi2_common.h", "fmi2_states.h", "fmi2_unsupported.h", "linalg.h", "live_instances.h"),
    *("fmi2_log_categories.h", "uri.h"),
)
VEHICLE_HEADERS = ("delay_line.h", "linear_vehicle.h", "two_axle_vehicle.h", "vehicle_face.h")
#: The FMI 2.0 headers (fmpy's copy) a native FMU's sources/ ship beside its own.
FMI2_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
ROAD_FMU = "RoadProfile"
#: Example FMUs of examples/ -> their script; each ships fmu_src's EXAMPLE_LIBRARIES, and its
#: vehicle file (<Name>.toml beside the script) is copied beside the FMU.
EXAMPLE_FMUS = {"ForeignTruck": ROOT / "examples" / "foreign_vehicle" / "ForeignTruck.py"}
EXAMPLE_LIBRARIES = ("truck9dof_lib", SHARED_LIBRARY)
#: Platforms whose binary the FMU carries: only the one the bridge is compiled for.
PLATFORM = "linux64"


class BuildError(RuntimeError):
    """A build step that cannot run here; the message says what to install."""


def fmu_sources() -> dict[str, Path]:
    """Name -> script of every FMU in fmu_src/ (scripts whose name starts upper case)."""
    return {p.stem: p for p in sorted(FMU_SRC.glob("*.py")) if p.stem[:1].isupper()}


def _fmi_headers() -> Path:
    """The FMI 2.0 headers that fmpy (a core dependency) ships."""
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    if not (headers / "fmi2Functions.h").is_file():
        raise BuildError(f"the FMI 2.0 headers are missing from fmpy ({headers})")
    return headers


#: The MinGW cross compiler that, when installed, adds a win64 binary to the native FMUs.
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
#: Code placement for the native vehicles: the usual step is a dot-product loop of under 32
#: bytes, and where the linker happens to put it decided whether it crossed a 32-byte boundary
#: (the CPU's decoded-instruction cache works in such windows): Tractor4x2SemitrailerNative took
#: 3.5 or 2.8 us a step in fmpy with the same arithmetic. Aligning loops makes it the fast case
#: whatever else changes in the file; the results are the same, bit for bit.
NATIVE_TUNING = ("-falign-loops=32",)


def compile_shared(
    source: Path,
    target: Path,
    includes: list[Path],
    defines: dict[str, str] | None = None,
    windows: bool = False,
    tuning: tuple[str, ...] = (),
) -> Path:
    """Compile one C file into a shared library: with the system C compiler ($CC or cc), or
    with the MinGW cross compiler into a Windows DLL (deterministic: no PE timestamp); tuning:
    further code-generation flags."""
    compiler = shutil.which(WINDOWS_COMPILER if windows else os.environ.get("CC", "cc"))
    if compiler is None:
        raise BuildError(
            "no C compiler found (looked for $CC or 'cc'): the FMUs' binaries are C."
            " Install one, e.g. 'apt-get install gcc', or set CC"
        )
    command = [compiler, "-std=gnu11", "-O2", "-g0", "-Wall", "-Wextra", "-Werror", "-shared"]
    command += list(tuning)
    command += [f"-ffile-prefix-map={ROOT}=."]
    command += [f"-I{folder}" for folder in includes]
    command += [f"-D{name}={value}" for name, value in (defines or {}).items()]
    command += [str(source), "-o", str(target)]
    if windows:
        command += ["-s", "-static-libgcc", "-Wl,--no-insert-timestamp,--disable-auto-image-base"]
        command += ["-lm"]
    else:
        command += ["-fPIC", "-fvisibility=hidden", "-lpthread", "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise BuildError(f"compiling {source.name} failed:\n{done.stderr.strip()}")
    return target


def compile_bridge(target: Path) -> Path:
    """The FMI layer of the Python FMUs (needs the Python headers, links no libpython)."""
    python_include = Path(sysconfig.get_paths()["include"])
    if not (python_include / "Python.h").is_file():
        raise BuildError(
            f"Python.h is missing from {python_include}: install the Python headers"
            " (e.g. 'apt-get install python3-dev')"
        )
    return compile_shared(BRIDGE_SOURCE, target, [python_include, _fmi_headers(), NATIVE])


def _write_archive(path: Path, model_identifier: str, bridge: Path, packages: list[str]) -> None:
    """Rewrite pythonfmu's archive: own module names, our binary, fixed timestamps."""
    with zipfile.ZipFile(path) as source:
        entries = {
            info.filename: source.read(info.filename)
            for info in source.infolist()
            if not info.is_dir()
            and "__pycache__" not in info.filename
            and not info.filename.startswith("binaries/")
        }
    entries = _own_module_names(entries, packages, model_identifier)
    entries[f"binaries/{PLATFORM}/{model_identifier}.so"] = bridge.read_bytes()
    write_fixed_zip(path, entries)


def _own_module_names(entries: dict[str, bytes], packages: list[str], script: str) -> dict:
    """Suffix the script module and the shipped packages with a digest of their sources.

    Imports of the packages inside the shipped sources are rewritten to match;
    resources/slavemodule.txt names the renamed script module and resources/slaveclass.txt its
    class, whose name (the model identifier) stays.
    """
    digest = hashlib.sha256()
    for name in sorted(entries):
        if name.startswith("resources/") and name.endswith(".py"):
            digest.update(name.encode() + entries[name])
    suffix = digest.hexdigest()[:10]
    ours = [script, *packages]
    pattern = re.compile(rb"\b(" + b"|".join(re.escape(m.encode()) for m in packages) + rb")\b")
    renamed = {}
    for name, data in entries.items():
        parts = name.split("/")
        if parts[0] == "resources" and len(parts) > 1:
            top = parts[1].removesuffix(".py")
            if top in ours:
                parts[1] = parts[1].replace(top, f"{top}_{suffix}", 1)
                if name.endswith(".py") and packages:
                    data = pattern.sub(rb"\1_" + suffix.encode(), data)
        renamed["/".join(parts)] = data
    renamed["resources/slavemodule.txt"] = f"{script}_{suffix}".encode()
    renamed["resources/slaveclass.txt"] = script.encode()
    return renamed


def build_fmu(script: Path, dest: Path, project_files: tuple[Path, ...] = ()) -> Path:
    """Build the FMU of one pythonfmu script (class named like the file) into dest."""
    from pythonfmu.builder import FmuBuilder

    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{script.stem}.fmu"
    with tempfile.TemporaryDirectory() as scratch:
        bridge = compile_bridge(Path(scratch) / "bridge.so")
        FmuBuilder.build_FMU(script, dest=target, project_files=list(project_files))
        packages = [p.name for p in project_files if p.is_dir()]
        _write_archive(target, script.stem, bridge, packages)
    return target


def libraries(script: Path) -> tuple[Path, ...]:
    """The packages a project FMU ships: vehicle_fmi and those its class names."""
    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    model = getattr(importlib.import_module(script.stem), script.stem)
    names = (SHARED_LIBRARY, *getattr(model, "libraries", ()))
    missing = [n for n in names if not (FMU_SRC / n).is_dir()]
    if missing:
        raise BuildError(f"{script.name} names libraries that fmu_src/ lacks: {', '.join(missing)}")
    return tuple(FMU_SRC / n for n in names)


def add_reference_result(path: Path, name: str) -> Path:
    """Ship the reference result of the FMU at path, documentation/<name>_ref.csv: the
    standard case of harness/toolchain/reference_case.py (3 s at 10 ms, a 10 mm step under the
    left track at 0.5 s, 2 % crossfall; RoadProfile at its defaults), run in fmpy on the FMU
    as built. documentation/ is left out of the GUID (fmu_identity), and the run is
    deterministic, so the archive stays reproducible."""
    from harness.toolchain import reference_case

    try:
        result = reference_case.reference_csv(path)
    except Exception as error:  # fmpy raises bare Exceptions, and an FMU may fail its run
        raise BuildError(f"the reference run of {path.name} in fmpy failed: {error}") from error
    with zipfile.ZipFile(path) as archive:
        entries = {i.filename: archive.read(i) for i in archive.infolist() if not i.is_dir()}
    entries[reference_case.entry(name)] = result
    return write_fixed_zip(path, entries)


def build(name: str, script: Path, dest: Path) -> Path:
    """Build one project FMU (fmu_src/<Name>.py, vehicle_fmi and its libraries), with its
    reference result."""
    return add_reference_result(build_fmu(script, dest, libraries(script)), name)


def build_example(name: str, dest: Path) -> Path:
    """An example FMU of examples/ (the truck's physics behind names of its own), with its
    vehicle file beside it."""
    script = EXAMPLE_FMUS[name]
    if not script.is_file():
        raise BuildError(f"{script} is missing: this tree has no examples/")
    if str(FMU_SRC) not in sys.path:
        sys.path.insert(0, str(FMU_SRC))
    path = build_fmu(script, dest, tuple(FMU_SRC / n for n in EXAMPLE_LIBRARIES))
    shutil.copyfile(script.with_suffix(".toml"), dest / f"{name}.toml")
    return path


def _native_archive(
    name: str,
    source: Path,
    headers: dict[str, bytes],
    describe,
    shared=NATIVE_HEADERS,
    tuning: tuple[str, ...] = (),
    resources: dict[str, bytes] | None = None,
) -> dict:
    """The entries of a native FMU: modelDescription.xml, describe(guid); its C under sources/
    (source, the shared headers of fmu_src/native, the generated ones, the FMI headers, the GUID
    header and buildDescription.xml: they build with a C compiler alone, as the binaries here
    are built from exactly those files); its binaries (linux64, and win64 when the MinGW cross
    compiler is installed: `apt-get install gcc-mingw-w64-x86-64`); resources (archive name ->
    bytes). A FMU with resources is a data FMU: its binary takes its GUID from them
    (fmu_identity.GUID_RESOURCE), so that `harness road-fmu` can ship other data with it.

    The GUID is the digest of all of it but the binaries (harness/vehicles/fmu_identity.py).
    """
    sources = {p.name: p.read_bytes() for p in (source, *(NATIVE / n for n in shared))}
    sources.update({n: (_fmi_headers() / n).read_bytes() for n in FMI2_HEADERS})
    sources.update(headers)
    sources["buildDescription.xml"] = fmu_identity.build_description(name, [source.name])
    entries = {
        "modelDescription.xml": describe(fmu_identity.GUID_PLACEHOLDER),
        **{f"sources/{file}": data for file, data in sources.items()},
        **(resources or {}),
    }
    guid = fmu_identity.fmu_guid(entries)
    entries = fmu_identity.with_guid(entries, guid, data_fmu=bool(resources))
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        for file, data in entries.items():
            if file.startswith("sources/"):
                (scratch / file.removeprefix("sources/")).write_bytes(data)
        c_file = scratch / source.name
        entries[f"binaries/{PLATFORM}/{name}.so"] = compile_shared(
            c_file, scratch / f"{name}.so", [scratch], tuning=tuning
        ).read_bytes()
        if shutil.which(WINDOWS_COMPILER):
            dll = compile_shared(
                c_file, scratch / f"{name}.dll", [scratch], windows=True, tuning=tuning
            )
            entries[f"binaries/win64/{name}.dll"] = dll.read_bytes()
    return entries


def native_c(model: str) -> tuple[str, str]:
    """(C file, generated header) of the native build of the Python model fmu_src/<model>.py."""
    libraries(fmu_sources()[model])  # fmu_src on sys.path
    from vehicle_fmi.mechanical import second_order_builder
    from vehicle_fmi.slave import MultiAxleSlave

    slave = getattr(importlib.import_module(model), model)
    if issubclass(slave, MultiAxleSlave):
        return MULTIAXLE_C
    return MECHANICAL_C if second_order_builder(slave) else TRUCK_C


def build_native(name: str, dest: Path) -> Path:
    """A native vehicle (NATIVE_FMUS): C generated from the Python model (fmu_src/native), no
    Python at run time."""
    model = NATIVE_FMUS[name]
    source, header_name = native_c(model)
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as scratch:
        header = Path(scratch) / header_name
        done = subprocess.run(
            [sys.executable, str(NATIVE / "generate.py"), str(header), model],
            capture_output=True,
            text=True,
        )
        if done.returncode != 0:
            raise BuildError(f"generating {header.name} for {name} failed:\n{done.stderr.strip()}")
        generated = {header.name: header.read_bytes()}
    entries = _native_archive(
        name,
        NATIVE / source,
        generated,
        lambda guid: _native_model_description(model, name, guid),
        shared=NATIVE_HEADERS + VEHICLE_HEADERS,
        tuning=NATIVE_TUNING,
    )
    return add_reference_result(write_fixed_zip(dest / f"{name}.fmu", entries), name)


def build_road(dest: Path) -> Path:
    """RoadProfile.fmu (fmu_src/native/road_profile.c), shipping a generated road: IRI 2 m/km,
    seed 0, 1000 m, as `harness profile --iri 2` makes it (`harness road-fmu` ships others)."""
    from harness.road.generator import RoadSpec, generate
    from harness.toolchain import road_fmu

    dest.mkdir(parents=True, exist_ok=True)
    profile = generate(RoadSpec(iri=2.0, seed=0))
    entries = _native_archive(
        road_fmu.MODEL_IDENTIFIER,
        NATIVE / "road_profile.c",
        {"road_variables.h": road_fmu.c_header().encode()},
        lambda guid: road_fmu.model_description(guid, profile),
        resources=road_fmu.road_resources(profile),
    )
    path = write_fixed_zip(dest / f"{road_fmu.MODEL_IDENTIFIER}.fmu", entries)
    return add_reference_result(path, ROAD_FMU)


#: The FMI 3.0 builds of the native FMUs: dest/fmi3/<Name>.fmu (build_fmi3).
FMI3_FOLDER = "fmi3"
#: The FMI 3.0 headers (fmpy's copy) and the FMI 3.0 face of fmu_src/native they add.
FMI3_HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
FMI3_FACE = ("fmi3_common.h",)
#: FMI 2.0's binaries folders -> FMI 3.0's platform tuples.
FMI3_PLATFORMS = {PLATFORM: "x86_64-linux", "win64": "x86_64-windows"}


def build_fmi3(name: str, dest: Path, fmi2: Path | None = None) -> Path:
    """The FMI 3.0 co-simulation build of the native FMU `name` (NATIVE_FMUS, RoadProfile) at
    dest/fmi3/<name>.fmu, derived from its FMI 2.0 build fmi2 (default: one built for it here):
    the same C (the FMI 2.0 build's sources/, compiled with FMU_FMI3 for the FMI 3.0 face of
    fmi2_common.h, vehicle_face.h and road_profile.c), its modelDescription.xml turned into the
    FMI 3.0 one (fmu_src/native/fmi3_description.py), the same resources; a GUID of its own,
    the instantiationToken."""
    if name not in (*NATIVE_FMUS, ROAD_FMU):
        raise BuildError(f"{name} is no native FMU: only those have an FMI 3.0 build")
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        if fmi2 is None:
            fmi2 = build_road(scratch) if name == ROAD_FMU else build_native(name, scratch)
        with zipfile.ZipFile(fmi2) as archive:
            entries = {i.filename: archive.read(i) for i in archive.infolist() if not i.is_dir()}
        derived = (
            fmu_identity.GUID_HEADER,
            fmu_identity.GUID_RESOURCE,
            "sources/buildDescription.xml",
        )
        sources = {
            n.removeprefix("sources/"): data
            for n, data in entries.items()
            if n.startswith("sources/") and n not in derived
        }
        c_files = [n for n in sources if n.endswith(".c")]
        if len(c_files) != 1:
            raise BuildError(f"{fmi2} has not one C file in sources/ but {c_files}")
        spec = importlib.util.spec_from_file_location(
            "fmi3_description", NATIVE / "fmi3_description.py"
        )
        description = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(description)
        fmi2_xml = entries["modelDescription.xml"]
        wrapper = scratch / f"{Path(c_files[0]).stem}_fmi3.c"
        wrapper.write_text(
            f"/* The FMI 3.0 build of {name} (build.py, build_fmi3): {c_files[0]}, the C of its"
            " FMI 2.0 build,\n * with the FMI 3.0 face. FMU_TIME_VR: the value reference of the"
            " independent variable time. */\n"
            "#define FMU_FMI3\n"
            f"#define FMU_TIME_VR {description.time_value_reference(fmi2_xml)}\n"
            f'#include "{c_files[0]}"\n'
        )
        sources.update({n: (_fmi_headers() / n).read_bytes() for n in FMI3_HEADERS})
        resources = {
            n: data
            for n, data in entries.items()
            if n.startswith("resources/") and n not in derived
        }
        fmu = _native_archive(
            name,
            wrapper,
            sources,
            lambda guid: description.fmi3_model_description(fmi2_xml, guid),
            shared=FMI3_FACE,
            tuning=NATIVE_TUNING if name in NATIVE_FMUS else (),
            resources=resources or None,
        )
    # FMI 3.0 names the binaries' folders by platform tuple (the GUID leaves binaries out)
    for fmi2_folder, fmi3_folder in FMI3_PLATFORMS.items():
        for entry in [e for e in fmu if e.startswith(f"binaries/{fmi2_folder}/")]:
            fmu[entry.replace(f"/{fmi2_folder}/", f"/{fmi3_folder}/", 1)] = fmu.pop(entry)
    (dest / FMI3_FOLDER).mkdir(parents=True, exist_ok=True)
    return add_reference_result(write_fixed_zip(dest / FMI3_FOLDER / f"{name}.fmu", fmu), name)


def _native_model_description(model: str, identifier: str, guid: str) -> bytes:
    """The Python model's modelDescription.xml, made the native FMU's: its name, GUID and
    model identifier, no execution tool; the variables, units and structure stay the model's."""
    script = fmu_sources()[model]
    libraries(script)  # fmu_src on sys.path
    slave = getattr(importlib.import_module(model), model)(
        instance_name="dummyInstance", resources=str(FMU_SRC)
    )
    root = slave.to_xml()
    root.set("modelName", identifier)
    root.set("guid", guid)
    origin = ", ".join(f"fmu_src/{library}" for library in slave.libraries)
    data = [
        f"fmu_src/{Path(p).relative_to(FMU_SRC).as_posix()}"
        if Path(p).is_relative_to(FMU_SRC)
        else Path(p).name
        for p in getattr(slave, "data_files", ())
    ]
    root.set(
        "generationTool",
        f"road-damage toolkit build.py: C generated from {', '.join([origin, *data])}",
    )
    root.set("description", root.get("description") + "; native C, no Python at run time")
    co_simulation = root.find("CoSimulation")
    co_simulation.set("modelIdentifier", identifier)
    co_simulation.set("needsExecutionTool", "false")
    fmu_identity.add_source_files(co_simulation, [native_c(model)[0]])
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="FMUs to build (default: all)")
    parser.add_argument("--dest", type=Path, default=ROOT / "build")
    args = parser.parse_args(argv)
    sources = fmu_sources()
    # fmi3/<Name>: the FMI 3.0 build of a native FMU; with no names, every one of them too
    fmi3 = [
        n.removeprefix(f"{FMI3_FOLDER}/") for n in args.names if n.startswith(f"{FMI3_FOLDER}/")
    ]
    args.names = [n for n in args.names if not n.startswith(f"{FMI3_FOLDER}/")]
    known = {*sources, *NATIVE_FMUS, ROAD_FMU, *EXAMPLE_FMUS}
    unknown = sorted(set(args.names) - known)
    unknown += [f"{FMI3_FOLDER}/{n}" for n in fmi3 if n not in (*NATIVE_FMUS, ROAD_FMU)]
    if unknown:
        print(
            f"build.py: no FMU named {', '.join(unknown)} in {FMU_SRC} or examples/",
            file=sys.stderr,
        )
        return 2
    # A copy of fmu_src/ and build.py alone (as a test makes one) has no examples/ to build.
    examples = [name for name, script in EXAMPLE_FMUS.items() if script.is_file()]
    if not args.names and not fmi3:
        args.names = [*sources, *NATIVE_FMUS, ROAD_FMU, *examples]
        fmi3 = [*NATIVE_FMUS, ROAD_FMU]
    built = {}
    for name in args.names:
        try:
            if name == ROAD_FMU:
                path = build_road(args.dest)
            elif name in NATIVE_FMUS:
                path = build_native(name, args.dest)
            elif name in EXAMPLE_FMUS:
                path = build_example(name, args.dest)
            else:
                path = build(name, sources[name], args.dest)
        except BuildError as error:
            print(f"build.py: {error}", file=sys.stderr)
            return 1
        built[name] = _said_built(path)
    for name in fmi3:  # derived from the FMI 2.0 build of this run, if there is one
        try:
            _said_built(build_fmi3(name, args.dest, built.get(name)))
        except BuildError as error:
            print(f"build.py: {error}", file=sys.stderr)
            return 1
    return 0


def _said_built(path: Path) -> Path:
    """Print what was built, with the sha256 results are keyed by."""
    shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    print(f"built {shown}  sha256 {sha256(path)[:16]}")
    return path


if __name__ == "__main__":
    raise SystemExit(main())
