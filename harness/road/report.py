"""The road-profile report: Table 2.1 (design against golden-car IRI) and the spectra figures."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..atomic_file import write_atomically
from ..markdown import markdown_table
from .generator import RoadSpec, generate
from .iri import iri
from .plots import plot_profile, plot_spectra
from .spectra import track_spectra

TABLE_2_1_IRIS = (0.5, 1, 2, 3, 4, 5, 6, 8, 10)


def table_2_1(seed: int = 0, relation: str = "source") -> pd.DataFrame:
    """Design IRI against the IRI the golden car measures on each track (source Table 2.1)."""
    rows = []
    for design in TABLE_2_1_IRIS:
        profile = generate(RoadSpec(iri=design, seed=seed, relation=relation))
        _, left, right = profile.test_section()
        measured_left, measured_right = iri(left, profile.spacing_m), iri(right, profile.spacing_m)
        rows.append(
            {
                "design_iri": design,
                "left_iri": round(measured_left, 3),
                "left_diff_pct": round(100 * (measured_left / design - 1), 1),
                "right_iri": round(measured_right, 3),
                "right_diff_pct": round(100 * (measured_right / design - 1), 1),
            }
        )
    return pd.DataFrame(rows)


def write_road_report(out: Path, seed: int = 0, design_iri: float = 2.0) -> list[Path]:
    """Write Table 2.1 (both relations) and the profile and spectra figures into out/."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for relation in ("source", "calibrated"):
        table = table_2_1(seed, relation)
        stem = out / f"table_2_1_{relation}"
        write_atomically(stem.with_suffix(".csv"), table.to_csv(index=False))
        write_atomically(
            stem.with_suffix(".md"),
            f"# Table 2.1 ({relation} IRI relation, seed {seed})\n\n" + markdown_table(table),
        )
        written += [stem.with_suffix(".csv"), stem.with_suffix(".md")]
    spec = RoadSpec(iri=design_iri, seed=seed)
    profile = generate(spec)
    written.append(plot_profile(profile, out / "road_profile.png"))
    _, left, right = profile.test_section()
    spectra = track_spectra(left, right, profile.spacing_m)
    written.append(
        plot_spectra(
            spectra,
            profile.metadata["g_n0"],
            spec.track_spacing_m,
            spec.coherence_cutoff_per_m,
            out / "road_spectra.png",
        )
    )
    return written
