"""The grid a comparison runs: the operating points that decide Future Work 5's answer.

A cell is (variant, speed, IRI, crossfall); a variant is a set-up of the vehicle (Table C.1's,
a soft or stiff suspension, a low or high CoG), set on every model. The default design spans
speed 40-120 km/h, IRI 0.5-8 m/km, crossfall 0-5 %, the three suspensions and three CoG
heights without running their whole product (which would take hours): a base plane at 80 km/h
over every IRI and crossfall, a speed slice at IRI 2 (and at 120 km/h on the roughest road), and
each other set-up at 80 km/h on a smooth and on the roughest road, at every crossfall. Each cell
runs on DEFAULT_SEEDS road seeds, the same roads for every model (paired: table.py).

Given --speeds, --iris or --crossfalls, the grid is instead their product (the others at the
default's base levels) for each chosen variant (Table C.1's set-up alone unless --variants says
otherwise).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

from ..runs.run import RunSpec
from ..study.design import CROSSFALLS_PCT, STUDY_SPEED_KMH

#: Ten road seeds: the paired intervals of table.py have 9 degrees of freedom.
DEFAULT_SEEDS = tuple(range(10))
QUICK_SEEDS = tuple(range(5))
#: The set-ups of the vehicle the grid spans (FMU parameters, SI): Table C.1's, its springs
#: halved and doubled (k_f/k_r 100/200 and 400/800 kN/m), its sprung CoG at 1.5 and 2.5 m.
VARIANTS: dict[str, dict[str, float]] = {
    "base": {},
    "soft": {"k_f": 1.0e5, "k_r": 2.0e5},
    "stiff": {"k_f": 4.0e5, "k_r": 8.0e5},
    "h_s 1.5 m": {"h_s": 1.5},
    "h_s 2.5 m": {"h_s": 2.5},
}
BASE_IRIS = (0.5, 2.0, 4.0, 8.0)
SLICE_IRI = 2.0
ROUGH_IRI = 8.0
SLICE_SPEEDS_KMH = (40.0, 60.0, 100.0, 120.0)


@dataclass(frozen=True)
class Cell:
    variant: str
    speed_kmh: float
    iri: float
    crossfall_pct: float


def default_cells(variants: Sequence[str] = tuple(VARIANTS), quick: bool = False) -> list[Cell]:
    """The default design (module docstring); quick: fewer levels of each block (make run)."""
    crossfalls = (0.0, 5.0) if quick else tuple(float(c) for c in (0, 2, 5))
    base_iris = (SLICE_IRI, ROUGH_IRI) if quick else BASE_IRIS
    speeds = (40.0, 120.0) if quick else SLICE_SPEEDS_KMH
    others = ("soft", "stiff", "h_s 2.5 m") if quick else tuple(v for v in VARIANTS if v != "base")
    cells = []
    if "base" in variants:
        cells += [Cell("base", STUDY_SPEED_KMH, i, c) for i in base_iris for c in crossfalls]
        cells += [Cell("base", v, SLICE_IRI, c) for v in speeds for c in crossfalls]
        cells += [Cell("base", speeds[-1], ROUGH_IRI, c) for c in crossfalls]
    for variant in (v for v in others if v in variants):
        iris = (SLICE_IRI,) if quick else (SLICE_IRI, ROUGH_IRI)
        cells += [Cell(variant, STUDY_SPEED_KMH, i, c) for i in iris for c in crossfalls]
    return cells


def product_cells(
    variants: Sequence[str],
    speeds: Sequence[float],
    iris: Sequence[float],
    crossfalls: Sequence[float],
) -> list[Cell]:
    return [Cell(n, v, i, c) for n in variants for v in speeds for i in iris for c in crossfalls]


#: The levels of a product grid that an option leaves out.
PRODUCT_DEFAULTS = {"speeds": (STUDY_SPEED_KMH,), "iris": BASE_IRIS, "crossfalls": CROSSFALLS_PCT}


def compare_specs(
    cells: Sequence[Cell],
    seeds: Sequence[int],
    overrides: dict[str, float],
    relation: str,
    length_m: float,
    geometry: tuple[str, str] = ("", ""),
) -> list[RunSpec]:
    """Every run of one model before its own settings: each cell on each seed, the variant's
    parameters and the --set overrides (which win) on top; geometry is a geometry CSV every
    run takes, and its sha256 (cli_common.stored_geometry)."""
    specs = []
    for cell in sorted(
        set(cells),
        key=lambda c: (list(VARIANTS).index(c.variant), c.speed_kmh, c.iri, c.crossfall_pct),
    ):
        parameters = {**VARIANTS[cell.variant], **overrides}
        for seed in seeds:
            specs.append(
                RunSpec(
                    speed_kmh=cell.speed_kmh,
                    iri=cell.iri,
                    crossfall_pct=cell.crossfall_pct,
                    seed=seed,
                    study="compare",
                    variant=cell.variant,
                    overrides=tuple(sorted(parameters.items())),
                    relation=relation,
                    length_m=length_m,
                    geometry_file=geometry[0],
                    geometry_sha256=geometry[1],
                )
            )
    return specs


def describe_grid(cells: Sequence[Cell], seeds: Sequence[int]) -> str:
    """One sentence: the grid's levels, for the report."""
    speeds = sorted({c.speed_kmh for c in cells})
    iris = sorted({c.iri for c in cells})
    crossfalls = sorted({c.crossfall_pct for c in cells})
    variants = list(dict.fromkeys(c.variant for c in cells))
    spans = ", ".join(
        f"{name} {json.dumps(VARIANTS[name], sort_keys=True)}" if VARIANTS[name] else name
        for name in variants
    )
    return (
        f"{len(set(cells))} cells on {len(seeds)} road seed{'s' if len(seeds) > 1 else ''}: speeds"
        f" {', '.join(f'{v:g}' for v in speeds)} km/h, IRI {', '.join(f'{i:g}' for i in iris)}"
        f" m/km, crossfall {', '.join(f'{c:g}' for c in crossfalls)} %, set-ups {spans}"
    )
