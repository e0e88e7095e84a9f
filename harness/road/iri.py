"""International Roughness Index of a sampled profile, and the IRI a PSD should produce.

`iri()` is the standard algorithm (Sayers 1995; ASTM E1926): 250 mm moving average as a slope,
golden-car initialisation with the slope over the first 11 m, exact state transition per
sample. `expected_iri()` is its analytic counterpart for a Gaussian profile of given PSD; it is
what calibrates the generator to a design IRI.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter, ss2tf

from . import golden_car as gc


def iri(heights_m: np.ndarray, spacing_m: float) -> float:
    """IRI [m/km] of a profile sampled every spacing_m (at most the 250 mm moving average)."""
    heights = np.asarray(heights_m, dtype=float)
    if not 0.0 < spacing_m <= gc.MOVING_AVERAGE_M:
        raise ValueError(f"IRI needs a sample spacing in (0, 0.25] m, got {spacing_m}")
    base = max(1, int(round(gc.MOVING_AVERAGE_M / spacing_m)))
    init = max(1, int(round(gc.INIT_LENGTH_M / spacing_m)))
    if heights.size <= max(base, init) + 1:
        raise ValueError(
            f"profile of {heights.size} samples is shorter than the golden car's 11 m set-up"
        )
    slope = (heights[base:] - heights[:-base]) / (base * spacing_m)
    start_slope = (heights[init] - heights[0]) / (init * spacing_m)
    return 1000.0 * float(np.mean(np.abs(_relative_slope(slope, start_slope, spacing_m))))


def _relative_slope(slope: np.ndarray, start_slope: float, spacing_m: float) -> np.ndarray:
    """z_s - z_u after each sample: x_(i+1) = ST x_i + PR u_i, y = x_1 - x_3."""
    st, pr = gc.transition(spacing_m)
    c = np.array([1.0, 0.0, -1.0, 0.0])
    b, a = ss2tf(st, pr.reshape(4, 1), c.reshape(1, 4), np.zeros((1, 1)))
    forced = lfilter(b[0], a, np.append(slope, 0.0))[1:]
    # Free response from the initial state, through the eigenvalues of ST.
    x0 = np.array([start_slope, 0.0, start_slope, 0.0])
    eigenvalues, vectors = np.linalg.eig(st)
    weights = (c @ vectors) * np.linalg.solve(vectors, x0)
    steps = np.arange(1, slope.size + 1)
    free = np.real(np.exp(np.outer(steps, np.log(eigenvalues.astype(complex)))) @ weights)
    return forced + free


def iri_direct(heights_m: np.ndarray, spacing_m: float) -> float:
    """The same algorithm as a plain loop (reference for tests and for the curious)."""
    heights = np.asarray(heights_m, dtype=float)
    base = max(1, int(round(gc.MOVING_AVERAGE_M / spacing_m)))
    init = max(1, int(round(gc.INIT_LENGTH_M / spacing_m)))
    st, pr = gc.transition(spacing_m)
    y0 = (heights[init] - heights[0]) / (init * spacing_m)
    x = np.array([y0, 0.0, y0, 0.0])
    total, count = 0.0, 0
    for i in range(heights.size - base):
        slope = (heights[i + base] - heights[i]) / (base * spacing_m)
        x = st @ x + pr * slope
        total += abs(x[0] - x[2])
        count += 1
    return 1000.0 * total / count


def expected_iri(g_n0: float, n: np.ndarray, psd, moving_average: bool = True) -> float:
    """Mean IRI [m/km] of a Gaussian profile with PSD psd(n, g_n0) on the frequency grid n.

    IRI = 1000 sqrt(2/pi) sigma, with sigma^2 the variance of the golden car's relative slope:
    the integral of G(n) |H(n)|^2 (times the moving average's gain^2 when it is applied).
    """
    n = np.asarray(n, dtype=float)
    gain = gc.relative_velocity_response(n) ** 2
    if moving_average:
        gain = gain * gc.moving_average_gain(n) ** 2
    variance = np.trapezoid(psd(n, g_n0) * gain, n)
    return 1000.0 * np.sqrt(2.0 / np.pi * variance)
