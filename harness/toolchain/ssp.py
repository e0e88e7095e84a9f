"""`python -m harness ssp`: a road and a vehicle as an SSP 1.0 system that any SSP host runs.

The package holds SystemStructure.ssd (two components, `road` and `truck`, the road's heights
connected to the vehicle's inputs, the default experiment), the RoadProfile FMU with the road
in its resources, the vehicle FMU and two parameter sets with the speed and the crossfall. The
road's geometry outputs (`road_crossfall`, `road_curvature`) are connected to the vehicle's
inputs of those names where its modelDescription.xml declares both, and left out where it does
not (a vehicle from before the road geometry, or one with only one of them, which drive does not
feed either).

- resources/parameters.ssv ('road-damage'), bound to both components. Its names are the FMU's
  own (`speed`), as libcosim and ecos look them up; both FMUs have both parameters.
- resources/fmpy-parameters.ssv, the same values named `road.speed`, `truck.speed`: fmpy's
  simulate_ssp ignores ParameterBindings and takes a parameter set whose names carry the
  component (docs/toolchains.md).

The default experiment lasts until the front axle reaches the end of the road. The master
step, spacing / speed, feeds the vehicle one road sample per step as `harness drive` does; it
is in the OSP fixed-step annotation (libcosim reads it) and must be given to other hosts.
"""

from __future__ import annotations

import argparse
import functools
import io
import math
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, fromstring, tostring

import fmpy.ssp
import numpy as np
from fmpy import read_model_description
from fmpy.model_description import ModelDescription
from lxml import etree

from ..cli_common import (
    NATIVE_FMU,
    UsageError,
    add_fmu_argument,
    add_vehicle_argument,
    existing_fmu,
    output_file,
)
from ..road.generator import RoadProfile
from ..road.geometry import RoadGeometry
from ..runs.criteria import TYRES
from ..runs.drive import test_section
from ..runs.run import axle_positions_of
from ..vehicles.archive import (
    ArchiveError,
    check_archive,
    check_nested,
    checked_bytes,
    is_fmu,
    utf8_xml_problem,
)
from ..vehicles.contract import (
    MAX_ABS_CROSSFALL,
    ROAD_INPUTS,
    TYRE_FORCES,
    crossfall_problem,
    speed_problem,
)
from ..vehicles.fmu_archive import write_fixed_zip
from ..vehicles.fmu_runner import FmuRunner
from ..vehicles.layout import geometry_inputs_of
from .road_fmu import (
    GEOMETRY_OUTPUTS,
    MODEL_IDENTIFIER,
    UNITS,
    add_road_arguments,
    road_and_geometry,
    road_fmu_bytes,
    shipped_geometry,
)

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
ROAD, VEHICLE = "road", "truck"
PARAMETER_SET = "road-damage"
PARAMETERS = "resources/parameters.ssv"
FMPY_PARAMETERS = "resources/fmpy-parameters.ssv"
ROAD_OUTPUTS = ("road_left", "road_right")
#: The connections of every package: the heights.
_CONNECTIONS = tuple((ROAD, o, VEHICLE, i) for o, i in zip(ROAD_OUTPUTS, ROAD_INPUTS))
#: The units of the road's geometry outputs, and of the vehicle inputs of the same names.
GEOMETRY_UNITS = dict(zip(GEOMETRY_OUTPUTS, ("1", "1/m")))
#: The parameters every component's connectors name (both FMUs have them), with their units.
PARAMETER_CONNECTORS = (("speed", "m/s"), ("crossfall", "1"))
#: SI base-unit exponents of every unit a connector names: SSP 1.0 (5.3.5) wants each defined
#: in the file that uses it (<ssd:Units>).
SSD_UNITS = {**UNITS, "N": {"kg": 1, "m": 1, "s": -2}}
SSD = "SystemStructure.ssd"
ROAD_SOURCE = f"resources/{MODEL_IDENTIFIER}.fmu"
#: The SSP 1.0 schemas fmpy's simulate_ssp holds the package to.
SCHEMAS = Path(fmpy.ssp.__file__).parent / "schema"
_SSD_TAG = f"{{{NS['ssd']}}}"
SSD_SCHEMA, SSV_SCHEMA = "SystemStructureDescription.xsd", "SystemStructureParameterValues.xsd"
#: What a source must not hold, and why: libcosim reads it as a URI relative to the SSD and
#: percent-decodes it (%00 ends its C string, %2e%2e is ..), so it would name another entry.
URI_SYNTAX = {
    "%": "a percent-escape ('%', which libcosim decodes)",
    "#": "a URI fragment ('#')",
    "?": "a URI query ('?')",
    ":": "a URI scheme or a drive (':')",
    "\\": "a backslash (a Windows path separator)",
}


