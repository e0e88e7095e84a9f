"""ISO 8608 displacement PSD, its relation to IRI, and the isotropic left/right coherence.

Source section 2.1: Eqs. 6, 7, 14 and 16. Spatial frequency n in cycles/m, PSD in m^3.
"""

from __future__ import annotations

import numpy as np
from scipy.special import k1

N0 = 0.1  # reference spatial frequency [1/m]
WAVINESS = 2.0  # w of Eq. 6; the isotropic coherence below holds for w = 2 only
EQ7_COEFFICIENT = 2.21  # a of Eq. 7 [m/km per sqrt(1e-6 m^3)/4]


def iso8608_psd(n: np.ndarray, g_n0: float, n_plateau: float = 0.0) -> np.ndarray:
    """G(n) = G(n0) (n/n0)^-w, held constant below n_plateau (Eq. 14) [m^3]."""
    n = np.maximum(np.asarray(n, dtype=float), n_plateau)
    return g_n0 * (n / N0) ** -WAVINESS


def g_n0_from_iri_source(iri_m_per_km: float) -> float:
    """Eq. 7 inverted: G(n0) = 16 (IRI / 2.21)^2 x 1e-6 m^3 (no moving average considered)."""
    return 16.0 * (iri_m_per_km / EQ7_COEFFICIENT) ** 2 * 1e-6


def isotropic_coherency(n: np.ndarray, track_spacing_m: float, cutoff_per_m: float) -> np.ndarray:
    """g(n) = G_x(n)/G(n) = x K1(x), x = 2 pi n B, for w = 2; zero above the cut-off (Eq. 16).

    The source cuts the cross-spectrum off at 0.5 1/m, where g has fallen to about 0.006.
    """
    n = np.asarray(n, dtype=float)
    x = 2.0 * np.pi * n * track_spacing_m
    with np.errstate(invalid="ignore"):
        g = np.where(x > 0, x * k1(np.where(x > 0, x, 1.0)), 1.0)
    return np.where(n <= cutoff_per_m, g, 0.0)
