"""Figures of road profiles and their spectra, in the manner of the source's Figures 2.8-2.11."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..atomic_file import save_figure_atomically  # noqa: E402
from .generator import N_MAX, N_MIN, RoadProfile  # noqa: E402
from .spectra import TrackSpectra, band_smoothed  # noqa: E402
from .spectrum import iso8608_psd, isotropic_coherency  # noqa: E402


def plot_profile(profile: RoadProfile, path: Path) -> Path:
    """Both tracks over the whole road and over its first 20 m (Figure 2.8)."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6))
    for ax, window in zip(axes, (None, (0.0, 20.0))):
        keep = (
            slice(None) if window is None else (profile.x >= window[0]) & (profile.x <= window[1])
        )
        ax.plot(profile.x[keep], 1000 * profile.left[keep], lw=0.7, label="left")
        ax.plot(profile.x[keep], 1000 * profile.right[keep], lw=0.7, label="right")
        ax.set_xlabel("distance x [m] (x < 0: lead-in)")
        ax.set_ylabel("height [mm]")
        ax.grid(alpha=0.3)
    meta = profile.metadata
    title = f"IRI {meta.get('iri_design', '?')} m/km, seed {meta.get('seed', '?')}"
    axes[0].set_title(title if meta.get("source") == "generated" else str(meta.get("source")))
    axes[0].legend()
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=120)
    plt.close(fig)
    return path


def plot_spectra(
    spectra: TrackSpectra,
    g_n0: float,
    track_spacing_m: float,
    cutoff_per_m: float,
    path: Path,
    band_fraction: float = 1.0,
) -> Path:
    """PSD and cross-PSD (Fig. 2.9), band-smoothed PSD (Fig. 2.10), coherence (Fig. 2.11).

    Only the generator's band 0.01-10 1/m is shown: outside it the estimates are leakage.
    """
    band = (spectra.n >= N_MIN) & (spectra.n <= N_MAX)
    n = spectra.n[band]
    spectra = TrackSpectra(
        n,
        spectra.psd_left[band],
        spectra.psd_right[band],
        spectra.csd[band],
        spectra.coherence[band],
    )
    design = iso8608_psd(n, g_n0)
    coherency = isotropic_coherency(n, track_spacing_m, cutoff_per_m)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    ax = axes[0]
    ax.loglog(n, spectra.psd_left, lw=0.6, label="left")
    ax.loglog(n, spectra.psd_right, lw=0.6, label="right")
    ax.loglog(n, np.abs(spectra.csd), lw=0.6, label="|cross-PSD|")
    ax.loglog(n, design, "k--", label="design G(n)")
    ax.loglog(n, design * coherency, "k:", label="design G_x(n)")
    ax.set_ylim(design.min() / 100, design.max() * 10)
    ax.set_title("Welch PSD")
    ax = axes[1]
    for label, psd in (("left", spectra.psd_left), ("right", spectra.psd_right)):
        centres, values = band_smoothed(n, psd, band_fraction)
        ax.loglog(centres, values, "o-", ms=4, label=label)
    ax.loglog(n, design, "k--", label="design")
    ax.set_ylim(design.min() / 10, design.max() * 10)
    bands = "octave" if band_fraction == 1 else f"1/{round(1 / band_fraction)} octave"
    ax.set_title(f"ISO 8608 smoothed ({bands} bands)")
    ax = axes[2]
    ax.semilogx(n, spectra.coherency, lw=0.8, label="measured Re(G_LR)/G")
    ax.semilogx(n, spectra.coherence, lw=0.8, label="measured coherence, Eq. 18")
    ax.semilogx(n, coherency, "k--", label="design g = x K1(x)")
    ax.semilogx(n, coherency**2, "k:", label="design g^2")
    ax.axvline(0.2, color="grey", lw=0.6)
    ax.set_ylim(-0.2, 1.05)
    ax.set_title("left/right coherence (Welch valid below ~0.2 1/m)")
    for ax in axes:
        ax.set_xlabel("spatial frequency n [1/m]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("PSD [m^3]")
    fig.tight_layout()
    save_figure_atomically(fig, path, dpi=120)
    plt.close(fig)
    return path