def source_problem(source: str) -> str | None:
    """Why a host could read `source` (an SSD's reference to an entry of the package) as
    something else than the entry of that literal name, or None.

    Held to the strictest host: libcosim reads a source as a URI (percent-decoded, a fragment
    or a query cut off, a scheme taken as such) and resolves its '.' and '..' parts; fmpy and
    ecos join it to their folder as it is. A plain relative path under resources/, where an
    SSP bundles what its SSDs reference (SSP 1.0, "System Structure Package"), means the same
    to all three.
    """
    if any(ord(c) < 0x20 or ord(c) == 0x7F for c in source):
        return "holds a control character (a NUL ends a C string)"
    for char, what in URI_SYNTAX.items():
        if char in source:
            return f"holds {what}"
    if source.startswith("/"):
        return "is an absolute path"
    parts = source.split("/")
    if ".." in parts:
        return "contains '..' (it names a file outside the package)"
    if "." in parts or "" in parts:
        return "has an empty or '.' part (a URI resolver drops it: another entry's name)"
    if parts[0] != "resources" or len(parts) < 2:
        return "is not under resources/ (where an SSP bundles what its SSD references)"
    return None


def vehicle_geometry_inputs(md: ModelDescription) -> tuple[str, ...]:
    """The geometry inputs a package connects: the vehicle's road_crossfall and road_curvature
    where it declares both (the harness's rule, layout.geometry_inputs_of: drive feeds both or
    neither, and the hosts must see what drive does), else none."""
    return geometry_inputs_of(md) or ()


def _model_description(fmu: bytes) -> ModelDescription:
    try:
        return read_model_description(io.BytesIO(fmu), validate=False)
    except Exception as error:  # fmpy raises bare Exceptions for broken archives
        raise UsageError(f"the vehicle FMU is not a readable FMU: {error}") from error


def connections(geometry_inputs: tuple[str, ...]) -> tuple[tuple[str, str, str, str], ...]:
    """(start element, output, end element, input) of a package whose vehicle takes
    geometry_inputs: the heights, then each geometry input from the road's output."""
    return _CONNECTIONS + tuple((ROAD, name, VEHICLE, name) for name in geometry_inputs)


def _q(prefix: str, tag: str) -> str:
    return f"{prefix}:{tag}"


def _connector(parent: Element, name: str, kind: str, unit: str | None = None) -> None:
    connector = SubElement(parent, _q("ssd", "Connector"), name=name, kind=kind)
    SubElement(connector, _q("ssc", "Real"), {"unit": unit} if unit else {})


