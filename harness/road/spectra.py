"""Measured spectra of a dual-track profile: Welch PSD, cross-PSD, coherence, ISO 8608 bands.

One-sided densities in m^3 against spatial frequency in 1/m, as in Figures 2.9-2.11.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import coherence, csd, welch

#: Welch segment length [m]: 8 segments (50 % overlap: 15) over 1 km, resolution 0.006 1/m.
SEGMENT_M = 163.84


@dataclass(frozen=True)
class TrackSpectra:
    """Welch estimates of one dual-track profile."""

    n: np.ndarray  # spatial frequency [1/m]
    psd_left: np.ndarray  # [m^3]
    psd_right: np.ndarray
    csd: np.ndarray  # complex cross-spectral density [m^3]
    coherence: np.ndarray  # magnitude-squared coherence, Eq. 18 [1]

    @property
    def coherency(self) -> np.ndarray:
        """Re(G_LR) / sqrt(G_L G_R): the estimate of g = G_x / G of Eq. 16 [1]."""
        return np.real(self.csd) / np.sqrt(self.psd_left * self.psd_right)


def track_spectra(left: np.ndarray, right: np.ndarray, spacing_m: float) -> TrackSpectra:
    fs = 1.0 / spacing_m
    nperseg = min(left.size, int(round(SEGMENT_M / spacing_m)))
    options = dict(fs=fs, nperseg=nperseg, window="hann", detrend="constant")
    n, g_left = welch(left, **options)
    _, g_right = welch(right, **options)
    _, g_cross = csd(left, right, **options)
    _, gamma2 = coherence(left, right, **options)
    keep = n > 0
    return TrackSpectra(n[keep], g_left[keep], g_right[keep], g_cross[keep], gamma2[keep])


def band_centres(fraction: float = 1.0, n_lo: float = 0.011, n_hi: float = 10.0) -> np.ndarray:
    """ISO 8608 band centre frequencies 0.1 * 2^(k * fraction) within [n_lo, n_hi] [1/m]."""
    k = np.arange(
        np.ceil(np.log2(n_lo / 0.1) / fraction), np.floor(np.log2(n_hi / 0.1) / fraction) + 1
    )
    return 0.1 * 2.0 ** (k * fraction)


def band_smoothed(
    n: np.ndarray, psd: np.ndarray, fraction: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """ISO 8608 smoothing: the PSD averaged over octave (fraction 1) or 1/3-octave bands.

    Each band [n_c 2^(-f/2), n_c 2^(f/2)] takes the mean of the estimates inside it; bands
    with no estimate are dropped.
    """
    centres, values = [], []
    for centre in band_centres(fraction, n_lo=max(n[0], 1e-6), n_hi=n[-1]):
        inside = (n >= centre * 2 ** (-fraction / 2)) & (n < centre * 2 ** (fraction / 2))
        if inside.any():
            centres.append(centre)
            values.append(float(np.mean(psd[inside])))
    return np.array(centres), np.array(values)


def fitted_slope(n: np.ndarray, psd: np.ndarray, n_lo: float, n_hi: float) -> float:
    """Least-squares slope of log10 PSD against log10 n over [n_lo, n_hi] (ISO: -w)."""
    keep = (n >= n_lo) & (n <= n_hi)
    return float(np.polyfit(np.log10(n[keep]), np.log10(psd[keep]), 1)[0])
