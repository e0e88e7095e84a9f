"""The dissertation's study (section 3): the base grid and the ten parameter studies.

Overrides use the FMU's parameter names and SI units; the labels are the source's. The
aggregates are normalised by the base model's static aggregates, as the source's tables are.
"""

from __future__ import annotations

import math

from ..runs.run import RunSpec

SPEEDS_KMH = (40, 60, 80, 100, 120)
IRIS = (0.5, 1, 2, 3, 4, 5, 6, 8, 10)
CROSSFALLS_PCT = (0, 1, 2, 3, 4, 5)
STUDY_SPEED_KMH = 80
STUDY_IRIS = (0.5, 1, 2, 3, 4)
KNM_PER_DEG = 1e3 * 180.0 / math.pi  # 1 kN m/deg in N m/rad

#: study -> [(variant label, overrides)], section 3.2.
PARAMETER_STUDIES: dict[str, list[tuple[str, dict[str, float]]]] = {
    "anti_roll_bar": [
        ("3/5 kNm/deg", {"k_arb_f": 3 * KNM_PER_DEG, "k_arb_r": 5 * KNM_PER_DEG}),
        ("6/10 kNm/deg", {"k_arb_f": 6 * KNM_PER_DEG, "k_arb_r": 10 * KNM_PER_DEG}),
    ],
    "cog_height": [("1.5 m", {"h_s": 1.5}), ("2.5 m", {"h_s": 2.5})],
    "roll_centre_height": [
        ("0.4 m", {"h_rc_f": 0.4, "h_rc_r": 0.4}),
        ("0.5 m", {"h_rc_f": 0.5, "h_rc_r": 0.5}),
    ],
    "spring_stiffness": [
        ("300/600 N/mm", {"k_f": 3e5, "k_r": 6e5}),
        ("400/800 N/mm", {"k_f": 4e5, "k_r": 8e5}),
    ],
    "damping": [
        ("10/20 kNs/m", {"c_f": 1e4, "c_r": 2e4}),
        ("20/40 kNs/m", {"c_f": 2e4, "c_r": 4e4}),
    ],
    "track_width": [
        ("1.9 m", {"track_f": 1.9, "track_r": 1.9}),
        ("2.1 m", {"track_f": 2.1, "track_r": 2.1}),
    ],
    "spring_track": [
        ("1.0 m", {"spring_track_f": 1.0, "spring_track_r": 1.0}),
        ("1.4 m", {"spring_track_f": 1.4, "spring_track_r": 1.4}),
    ],
    "eccentricity": [
        ("50 mm left", {"eccentricity": 0.05}),
        ("150 mm left", {"eccentricity": 0.15}),
    ],
    "sprung_mass": [("7.5 t", {"m_s": 7500.0}), ("10 t", {"m_s": 10000.0})],
    "tyre_stiffness": [
        ("0.8 MN/m", {"k_t_f": 0.8e6, "k_t_r": 0.8e6}),
        ("1.3 MN/m", {"k_t_f": 1.3e6, "k_t_r": 1.3e6}),
    ],
}


def base_grid(seed: int, quick: bool) -> list[RunSpec]:
    speeds = (STUDY_SPEED_KMH,) if quick else SPEEDS_KMH
    iris = STUDY_IRIS if quick else IRIS
    return [
        RunSpec(speed_kmh=v, iri=i, crossfall_pct=c, seed=seed, normalisation="dissertation")
        for v in speeds
        for i in iris
        for c in CROSSFALLS_PCT
    ]


def parameter_study_grid(seed: int) -> list[RunSpec]:
    return [
        RunSpec(
            speed_kmh=STUDY_SPEED_KMH,
            iri=i,
            crossfall_pct=c,
            seed=seed,
            study=study,
            variant=label,
            overrides=tuple(sorted(overrides.items())),
            normalisation="dissertation",
        )
        for study, variants in PARAMETER_STUDIES.items()
        for label, overrides in variants
        for i in STUDY_IRIS
        for c in CROSSFALLS_PCT
    ]


def full_study(seed: int = 0, quick: bool = False) -> list[RunSpec]:
    return base_grid(seed, quick) + parameter_study_grid(seed)
