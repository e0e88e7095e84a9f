"""Completes pythonfmu's modelDescription.xml: units, output dependencies, InitialUnknowns.

pythonfmu 0.7 writes none of them, and fmpy's validator rightly insists on InitialUnknowns for
outputs whose initial value is calculated (../shared/notes/fmi-notes.md).
"""

from __future__ import annotations

import hashlib
import uuid
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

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


def complete_model_description(root: Element, units: dict[str, str]) -> None:
    """Add UnitDefinitions, unit attributes, output dependencies and InitialUnknowns.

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

    variables = root.find("ModelVariables")
    outputs = []
    for index, variable in enumerate(variables, start=1):
        name = variable.get("name")
        real = variable.find("Real")
        if name in units and real is not None:
            real.set("unit", units[name])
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