def system_structure(
    vehicle_source: str,
    stop_time_s: float,
    step_s: float,
    force_outputs: tuple[str, ...],
    geometry_inputs: tuple[str, ...] = (),
) -> bytes:
    """SystemStructure.ssd of the road driving the vehicle (its tyre forces: force_outputs;
    the geometry inputs it declares: geometry_inputs)."""
    root = Element(
        _q("ssd", "SystemStructureDescription"),
        {f"xmlns:{k}": NS[k] for k in ("ssd", "ssc", "osp")},
        version="1.0",
        name="road-damage",
        generationTool="road-damage toolkit (python -m harness ssp)",
    )
    system = SubElement(root, _q("ssd", "System"), name="system")
    elements = SubElement(system, _q("ssd", "Elements"))
    geometry = [(n, GEOMETRY_UNITS[n]) for n in geometry_inputs]
    components = (
        (
            ROAD,
            ROAD_SOURCE,
            [(n, "output", "m") for n in ROAD_OUTPUTS] + [(n, "output", u) for n, u in geometry],
        ),
        (
            VEHICLE,
            vehicle_source,
            [(n, "input", "m") for n in ROAD_INPUTS]
            + [(n, "input", u) for n, u in geometry]
            + [(n, "output", "N") for n in force_outputs],
        ),
    )
    used = {unit for *_, connectors in components for *_, unit in connectors}
    used = sorted(used | {unit for _, unit in PARAMETER_CONNECTORS})
    for name, source, connectors in components:
        component = SubElement(
            elements,
            _q("ssd", "Component"),
            name=name,
            source=source,
            type="application/x-fmu-sharedlibrary",
        )
        box = SubElement(component, _q("ssd", "Connectors"))
        for connector, kind, unit in connectors:
            _connector(box, connector, kind, unit)
        for parameter, unit in PARAMETER_CONNECTORS:
            _connector(box, parameter, "parameter", unit)
        bindings = SubElement(component, _q("ssd", "ParameterBindings"))
        SubElement(bindings, _q("ssd", "ParameterBinding"), source=PARAMETERS)
    wires = SubElement(system, _q("ssd", "Connections"))
    for start, output, end, input_ in connections(geometry_inputs):
        SubElement(
            wires,
            _q("ssd", "Connection"),
            startElement=start,
            startConnector=output,
            endElement=end,
            endConnector=input_,
        )
    units = SubElement(root, _q("ssd", "Units"))
    for unit in used:
        SubElement(
            SubElement(units, _q("ssc", "Unit"), name=unit),
            _q("ssc", "BaseUnit"),
            {k: str(v) for k, v in SSD_UNITS[unit].items()},
        )
    experiment = SubElement(
        root, _q("ssd", "DefaultExperiment"), startTime="0.0", stopTime=repr(stop_time_s)
    )
    annotation = SubElement(
        SubElement(experiment, _q("ssd", "Annotations")),
        _q("ssc", "Annotation"),
        type="com.opensimulationplatform",
    )
    algorithm = SubElement(annotation, _q("osp", "Algorithm"))  # no attributes: libcosim
    SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), baseStepSize=repr(step_s))
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def parameter_values(speed_m_s: float, crossfall: float, prefixes: tuple[str, ...]) -> bytes:
    """A parameter set with speed and crossfall, once per prefix ("" or "road.", "truck.")."""
    root = Element(
        _q("ssv", "ParameterSet"),
        {f"xmlns:{k}": NS[k] for k in ("ssv", "ssc")},
        version="1.0",
        name=PARAMETER_SET,
    )
    parameters = SubElement(root, _q("ssv", "Parameters"))
    for prefix in prefixes:
        for name, value in (("speed", speed_m_s), ("crossfall", crossfall)):
            parameter = SubElement(parameters, _q("ssv", "Parameter"), name=prefix + name)
            SubElement(parameter, _q("ssv", "Real"), value=repr(value))
    return parseString(tostring(root, "UTF-8")).toprettyxml(encoding="UTF-8")


def communication_step(profile: RoadProfile, speed_m_s: float) -> float:
    """One road sample per master step, in whole nanoseconds (libcosim's unit of time) [s]."""
    return round(profile.spacing_m / speed_m_s, 9)


def stop_time(profile: RoadProfile, speed_m_s: float) -> float:
    """Half a step before the last whole step that keeps the front axle on the road [s].

    A host that rounds the step count up and one that rounds it down then both stop on the
    road; the one that rounds down takes one step fewer (`ssp-check` cuts the test section to
    the shorter run).
    """
    step = communication_step(profile, speed_m_s)
    steps = math.floor((profile.x[-1] - profile.x[0]) / (speed_m_s * step) + 1e-9)
    return round((steps - 0.5) * step, 9)


def write_ssp(
    profile: RoadProfile,
    vehicle_fmu: Path,
    road_base_fmu: Path,
    speed_m_s: float,
    crossfall: float,
    out: Path,
    force_outputs: tuple[str, ...] = TYRE_FORCES,
    geometry: RoadGeometry | None = None,
) -> Path:
    """The .ssp of `vehicle_fmu` (a checked copy) on `profile` (in a copy of road_base_fmu,
    with the geometry at the profile's stations); the geometry inputs the vehicle declares are
    connected, whether the road has geometry or not (then 0 and 0)."""
    # .fmu in lower case whatever the file's: ecos resolves no other ("T9.FMU": exit 1)
    vehicle_source = f"resources/{vehicle_fmu.stem}.fmu"
    if vehicle_source.lower() == ROAD_SOURCE.lower():  # one file where case does not count
        raise UsageError(
            f"--fmu {vehicle_fmu}: a vehicle FMU named {vehicle_fmu.name} would replace the road's"
            " in the package; rename it"
        )
    if problem := source_problem(vehicle_source):
        raise UsageError(
            f"--fmu {vehicle_fmu}: its source in the package, {vehicle_source!r}, {problem};"
            " rename it"
        )
    step = communication_step(profile, speed_m_s)
    vehicle = checked_bytes(vehicle_fmu, "--fmu")
    inputs = vehicle_geometry_inputs(_model_description(vehicle))
    entries = {
        SSD: system_structure(
            vehicle_source, stop_time(profile, speed_m_s), step, force_outputs, inputs
        ),
        PARAMETERS: parameter_values(speed_m_s, crossfall, ("",)),
        FMPY_PARAMETERS: parameter_values(speed_m_s, crossfall, (f"{ROAD}.", f"{VEHICLE}.")),
        ROAD_SOURCE: road_fmu_bytes(road_base_fmu, profile, geometry),
        vehicle_source: vehicle,
    }
    return write_fixed_zip(out, entries)


