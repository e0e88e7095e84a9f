"""The grid a comparison runs: the dissertation's base grid at 80 km/h over three road seeds,
and a slice over speed, so that the report can say how the gaps move with speed too."""

from __future__ import annotations

import json
from collections.abc import Sequence

from ..runs.run import RunSpec
from ..study.design import CROSSFALLS_PCT, SPEEDS_KMH, STUDY_IRIS, STUDY_SPEED_KMH

DEFAULT_SEEDS = (0, 1, 2)
#: The speed slice of the default grid: every other speed of the study at IRI 2.
SLICE_IRI = 2.0
SLICE_CROSSFALLS_PCT = (0, 2, 5)


def default_grid() -> dict[str, tuple[float, ...]]:
    """Speeds, IRIs, crossfalls and seeds of the base part of the default grid."""
    return {
        "speeds": (STUDY_SPEED_KMH,),
        "iris": STUDY_IRIS,
        "crossfalls": CROSSFALLS_PCT,
        "seeds": DEFAULT_SEEDS,
    }


def compare_specs(
    speeds: Sequence[float],
    iris: Sequence[float],
    crossfalls: Sequence[float],
    seeds: Sequence[int],
    overrides: dict[str, float],
    relation: str,
    length_m: float,
    speed_slice: bool,
    geometry: tuple[str, str] = ("", ""),
) -> list[RunSpec]:
    """Every run of one vehicle: the cartesian grid, plus the speed slice if asked for;
    geometry is a geometry CSV every run takes, and its sha256 (cli_common.stored_geometry)."""
    cells = {(v, i, c) for v in speeds for i in iris for c in crossfalls}
    if speed_slice:
        others = [v for v in SPEEDS_KMH if v not in speeds]
        cells |= {(v, SLICE_IRI, c) for v in others for c in SLICE_CROSSFALLS_PCT}
    variant = json.dumps(overrides, sort_keys=True) if overrides else "base"
    return [
        RunSpec(
            speed_kmh=v,
            iri=i,
            crossfall_pct=c,
            seed=s,
            study="compare",
            variant=variant,
            overrides=tuple(sorted(overrides.items())),
            relation=relation,
            length_m=length_m,
            geometry_file=geometry[0],
            geometry_sha256=geometry[1],
        )
        for v, i, c in sorted(cells)
        for s in seeds
    ]
