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
import io
import math
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, ParseError, SubElement, fromstring, tostring

import numpy as np
from fmpy import read_model_description
from fmpy.model_description import ModelDescription

from ..cli_common import (
    NATIVE_FMU,
    UsageError,
    add_fmu_argument,
    add_vehicle_argument,
    existing_fmu,
    output_file,
)
from ..road.generator import RoadProfile
from ..road.geometry import MAX_ABS_CROSSFALL, RoadGeometry
from ..runs.criteria import TYRES
from ..runs.drive import test_section
from ..runs.run import axle_positions_of
from ..vehicles.archive import check_archive, check_nested, checked_bytes
from ..vehicles.contract import ROAD_INPUTS, TYRE_FORCES, speed_problem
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
            f"resources/{MODEL_IDENTIFIER}.fmu",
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
    vehicle_source = f"resources/{vehicle_fmu.name}"
    if vehicle_source == f"resources/{MODEL_IDENTIFIER}.fmu":
        raise UsageError(
            f"--fmu {vehicle_fmu}: a vehicle FMU named {vehicle_fmu.name} would replace the road's"
            " in the package; rename it"
        )
    step = communication_step(profile, speed_m_s)
    vehicle = checked_bytes(vehicle_fmu, "--fmu")
    inputs = vehicle_geometry_inputs(_model_description(vehicle))
    entries = {
        "SystemStructure.ssd": system_structure(
            vehicle_source, stop_time(profile, speed_m_s), step, force_outputs, inputs
        ),
        PARAMETERS: parameter_values(speed_m_s, crossfall, ("",)),
        FMPY_PARAMETERS: parameter_values(speed_m_s, crossfall, (f"{ROAD}.", f"{VEHICLE}.")),
        f"resources/{MODEL_IDENTIFIER}.fmu": road_fmu_bytes(road_base_fmu, profile, geometry),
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

    def geometry(self) -> RoadGeometry | None:
        """The road's geometry per station as the vehicle is fed it (0 and 0 on a road without
        geometry), or None when nothing is connected."""
        if not self.geometry_inputs:
            return None
        return shipped_geometry(self.profile_csv, f"{self.path.name}: {MODEL_IDENTIFIER}")

    def extract_vehicle(self, folder: Path) -> Path:
        """The vehicle FMU, copied out of the package into folder."""
        target = folder / Path(self.vehicle_entry).name
        with zipfile.ZipFile(self.path) as package:
            target.write_bytes(package.read(self.vehicle_entry))
        return target


def read_system(path: Path) -> SystemPackage:
    """Read back an .ssp of `harness ssp`; UsageError when it is something else, ArchiveError
    when its entries are unsafe to unpack."""
    names = {i.filename for i in check_archive(path, "SSP package") if not i.is_dir()}
    try:
        with zipfile.ZipFile(path) as package:
            ssd = fromstring(package.read("SystemStructure.ssd"))
            ssv = fromstring(package.read(PARAMETERS))
            road = package.read(f"resources/{MODEL_IDENTIFIER}.fmu")
        values = {
            p.get("name"): float(p.find("ssv:Real", NS).get("value"))
            for p in ssv.iter(f"{{{NS['ssv']}}}Parameter")
        }
        experiment = ssd.find("ssd:DefaultExperiment", NS)
        step = experiment.find(".//osp:FixedStepAlgorithm", NS).get("baseStepSize")
        components = {c.get("name"): c.get("source") for c in ssd.iter(f"{{{NS['ssd']}}}Component")}
        with zipfile.ZipFile(io.BytesIO(road)) as road_fmu:
            profile = road_fmu.read("resources/profile.csv")
        road_source = f"resources/{MODEL_IDENTIFIER}.fmu"
        if set(components) != {ROAD, VEHICLE} or components[ROAD] != road_source:
            raise UsageError(
                f"{path}: its components are not the ones 'harness ssp' writes ('{ROAD}' from"
                f" {road_source} and '{VEHICLE}' from the vehicle's .fmu)"
            )
        if not components[VEHICLE].endswith(".fmu") or components[VEHICLE] not in names:
            raise UsageError(
                f"{path}: its component '{VEHICLE}' is {components[VEHICLE]!r}, which is not an"
                " FMU in the package"
            )
        with zipfile.ZipFile(path) as package:
            vehicle_fmu = package.read(components[VEHICLE])
        check_nested(vehicle_fmu, f"FMU {components[VEHICLE]!r} in SSP package {path}")
        vehicle = _model_description(vehicle_fmu)
        geometry_inputs = vehicle_geometry_inputs(vehicle)
        _check_connections(path, ssd, geometry_inputs)
        return SystemPackage(
            path=path,
            step_s=float(step),
            stop_time_s=float(experiment.get("stopTime")),
            speed_m_s=values["speed"],
            crossfall=values["crossfall"],
            vehicle_entry=components[VEHICLE],
            profile_csv=profile,
            geometry_inputs=geometry_inputs,
        )
    except UsageError:
        raise
    except (
        OSError,
        zipfile.BadZipFile,
        ParseError,
        KeyError,
        AttributeError,
        TypeError,
        ValueError,
    ) as error:
        raise UsageError(
            f"{path}: not an SSP package written by 'harness ssp' ({error})"
        ) from error


def _check_connections(path: Path, ssd: Element, geometry_inputs: tuple[str, ...]) -> None:
    """Refuse connections other than the ones `harness ssp` writes for this vehicle: the
    heights, and the geometry to each geometry input it declares."""
    found = {
        tuple(c.get(k) for k in ("startElement", "startConnector", "endElement", "endConnector"))
        for c in ssd.iter(f"{{{NS['ssd']}}}Connection")
    }
    if found != set(connections(geometry_inputs)):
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
    if not (math.isfinite(args.crossfall) and abs(args.crossfall) <= 15):
        raise UsageError(f"--crossfall must be within +-15 %, got {args.crossfall}")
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
