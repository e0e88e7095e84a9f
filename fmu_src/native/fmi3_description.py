"""The FMI 3.0 modelDescription.xml of a native FMU, derived from its FMI 2.0 one.

The FMI 2.0 modelDescription.xml stays the one source of truth (build.py writes it from the Python
model, or harness/toolchain/road_fmu.py for the road): `fmi3_model_description` turns it into the
FMI 3.0 form of the same FMU, with the same variable names, descriptions, value references, units,
start values, ranges, log categories and default experiment:

- `guid` becomes `instantiationToken`; `<CoSimulation>` keeps the capabilities FMI 3.0 still has
  (FMI 2.0's memory-management, interpolation and asynchronous flags, and `<SourceFiles>`, which
  FMI 3.0 moved to sources/buildDescription.xml, are dropped);
- each `<ScalarVariable>` with its `<Real>` becomes a `<Float64>` (`Integer` an `Int32`, `String` a
  `String` with a `<Start>` element), the type's attributes on the variable;
- FMI 3.0 requires exactly one independent variable: `time` [s] is added, with the value reference
  one past the highest of the FMI 2.0 build (`time_value_reference`), so that no other changes;
  the FMI 3.0 build answers fmi3GetFloat64 for it (FMU_TIME_VR, fmu_src/native/fmi2_common.h);
- `<ModelStructure>`'s `<Outputs>`/`<InitialUnknowns>` `<Unknown index=...>` become `<Output>` and
  `<InitialUnknown>` naming value references, their `dependencies` mapped from indices to value
  references (an empty list stays empty: the outputs depend on no input).

Run as a script, it prints the FMI 3.0 modelDescription.xml of an FMI 2.0 FMU or XML file.
"""

from __future__ import annotations

import re
import sys
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, fromstring, tostring

#: FMI 2.0 variable types -> FMI 3.0's.
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: The attributes of <fmiModelDescription> both versions have.
ROOT_ATTRIBUTES = (
    "modelName",
    "description",
    "author",
    "version",
    "copyright",
    "license",
    "generationTool",
    "generationDateAndTime",
    "variableNamingConvention",
)
#: <CoSimulation> attributes: FMI 2.0 name -> FMI 3.0 name (the others have no FMI 3.0 twin).
CO_SIMULATION = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
}
#: The ScalarVariable attributes FMI 3.0 keeps on the variable.
VARIABLE_ATTRIBUTES = (
    "name",
    "valueReference",
    "description",
    "causality",
    "variability",
    "initial",
    "canHandleMultipleSetPerTimeInstant",
)
#: A status named in FMI 2.0 words.
STATUS = re.compile(r"\bfmi2(OK|Warning|Discard|Error|Fatal|Pending)\b")
#: The independent variable FMI 3.0 requires.
TIME = "time"


def time_value_reference(fmi2: bytes) -> int:
    """The value reference of `time` in the FMI 3.0 build: one past the FMI 2.0 build's highest."""
    root = fromstring(fmi2)
    return 1 + max(int(v.get("valueReference")) for v in root.iter("ScalarVariable"))