@dataclass(frozen=True)
class SystemPackage:
    """What an .ssp written by write_ssp holds, read back (for checks of a host's run)."""

    path: Path
    step_s: float
    stop_time_s: float
    speed_m_s: float
    crossfall: float
    vehicle_entry: str  # the vehicle FMU inside the package
    profile_csv: bytes  # the road the RoadProfile FMU plays
    #: The vehicle's tyre-force outputs and their wheel labels (its layout), once it is read.
    force_outputs: tuple[str, ...] = TYRE_FORCES
    labels: tuple[str, ...] = TYRES
    #: The vehicle's geometry inputs the road's outputs are connected to (vehicle_geometry_inputs).
    geometry_inputs: tuple[str, ...] = ()
    #: The entries a host reads: the SSD, every source it names, fmpy's parameter set.
    host_entries: tuple[str, ...] = (SSD, FMPY_PARAMETERS)

    def geometry(self) -> RoadGeometry | None:
        """The road's geometry per station as the vehicle is fed it (0 and 0 on a road without
        geometry), or None when nothing is connected."""
        if not self.geometry_inputs:
            return None
        return shipped_geometry(self.profile_csv, f"{self.path.name}: {MODEL_IDENTIFIER}")

    def checked_copy(self, target: Path) -> Path:
        """A fresh archive of the checked entries the hosts read, and no other (documentation/,
        extra/, an entry nobody references: a host never meets one by another name); every
        entry of the package is checked all the same (archive.checked_bytes)."""
        fmus = (ROAD_SOURCE, self.vehicle_entry)  # what the hosts unpack: rebuilt as checked
        with zipfile.ZipFile(io.BytesIO(checked_bytes(self.path, "SSP package", fmus))) as package:
            return write_fixed_zip(target, {n: package.read(n) for n in self.host_entries})

    def extract_vehicle(self, folder: Path) -> Path:
        """The vehicle FMU, copied out of the package into folder."""
        target = folder / Path(self.vehicle_entry).name
        with zipfile.ZipFile(self.path) as package:
            target.write_bytes(package.read(self.vehicle_entry))
        return target


def read_system(path: Path) -> SystemPackage:
    """Read back an .ssp of `harness ssp`; UsageError when it is something else or names an
    entry a host could read otherwise, ArchiveError when its entries are unsafe to unpack."""
    names = {i.filename for i in check_archive(path, "SSP package") if not i.is_dir()}
    try:
        with zipfile.ZipFile(path) as package:
            return _read_package(path, package, names)
    except (UsageError, ArchiveError):
        raise
    except (
        OSError,
        zipfile.BadZipFile,
        KeyError,
        AttributeError,
        TypeError,
        ValueError,
    ) as error:
        raise UsageError(
            f"{path}: not an SSP package written by 'harness ssp' ({error})"
        ) from error


