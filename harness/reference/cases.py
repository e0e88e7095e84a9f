"""The reference cases: the operating conditions of Tables D.1-D.8 and Fig. D.17.

Each case fixes its road (seed, Eq. 7 relation as in the dissertation), speed and parameters.
`published` names the column of the Appendix D tables the case corresponds to.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..study.design import KNM_PER_DEG

ROAD_SPACING_M = 0.02  # input sample spacing of the stored traces [m]
SECTION_M = 1000.0
LEAD_IN_M = 50.0
RECORD_EVERY_S = 0.005
#: Anti-roll bars of the "with stabilizers" cases: the parameter study's 3/5 kN m/deg.
STABILISERS = {"k_arb_f": 3 * KNM_PER_DEG, "k_arb_r": 5 * KNM_PER_DEG}


@dataclass(frozen=True)
class Case:
    name: str
    speed_kmh: float
    iri: float
    crossfall_pct: float = 0.0
    overrides: dict = field(default_factory=dict)
    published: str = ""  # Appendix D column, "" for Fig. D.17
    tables: tuple[str, ...] = ()
    seed: int = 0

    def parameters(self) -> dict[str, float]:
        return {
            "speed": self.speed_kmh / 3.6,
            "crossfall": self.crossfall_pct / 100.0,
            **self.overrides,
        }


FLAT = ("D.1", "D.2", "D.3", "D.4")
CROSSFALL = ("D.5", "D.6", "D.7", "D.8")
CASES = (
    Case("flat_iri2_80kmh", 80, 2, published="2 IRI & 80 km/h", tables=FLAT),
    Case("flat_iri10_80kmh", 80, 10, published="10 IRI & 80 kmh", tables=FLAT),
    Case("flat_iri2_40kmh", 40, 2, published="2 IRI & 40 km/h", tables=FLAT),
    Case("flat_iri10_40kmh", 40, 10, published="10 IRI & 40 km/h", tables=FLAT),
    Case("flat_iri2_120kmh", 120, 2, published="2 IRI & 120 km/h", tables=FLAT),
    Case("flat_iri10_120kmh", 120, 10, published="10 IRI & 120 km/h", tables=FLAT),
    Case("cf2_iri2_80kmh", 80, 2, 2, published="2 IRI & 80 km/h 2% CF", tables=CROSSFALL),
    Case("cf5_iri2_80kmh", 80, 2, 5, published="2 IRI & 80 km/h 5% CF", tables=CROSSFALL),
    Case("cf5_iri10_80kmh", 80, 10, 5, published="10 IRI & 80 km/h 5% CF", tables=CROSSFALL),
    Case(
        "cf5_iri10_80kmh_arb",
        80,
        10,
        5,
        STABILISERS,
        published="10 IRI & 80 km/h 5% CF with stabilizers",
        tables=CROSSFALL,
    ),
    Case(
        "cf5_iri10_40kmh_arb",
        40,
        10,
        5,
        STABILISERS,
        published="10 IRI & 40 km/h 5% CF with stabilizers",
        tables=CROSSFALL,
    ),
    Case("cf5_iri2_80kmh_ecc300", 80, 2, 5, {"eccentricity": 0.3}),
)


# ----- the tractor-semitrailer --------------------------------------------------------------------
#: Its test section: half the truck's, which halves the stored traces (the models meet the same
#: road, so the comparison needs no longer statistics); the lead-in is the truck's.
SEMITRAILER_SECTION_M = 500.0
#: Cases of TractorSemitrailer (fmu_src/multiaxle_lib/vehicles/tractor_semitrailer.toml). No
#: published cells exist for it: `tables` only sorts its metrics into the Table D layout.
SEMITRAILER_CASES = (
    Case("flat_iri2_80kmh", 80, 2, tables=FLAT),
    Case("cf5_iri2_80kmh", 80, 2, 5, tables=CROSSFALL),
    Case("flat_iri10_80kmh", 80, 10, tables=FLAT),
    Case("flat_iri2_40kmh", 40, 2, tables=FLAT),
    Case("flat_iri2_120kmh", 120, 2, tables=FLAT),
)
