"""Completes pythonfmu's modelDescription.xml: units, output dependencies, InitialUnknowns.

pythonfmu 0.7 writes none of them, and fmpy's validator rightly insists on InitialUnknowns for
outputs whose initial value is calculated (../shared/notes/fmi-notes.md).
"""

from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

#: The log categories of every FMU of the project, in the order declared (FMI 2.0, 2.2.4). The
#: binaries send each message under its status's category (fmi2OK: logEvents), and the
#: categories fmi2SetDebugLogging may enable are these.
LOG_CATEGORIES: dict[str, str] = {
    "logEvents": (
        "events, sent with debug logging on: the static wheel loads at initialisation, a wheel"
        " leaving the road and every wheel back on it"
    ),
    "logStatusWarning": "messages with status fmi2Warning (a vehicle FMU has none to send)",
    "logStatusDiscard": (
        "steps discarded (fmi2Discard): road input or geometry out of range, a result beyond any"
        " tyre's force; the outputs hold their last values"
    ),
    "logStatusError": (
        "calls refused (fmi2Error): parameters or set-up refused, calls out of state, unknown"
        " variables"
    ),
    "logStatusFatal": (
        "messages with status fmi2Fatal: never sent, every failure leaves the instance usable"
    ),
}
#: SI base-unit exponents of every unit the project's FMUs use.
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "rad": {"rad": 1},
    "1/rad": {"rad": -1},
    "1/m": {"m": -1},
    "s": {"s": 1},
    "1": {},
}


def complete_model_description(
    root: Element, units: dict[str, str], ranges: dict[str, tuple[float, float]]
) -> None:
    """Add UnitDefinitions, unit attributes, min and max (ranges: name -> the values the FMU
    takes, beyond which it refuses a value), output dependencies and InitialUnknowns, and name
    the variable naming convention of every FMU of the project: flat (no hierarchical names).

    Outputs are computed at the end of a step from the state, so none depends directly on an
    input: `dependencies=""` says so and spares a master an algebraic loop. In initialisation
    mode the outputs are the static loads, which depend on every parameter and the initial
    road heights: InitialUnknowns carry no dependencies attribute, which means "all knowns".
    """
    used = sorted({units[name] for name in units})
    definitions = Element("UnitDefinitions")
    for unit in used:
        node = SubElement(definitions, "Unit", name=unit)
        SubElement(node, "BaseUnit", {k: str(v) for k, v in UNIT_EXPONENTS[unit].items()})
    # Schema order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
    position = [child.tag for child in root].index("CoSimulation") + 1
    root.insert(position, definitions)
    root.set("variableNamingConvention", "flat")

    variables = root.find("ModelVariables")
    outputs = []
    for index, variable in enumerate(variables, start=1):
        name = variable.get("name")
        real = variable.find("Real")
        if name in units and real is not None:
            real.set("unit", units[name])
        if name in ranges and real is not None:
            real.set("min", repr(float(ranges[name][0])))
            real.set("max", repr(float(ranges[name][1])))
        if variable.get("causality") == "output":
            outputs.append(index)

    structure = root.find("ModelStructure")
    for unknown in structure.find("Outputs"):
        unknown.set("dependencies", "")
    initial = SubElement(structure, "InitialUnknowns")
    for index in outputs:
        SubElement(initial, "Unknown", index=str(index))


def make_reproducible(root: Element, sources: list[Path]) -> None:
    """Derive the GUID from the model's sources and drop the build date.

    The same sources then give the same modelDescription.xml, hence the same FMU sha256.
    """
    digest = hashlib.sha256()
    for path in sorted(sources):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    root.set("guid", f"{{{uuid.UUID(digest.hexdigest()[:32])}}}")
    root.attrib.pop("generationDateAndTime", None)
