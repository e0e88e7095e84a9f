"""FMU parameters: what one is (name, default, SI unit, meaning) and the range checks all share.

Each model's parameter table (e.g. `truck9dof_lib.parameters.PARAMETERS`) is a tuple of
ParameterSpec; the FMI face registers one fixed FMI parameter per entry.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class Plausible:
    """The values a model admits for one kind of parameter: what a road vehicle can have, with
    room to spare. Beyond them a number is a slip of a digit or of the units, and the model's
    numbers stop meaning anything (docs/fmi.md, "Parameters a set-up may have")."""

    kind: str  # what is bounded, in the plural, for the message: "stiffnesses"
    low: float
    high: float


@dataclass(frozen=True)
class ParameterSpec:
    """One FMU parameter: its FMI name, default, SI unit and meaning."""

    name: str
    default: float
    unit: str
    description: str
    must_be_positive: bool = False
    plausible: Plausible | None = None
    #: A parameter that picks one of several variants: the names of codes 0, 1, ... (FMI 2.0
    #: has no enumerated parameters in this project's faces, so the code is a Real).
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # modelDescription's min is the plausible low, and FMI's min is inclusive: a value that
        # must be > 0 needs a low above 0, or the FMU would declare a value it refuses.
        if self.must_be_positive and self.plausible is not None and self.plausible.low <= 0.0:
            raise ValueError(f"parameter '{self.name}' must be > 0: its plausible low must be too")
        if self.choices and (
            self.plausible != coded(self.choices)
            or codes_text(self.choices) not in self.description
        ):
            raise ValueError(
                f"parameter '{self.name}' picks a variant: its range is its codes, and its"
                f" description names them: ({codes_text(self.choices)})"
            )

    def code_problem(self, value: float) -> str:
        """Why value is not one of the codes of a parameter with choices, or ""."""
        if not self.choices or (
            math.isfinite(value) and value == int(value) and 0 <= value < len(self.choices)
        ):
            return ""
        return f"parameter '{self.name}' = {value} is not one of {self.codes_named()}"

    def codes_named(self) -> str:
        """The codes in the refusal's words: "0 (truck), 1 (quasi_static)" (the native build's
        message is made of it too)."""
        return ", ".join(f"{k} ({name})" for k, name in enumerate(self.choices))


def codes_text(choices: tuple[str, ...]) -> str:
    """How the description of a parameter with choices names its codes, so that a master (the
    harness's --with NAME=VALUE) can set one by name: "codes: 0 truck, 1 quasi_static"."""
    return "codes: " + ", ".join(f"{k} {name}" for k, name in enumerate(choices))


def coded(choices: tuple[str, ...]) -> Plausible:
    """The range of a parameter whose value is the code of one of choices."""
    return Plausible("codes", 0.0, float(len(choices) - 1))


#: Crossfall a vehicle model takes, its parameter and the road's together [1]: the
#: dissertation's range is 0-5 %; beyond 15 % the small-angle models are not credible.
MAX_ABS_CROSSFALL = 0.15


class ParameterError(ValueError):
    """A parameter set the model cannot run with; the message names the parameter."""


def range_problems(
    specs: Iterable[ParameterSpec], values: Mapping[str, float], non_negative: Iterable[str] = ()
) -> list[str]:
    """Non-finite values, non-positive ones where > 0 is required, negative ones in
    non_negative, and values beyond their plausible range: one message per parameter at fault,
    naming it."""
    problems = []
    allowed_zero = set(non_negative)
    for spec in specs:
        value = values[spec.name]
        span = spec.plausible
        if not math.isfinite(value):
            problems.append(f"parameter '{spec.name}' must be finite, got {value}")
        elif spec.must_be_positive and value <= 0.0:
            problems.append(f"parameter '{spec.name}' must be > 0 {spec.unit}, got {value}")
        elif spec.code_problem(value):
            problems.append(spec.code_problem(value))
        elif spec.name in allowed_zero and value < 0.0:
            problems.append(f"parameter '{spec.name}' must be >= 0 {spec.unit}, got {value}")
        elif span is not None and not span.low <= value <= span.high:
            problems.append(
                f"parameter '{spec.name}' = {value} {spec.unit} is outside {span.low:g} to"
                f" {span.high:g} {spec.unit}, the range the model admits for {span.kind}"
            )
    return problems
