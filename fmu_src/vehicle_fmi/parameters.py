"""FMU parameters: what one is (name, default, SI unit, meaning) and the range checks all share.

Each model's parameter table (e.g. `truck9dof_lib.parameters.PARAMETERS`) is a tuple of
ParameterSpec; the FMI face registers one fixed FMI parameter per entry.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class ParameterSpec:
    """One FMU parameter: its FMI name, default, SI unit and meaning."""

    name: str
    default: float
    unit: str
    description: str
    must_be_positive: bool = False


class ParameterError(ValueError):
    """A parameter set the model cannot run with; the message names the parameter."""


def range_problems(
    specs: Iterable[ParameterSpec], values: Mapping[str, float], non_negative: Iterable[str] = ()
) -> list[str]:
    """Non-finite values, non-positive ones where > 0 is required, negative ones in
    non_negative: one message per parameter at fault, naming it."""
    problems = []
    allowed_zero = set(non_negative)
    for spec in specs:
        value = values[spec.name]
        if not math.isfinite(value):
            problems.append(f"parameter '{spec.name}' must be finite, got {value}")
        elif spec.must_be_positive and value <= 0.0:
            problems.append(f"parameter '{spec.name}' must be > 0 {spec.unit}, got {value}")
        elif spec.name in allowed_zero and value < 0.0:
            problems.append(f"parameter '{spec.name}' must be >= 0 {spec.unit}, got {value}")
    return problems
