"""The interface contract every vehicle FMU of the project follows (README, "Interface contract").

The harness checks an FMU against it before driving it, and names whatever is missing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmpy.model_description import ModelDescription

ROAD_INPUTS = ("road_left", "road_right")
TYRE_FORCES = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")
REQUIRED_PARAMETERS = ("speed", "crossfall")
#: The FMI versions the harness drives (co-simulation): fmpy's FMU2Slave or FMU3Slave.
FMI_VERSIONS = ("2.0", "3.0")
#: A real variable's type: Real in FMI 2.0, Float64 in FMI 3.0 (the harness feeds doubles).
REAL_TYPES = ("Real", "Float64")
#: Outputs a vehicle FMU may offer for the validation plots; the harness uses those present.
DIAGNOSTICS = ("roll_s", "pitch_s", "roll_uf", "roll_ur", "Fy_f", "Fy_r", "M_arb_f", "M_arb_r")
LIFTOFF = "liftoff_time"
#: Road heights the contract admits [m]: finite and within +-10 km of the datum. A vehicle FMU
#: discards a step with anything else; the harness refuses such a road before it starts.
MAX_ROAD_HEIGHT_M = 1.0e4
#: Forward speeds the harness drives at [km/h]: above 0 and at most this. No road vehicle runs
#: faster; a larger number is a slip of a digit (800 for 80) or of the units, and at 1e9 km/h a
#: run used to give criteria of a truck standing still.
MAX_SPEED_KMH = 250.0


def speed_problem(speed_kmh: float) -> str | None:
    """Why the harness will not drive at this speed [km/h], or None."""
    if math.isfinite(speed_kmh) and 0 < speed_kmh <= MAX_SPEED_KMH:
        return None
    return f"must be > 0 and at most {MAX_SPEED_KMH:g} km/h, got {speed_kmh:g}"


class ContractError(ValueError):
    """The FMU does not follow the interface contract; the message says how."""


@dataclass(frozen=True)
class ContractCheck:
    """Which optional parts of the contract an FMU offers."""

    diagnostics: tuple[str, ...]
    has_liftoff: bool
    parameters: tuple[str, ...]


def check_contract(md: ModelDescription, source: str) -> ContractCheck:
    """Check a model description against the contract; raise ContractError naming every gap."""
    problems = []
    if md.fmiVersion not in FMI_VERSIONS:
        problems.append(f"FMI version is {md.fmiVersion}, the contract needs 2.0 or 3.0")
    if md.coSimulation is None:
        problems.append("it has no CoSimulation interface")
    by_name = {v.name: v for v in md.modelVariables}

    def need(names: tuple[str, ...], causality: str) -> None:
        for name in names:
            variable = by_name.get(name)
            if variable is None:
                problems.append(f"missing {causality} '{name}'")
            elif variable.causality != causality:
                problems.append(
                    f"'{name}' is {_article(variable.causality)} {variable.causality}, the"
                    f" contract needs {causality}"
                )
            elif variable.type not in REAL_TYPES:
                problems.append(
                    f"'{name}' is {variable.type}, the contract needs Real (Float64 in FMI 3.0)"
                )

    need(ROAD_INPUTS, "input")
    need(TYRE_FORCES, "output")
    need(REQUIRED_PARAMETERS, "parameter")
    if problems:
        raise ContractError(f"{source} breaks the interface contract: " + "; ".join(problems))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    return ContractCheck(
        diagnostics=tuple(n for n in DIAGNOSTICS if n in outputs),
        has_liftoff=LIFTOFF in outputs,
        parameters=tuple(v.name for v in md.modelVariables if v.causality == "parameter"),
    )


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"