def fmi3_model_description(fmi2: bytes, token: str | None = None) -> bytes:
    """The FMI 3.0 modelDescription.xml of the FMU whose FMI 2.0 modelDescription.xml is fmi2;
    token: its instantiationToken (default: the FMI 2.0 GUID)."""
    source = fromstring(fmi2)
    if source.get("fmiVersion") != "2.0":
        raise ValueError(
            f"not an FMI 2.0 modelDescription.xml (fmiVersion {source.get('fmiVersion')})"
        )
    co_simulation = source.find("CoSimulation")
    if co_simulation is None or source.find("ModelExchange") is not None:
        raise ValueError("only a co-simulation FMU (no model exchange) is converted")
    if source.find("TypeDefinitions") is not None:
        raise ValueError("<TypeDefinitions> are not converted: no FMU of the project declares any")
    root = Element(
        "fmiModelDescription",
        fmiVersion="3.0",
        modelName=source.get("modelName"),
        instantiationToken=token or source.get("guid"),
    )
    for name in ROOT_ATTRIBUTES:
        if name != "modelName" and source.get(name) is not None:
            root.set(name, source.get(name))
    SubElement(
        root,
        "CoSimulation",
        {CO_SIMULATION[k]: v for k, v in co_simulation.attrib.items() if k in CO_SIMULATION},
    )
    units = _copy(source.find("UnitDefinitions"))
    if units is None:  # an Element without children is falsy: test for None, never its truth
        units = Element("UnitDefinitions")
    if not any(u.get("name") == "s" for u in units):
        SubElement(SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    root.append(units)
    for section in ("LogCategories", "DefaultExperiment"):
        if source.find(section) is not None:
            root.append(_copy(source.find(section)))
    for category in root.iterfind("LogCategories/Category"):  # "fmi2Discard" -> "fmi3Discard"
        if category.get("description") is not None:
            category.set("description", STATUS.sub(r"fmi3\1", category.get("description")))
    scalars = source.findall("ModelVariables/ScalarVariable")
    if any(v.get("name") == TIME for v in scalars):
        raise ValueError(f"the FMU has a variable named {TIME!r}: FMI 3.0's independent one")
    variables = SubElement(root, "ModelVariables")
    SubElement(
        variables,
        "Float64",
        name=TIME,
        valueReference=str(time_value_reference(fmi2)),
        description="simulation time",
        causality="independent",
        variability="continuous",
        unit="s",
    )
    for scalar in scalars:
        variables.append(_variable(scalar))
    structure = SubElement(root, "ModelStructure")
    references = [v.get("valueReference") for v in scalars]  # FMI 2.0 index - 1 -> reference
    for section, element in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in source.findall(f"ModelStructure/{section}/Unknown"):
            attributes = {"valueReference": references[int(unknown.get("index")) - 1]}
            if unknown.get("dependencies") is not None:
                attributes["dependencies"] = " ".join(
                    references[int(i) - 1] for i in unknown.get("dependencies").split()
                )
            if unknown.get("dependenciesKind") is not None:
                attributes["dependenciesKind"] = unknown.get("dependenciesKind")
            SubElement(structure, element, attributes)
    return parseString(tostring(root, "UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _copy(element: Element | None) -> Element | None:
    """A deep copy of element, without the whitespace text of a pretty-printed file."""
    if element is None:
        return None
    copy = Element(element.tag, dict(element.attrib))
    for child in element:
        copy.append(_copy(child))
    return copy


def _variable(scalar: Element) -> Element:
    """One FMI 2.0 ScalarVariable as its FMI 3.0 variable element."""
    (kind,) = [child for child in scalar if child.tag in (*TYPES, "Enumeration")]
    if kind.tag not in TYPES:
        raise ValueError(f"variable {scalar.get('name')!r}: {kind.tag} is not converted")
    attributes = {k: scalar.get(k) for k in VARIABLE_ATTRIBUTES if scalar.get(k) is not None}
    typed = dict(kind.attrib)
    start = typed.pop("start", None)
    if typed.pop("derivative", None) is not None:
        raise ValueError(f"variable {scalar.get('name')!r}: derivatives are not converted")
    variable = Element(TYPES[kind.tag], {**attributes, **typed})
    if start is not None:
        if kind.tag == "String":
            SubElement(variable, "Start", value=start)
        else:
            variable.set("start", start)
    return variable


def main(argv: list[str]) -> int:
    path = Path(argv[0])
    if path.suffix == ".fmu":
        with zipfile.ZipFile(path) as archive:
            xml = archive.read("modelDescription.xml")
    else:
        xml = path.read_bytes()
    sys.stdout.buffer.write(fmi3_model_description(xml))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
