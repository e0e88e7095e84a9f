"""International Roughness Index of a sampled profile, and the IRI a PSD should produce.

`iri()` is the standard algorithm (Sayers 1995; ASTM E1926): 250 mm moving average as a slope,
golden-car initialisation with the slope over the first 11 m, exact state transition per
sample. `expected_iri()` is its analytic counterpart for a Gaussian profile of given PSD; it is
what calibrates the generator to a design IRI.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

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
    """z_s' - z_u' after each sample: x_(i+1) = ST x_i + PR u_i from x_0, y = x_1 - x_3.

    The recursion itself, in the eigenvector coordinates of ST, where it falls apart into
    first-order recursions z_(i+1) = lam z_i + beta u_i (two conjugate pairs: one of each is run,
    y takes twice its real part). Each is as well conditioned as the golden car itself; a 4th-order
    transfer function (ss2tf) with poles this close to 1 is not, and gave a ramp, whose response
    is zero by construction, an IRI of 1.8e-6 m/km depending on the platform's arithmetic."""
    st, pr = gc.transition(spacing_m)
    eigenvalues, vectors = np.linalg.eig(st)
    x0 = np.array([start_slope, 0.0, start_slope, 0.0])
    modal_start, modal_input = np.linalg.solve(vectors, np.stack([x0, pr], axis=1)).T
    output_weights = vectors[0] - vectors[2]
    relative = np.zeros(slope.size)
    for k, lam in enumerate(eigenvalues):
        if lam.imag < 0:  # the conjugate of a mode already run
            continue
        state = lfilter([modal_input[k]], [1.0, -lam], slope, zi=[lam * modal_start[k]])[0]
        relative += (2.0 if lam.imag > 0 else 1.0) * np.real(output_weights[k] * state)
    return relative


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