def _read_package(path: Path, package: zipfile.ZipFile, names: set[str]) -> SystemPackage:
    ssd = ssp_file(path, package, SSD, SSD_SCHEMA)
    values = _parameter_values(path, package, PARAMETERS)
    _check_fmpy_parameters(path, values, _parameter_values(path, package, FMPY_PARAMETERS))
    experiment = ssd.find("ssd:DefaultExperiment", NS)
    step = experiment.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize")
    vehicle_source = _vehicle_source(path, ssd, names)
    sources = check_sources(path, ssd, names)
    _check_bindings(path, ssd)
    road = package.read(ROAD_SOURCE)
    check_nested(road, f"FMU {ROAD_SOURCE!r} in SSP package {path}")
    with zipfile.ZipFile(io.BytesIO(road)) as road_fmu:
        profile = road_fmu.read("resources/profile.csv")
    vehicle_fmu = package.read(vehicle_source)
    check_nested(vehicle_fmu, f"FMU {vehicle_source!r} in SSP package {path}")
    geometry_inputs = vehicle_geometry_inputs(_model_description(vehicle_fmu))
    _check_connections(path, ssd, geometry_inputs)
    return SystemPackage(
        path=path,
        step_s=float(step),
        stop_time_s=float(experiment.get("stopTime")),
        speed_m_s=values["speed"],
        crossfall=values["crossfall"],
        vehicle_entry=vehicle_source,
        profile_csv=profile,
        geometry_inputs=geometry_inputs,
        host_entries=tuple(sorted({SSD, FMPY_PARAMETERS, *sources})),
    )


def ssp_file(path: Path, package: zipfile.ZipFile, name: str, schema: str) -> Element:
    """The XML entry `name` of the package at path, refused (UsageError) unless every host
    reads it alike: UTF-8 (SSP 1.0, 5 and 6: "The file MUST use the UTF-8 encoding"), no
    document type declaration (its entities would be read three ways: an external one reads a
    file, which fmpy's lxml leaves undefined and xml.etree skips in an attribute), well-formed,
    and valid against the SSP 1.0 schema fmpy holds it to."""
    if name not in package.namelist():
        raise UsageError(f"{path}: not an SSP package written by 'harness ssp' (it has no {name})")
    data = package.read(name)
    label = f"{path}: {name}"
    doctype = functools.partial(_refuse_doctype, label)
    if problem := utf8_xml_problem(data, "SSP 1.0 requires UTF-8", StartDoctypeDeclHandler=doctype):
        raise UsageError(f"{label} {problem}")
    _check_schema(label, data, schema)
    return fromstring(data)


def _refuse_doctype(label: str, *_) -> None:
    raise UsageError(
        f"{label} has a <!DOCTYPE> (a document type, whose entities can read files or expand"
        " without bound); SSP files need none"
    )


@functools.cache
def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(file=str(SCHEMAS / name))


def _check_schema(label: str, data: bytes, schema: str) -> None:
    """Refuse what fmpy's simulate_ssp would refuse with a bare Exception (an internal error)."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    validator = _schema(schema)
    if not validator.validate(etree.fromstring(data, parser)):
        error = validator.error_log[0]
        raise UsageError(f"{label} is not valid SSP 1.0 (line {error.line}: {error.message})")


def _parameter_values(path: Path, package: zipfile.ZipFile, name: str) -> dict[str, float]:
    """The Real parameters of a parameter set, by name; refused if one is named twice."""
    parameters = list(ssp_file(path, package, name, SSV_SCHEMA).iter(f"{{{NS['ssv']}}}Parameter"))
    values = {p.get("name"): float(p.find("ssv:Real", NS).get("value")) for p in parameters}
    if len(values) != len(parameters):
        raise UsageError(f"{path}: {name} names a parameter twice")
    return values


def _check_fmpy_parameters(path: Path, values: dict[str, float], fmpy_values: dict) -> None:
    """fmpy runs with its own parameter set: it must be the bound one, prefixed (ssp.py)."""
    expected = {f"{c}.{k}": v for c in (ROAD, VEHICLE) for k, v in values.items()}
    if fmpy_values != expected:
        raise UsageError(
            f"{path}: {FMPY_PARAMETERS} does not hold the values of {PARAMETERS} for '{ROAD}'"
            f" and '{VEHICLE}' ({expected}); fmpy would run another set-up than the other hosts"
        )


def _vehicle_source(path: Path, ssd: Element, names: set[str]) -> str:
    """The truck's source, after the components are found to be the road and the truck, once
    each, the road from ROAD_SOURCE and the truck from another FMU in the package."""
    components = [(c.get("name"), c.get("source")) for c in ssd.iter(f"{{{NS['ssd']}}}Component")]
    found = [name for name, _ in components]
    if twice := sorted({name for name in found if found.count(name) > 1}, key=str):
        raise UsageError(f"{path}: {SSD} has the component {twice[0]!r} twice")
    sources = dict(components)
    if set(sources) != {ROAD, VEHICLE} or sources[ROAD] != ROAD_SOURCE:
        raise UsageError(
            f"{path}: its components are not the ones 'harness ssp' writes ('{ROAD}' from"
            f" {ROAD_SOURCE} and '{VEHICLE}' from the vehicle's .fmu)"
        )
    vehicle = sources[VEHICLE]
    if not is_fmu(vehicle) or vehicle not in names or vehicle.lower() == ROAD_SOURCE.lower():
        raise UsageError(
            f"{path}: its component '{VEHICLE}' is {vehicle!r}, which is not an FMU in the"
            " package beside the road's"
        )
    return vehicle


def check_sources(path: Path, ssd: Element, names: set[str]) -> set[str]:
    """Every source in the SSD (its components', ParameterBindings', and any other SSD element's),
    refused unless each host reads it as the entry of that literal name (source_problem), the
    package holds that entry, and it is an FMU's or a parameter set's; the set of them."""
    sources = set()
    for element in ssd.iter():  # (an ssm:MappingEntry's source is a parameter's name)
        if (source := element.get("source")) is None or not element.tag.startswith(_SSD_TAG):
            continue
        tag = element.tag.rsplit("}", 1)[-1]
        what = f"{path}: {SSD}: {tag} source {source!r}"
        if problem := source_problem(source):
            raise UsageError(f"{what} {problem}")
        if source not in names:
            raise UsageError(f"{what} is not an entry of the package")
        if tag not in ("Component", "ParameterBinding"):
            raise UsageError(
                f"{what}: 'harness ssp' references nothing but FMUs and parameter sets"
            )
        sources.add(source)
    return sources


def _check_bindings(path: Path, ssd: Element) -> None:
    """Each component bound to PARAMETERS alone, as `harness ssp` writes it: drive runs with
    its values, so every host must too."""
    binding = f"{{{NS['ssd']}}}ParameterBinding"
    components = list(ssd.iter(f"{{{NS['ssd']}}}Component"))
    # a prefix, inline values or a mapping would give the hosts other names or values
    bound = [[(b.attrib, len(b)) for b in c.iter(binding)] for c in components]
    plain = [[({"source": PARAMETERS}, 0)]] * len(components)
    if bound != plain or len(list(ssd.iter(binding))) != len(bound):
        found = ", ".join(repr(b.get("source")) for b in ssd.iter(binding))
        raise UsageError(
            f"{path}: its parameter bindings ({found or 'none'}) are not the ones 'harness ssp'"
            f" writes: each component bound to {PARAMETERS} alone, without a prefix or a"
            " mapping (drive runs with its values)"
        )


def _check_connections(path: Path, ssd: Element, geometry_inputs: tuple[str, ...]) -> None:
    """Refuse connections other than the ones `harness ssp` writes for this vehicle, each once:
    the heights, and the geometry to each geometry input it declares."""
    keys = ("startElement", "startConnector", "endElement", "endConnector")
    found = sorted(
        tuple(c.get(k, "") for k in keys) for c in ssd.iter(f"{{{NS['ssd']}}}Connection")
    )
    if found != sorted(connections(geometry_inputs)):
        written = ", ".join(f"{a}.{b} -> {c}.{d}" for a, b, c, d in connections(geometry_inputs))
        raise UsageError(
            f"{path}: its connections are not the ones 'harness ssp' writes for its vehicle"
            f" ({written})"
        )


# ----- the command -------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_road_arguments(parser)
    parser.add_argument("--speed", type=float, default=80.0, help="km/h (0-250, default 80)")
    parser.add_argument(
        "--crossfall", type=float, default=0.0, help="%%, + = left side lower (default 0)"
    )
    add_fmu_argument(parser, "vehicle FMU; the native one runs in any host", NATIVE_FMU)
    add_vehicle_argument(parser)
    parser.add_argument("--out", type=Path, required=True, help="the .ssp to write")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if problem := speed_problem(args.speed):
        raise UsageError(f"--speed {problem}")
    if problem := crossfall_problem(args.crossfall / 100.0):
        raise UsageError(f"--crossfall {args.crossfall:g} %: {problem}")
    vehicle = existing_fmu(args.fmu)
    runner = FmuRunner(vehicle, args.vehicle)  # refuses an FMU that breaks the contract
    if runner.vehicle_file is not None:
        raise UsageError(
            f"{vehicle.name}: ssp packages the project's vehicles (road_left/right in, tyre"
            f" forces in N out), not one mapped by a vehicle file ({runner.layout.describe()})"
        )
    road_base = existing_fmu(args.road_fmu)
    setup = (args.speed / 3.6, args.crossfall / 100.0, ())
    runner.check_parameters(runner.layout.fmu_parameters(*setup))
    profile, geometry = road_and_geometry(args)
    inputs = vehicle_geometry_inputs(runner.md)
    _check_total_crossfall(geometry, inputs, setup[1])
    section = test_section(profile, float(axle_positions_of(runner, *setup)[-1]), "the road")
    out = output_file(args.out)
    if out.suffix.lower() != ".ssp":
        raise UsageError(f"--out {out}: an SSP package's file name ends in .ssp (hosts go by it)")
    speed = args.speed / 3.6
    path = write_ssp(
        profile,
        vehicle,
        road_base,
        speed,
        args.crossfall / 100.0,
        out,
        runner.layout.force_outputs,
        geometry,
    )
    connected = f", geometry to {', '.join(inputs)}" if inputs else ""
    print(
        f"wrote {path}: {vehicle.name} on {MODEL_IDENTIFIER}"
        f" ({profile.x.size} stations{connected}),"
        f" speed {speed:.6g} m/s, crossfall {args.crossfall:g} %, step"
        f" {communication_step(profile, speed):.6g} s, stop time {stop_time(profile, speed):.6g} s,"
        f" parameter set '{PARAMETER_SET}'; drive's test section {section[0]:g} to"
        f" {section[1]:.6g} m"
    )
    if geometry is not None and (note := runner.layout.ignored_geometry(*_tracks(geometry))):
        print(f"note: {note}")  # as drive says it; the package leaves them out as drive does
    for warning in _warnings(profile, geometry, inputs, speed):
        print(f"warning: {warning}", file=sys.stderr)
    return 0


def _tracks(geometry: RoadGeometry) -> tuple[np.ndarray, np.ndarray]:
    return geometry.crossfall, geometry.curvature_1_m


def _check_total_crossfall(
    geometry: RoadGeometry | None, inputs: tuple[str, ...], crossfall: float
) -> None:
    """The vehicle adds road_crossfall to its crossfall parameter: refuse a sum beyond the
    models' range here, in one line, rather than at the vehicle's initialisation or later."""
    if geometry is None or "road_crossfall" not in inputs:
        return
    total = crossfall + geometry.crossfall
    k = int(np.argmax(np.abs(total)))
    if abs(total[k]) > MAX_ABS_CROSSFALL:
        raise UsageError(
            f"--crossfall {crossfall * 100:g} % and the road's crossfall {geometry.crossfall[k]:g}"
            f" at x = {geometry.x_m[k]:g} m add up to {total[k] * 100:.4g} %, beyond"
            f" +-{MAX_ABS_CROSSFALL * 100:g} %"
        )


def _warnings(
    profile: RoadProfile, geometry: RoadGeometry | None, inputs: tuple[str, ...], speed: float
) -> list[str]:
    """What the hosts will do differently from drive, and why."""
    found = []
    start = max(abs(profile.left[0]), abs(profile.right[0]))
    if start > 0:
        found.append(
            f"the road starts {start * 1e3:.3g} mm off zero: fmpy's simulate_ssp starts"
            " every input at 0 and gives the truck that step at t = 0 (libcosim and ecos pass the"
            " first height in initialisation; docs/toolchains.md)"
        )
    tracks = dict(zip(GEOMETRY_OUTPUTS, _tracks(geometry))) if geometry is not None else {}
    for name in (n for n in inputs if n in tracks and tracks[n][0] != 0):
        found.append(
            f"the road's {name} is {tracks[name][0]:g} at its start: fmpy's simulate_ssp starts"
            " it at 0 and gives the truck that step at t = 0 (docs/toolchains.md)"
        )
    step = communication_step(profile, speed)
    drift = abs(step - profile.spacing_m / speed) * speed * (profile.x.size - 1)
    if drift > 1e-6 * profile.spacing_m:
        found.append(
            f"spacing / speed is not a whole number of nanoseconds; hosts step"
            f" {step:.9f} s, so the front axle ends {drift * 1e3:.2g} mm off the road's last"
            " station and the road FMU interpolates between samples (docs/toolchains.md)"
        )
    return found
