"""Dual-track ISO 8608 road profiles by sinusoidal superposition (source section 2.1).

Left track, Eqs. 8-9: Z(x) = sum A_i cos(2 pi n_i x + phi_i), A_i = sqrt(2 G(n_i) dn), n from
0.01 to 10 1/m in steps of 0.001. Right track, Eq. 17, with the isotropic coherency
g = G_x/G = x K1(x) (cut off at 0.5 1/m):

    Z_R(x) = sum A_i [ g_i cos(2 pi n_i x + phi_i) + sqrt(1 - g_i^2) cos(2 pi n_i x + theta_i) ].

Eq. 17 writes the coherent power as "G_x"; taken literally that gives a cross-spectrum of
G sqrt(g) instead of G_x. The form above (coherent power g^2 G) gives PSD G on both tracks and
cross-spectrum exactly G_x, which is what the isotropic model asks for (docs/roads.md).

On a uniform grid the sum is one inverse FFT (../shared/notes/road-notes.md): with
x_k = k dx and N = 1/(dn dx), sum_i c_i exp(j 2 pi n_i x_k) = exp(j 2 pi n_a x_k) N ifft(c)[k].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .iri import expected_iri
from .limits import MAX_IRI_M_PER_KM, MAX_SAMPLES, MIN_IRI_M_PER_KM
from .spectrum import g_n0_from_iri_source, iso8608_psd, isotropic_coherency

N_MIN, N_MAX, DN = 0.01, 10.0, 0.001  # [1/m], source section 2.1.2
LEAD_IN_M = 50.0
RELATIONS = ("calibrated", "source")


def iri_problem(iri: float) -> str | None:
    """Why the generator makes no road of this design IRI [m/km], or None."""
    if math.isfinite(iri) and MIN_IRI_M_PER_KM <= iri <= MAX_IRI_M_PER_KM:
        return None
    return f"must be within {MIN_IRI_M_PER_KM:g}..{MAX_IRI_M_PER_KM:g} m/km, got {iri:g}"


class RoadSpecError(ValueError):
    """A road request that cannot be met; the message says which argument and why."""


@dataclass(frozen=True)
class RoadSpec:
    """What to generate. Defaults are the source's: 1 km, 10 mm, 2 m track spacing."""

    iri: float  # design IRI [m/km]
    seed: int = 0
    length_m: float = 1000.0
    spacing_m: float = 0.01
    track_spacing_m: float = 2.0
    coherence_cutoff_per_m: float = 0.5
    lead_in_m: float = LEAD_IN_M
    relation: str = "calibrated"  # or "source": Eq. 7 as the dissertation used it
    run_out_m: float = 0.0  # road past the test section (periodic continuation) [m]

    def check(self) -> None:
        if problem := iri_problem(self.iri):
            raise RoadSpecError(f"IRI {problem}")
        if not (math.isfinite(self.length_m) and self.length_m > 0):
            raise RoadSpecError(f"length must be > 0 m, got {self.length_m}")
        if not (math.isfinite(self.spacing_m) and 0 < self.spacing_m <= 1 / (2 * N_MAX)):
            raise RoadSpecError(
                f"spacing must be in (0, {1 / (2 * N_MAX)}] m to resolve {N_MAX} 1/m,"
                f" got {self.spacing_m}"
            )
        steps = self.length_m / self.spacing_m
        if steps > MAX_SAMPLES:
            raise RoadSpecError(
                f"a road of {steps:.3g} samples (length {self.length_m:g} m / spacing"
                f" {self.spacing_m:g} m) is beyond the {MAX_SAMPLES:.0e} the generator holds in"
                " memory (100 km at 0.01 m takes 2 GB); generate shorter sections with other seeds"
            )
        if abs(steps - round(steps)) > 1e-6:
            raise RoadSpecError(
                f"spacing {self.spacing_m} m does not divide the length {self.length_m} m"
            )
        fft_size = 1.0 / (self.frequency_step * self.spacing_m)
        if abs(fft_size - round(fft_size)) > 1e-6:
            raise RoadSpecError(
                f"spacing {self.spacing_m} m does not fit the frequency grid: 1/(dn dx) ="
                f" {fft_size:.6g} must be a whole number (dn = {self.frequency_step} 1/m)"
            )
        lead = self.lead_in_m / self.spacing_m
        if self.lead_in_m < 0 or abs(lead - round(lead)) > 1e-6:
            raise RoadSpecError(f"lead-in {self.lead_in_m} m must be >= 0 and fit the spacing")
        run_out = self.run_out_m / self.spacing_m
        if self.run_out_m < 0 or abs(run_out - round(run_out)) > 1e-6:
            raise RoadSpecError(f"run-out {self.run_out_m} m must be >= 0 and fit the spacing")
        if not self.track_spacing_m > 0:
            raise RoadSpecError(f"track spacing must be > 0 m, got {self.track_spacing_m}")
        if self.relation not in RELATIONS:
            raise RoadSpecError(f"relation must be one of {RELATIONS}, got {self.relation!r}")

    @property
    def frequency_step(self) -> float:
        """0.001 1/m, or finer for sections over 1 km so the profile does not repeat [1/m]."""
        return min(DN, 1.0 / self.length_m)

    def frequencies(self) -> np.ndarray:
        count = int(round((N_MAX - N_MIN) / self.frequency_step)) + 1
        return N_MIN + self.frequency_step * np.arange(count)


@dataclass
class RoadProfile:
    """A dual-track profile: x [m] (x < 0 is the lead-in), left and right heights [m]."""

    x: np.ndarray
    left: np.ndarray
    right: np.ndarray
    metadata: dict = field(default_factory=dict)

    @property
    def spacing_m(self) -> float:
        return float(self.x[1] - self.x[0])

    def test_section(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, left, right) without the lead-in and the run-out."""
        end = self.metadata.get("length_m", np.inf)
        keep = (self.x >= -1e-9) & (self.x <= end + 1e-9)
        return self.x[keep], self.left[keep], self.right[keep]


def g_n0_for(spec: RoadSpec) -> float:
    """G(n0) [m^3] for the design IRI, by the chosen relation.

    "source": Eq. 7, which ignores the golden car's 250 mm moving average, so the profile
    measures about 1.7 % below the design IRI (the source's Table 2.1). "calibrated": the
    golden car's analytic mean response on this frequency grid, moving average included, so
    the profile measures the design IRI on average over seeds.
    """
    g_source = g_n0_from_iri_source(spec.iri)
    if spec.relation == "source":
        return g_source
    produced = expected_iri(g_source, spec.frequencies(), iso8608_psd)
    return g_source * (spec.iri / produced) ** 2


def generate(spec: RoadSpec) -> RoadProfile:
    """The dual-track profile of spec; bit-identical for the same spec on any run."""
    spec.check()
    n = spec.frequencies()
    g_n0 = g_n0_for(spec)
    amplitude = np.sqrt(2.0 * iso8608_psd(n, g_n0) * spec.frequency_step)
    coherency = isotropic_coherency(n, spec.track_spacing_m, spec.coherence_cutoff_per_m)
    rng = np.random.default_rng(spec.seed)
    phi = rng.uniform(0.0, 2.0 * np.pi, n.size)
    theta = rng.uniform(0.0, 2.0 * np.pi, n.size)
    left_coefficients = amplitude * np.exp(1j * phi)
    right_coefficients = amplitude * (
        coherency * np.exp(1j * phi) + np.sqrt(1.0 - coherency**2) * np.exp(1j * theta)
    )
    points = int(round((spec.length_m + spec.run_out_m) / spec.spacing_m)) + 1
    x = spec.spacing_m * np.arange(points)
    left = superpose(left_coefficients, n[0], spec.frequency_step, spec.spacing_m, points)
    right = superpose(right_coefficients, n[0], spec.frequency_step, spec.spacing_m, points)
    lead = int(round(spec.lead_in_m / spec.spacing_m))
    ramp = np.arange(lead) / lead if lead else np.empty(0)
    metadata = {
        "source": "generated",
        "iri_design": spec.iri,
        "seed": spec.seed,
        "relation": spec.relation,
        "g_n0": g_n0,
        "length_m": spec.length_m,
        "spacing_m": spec.spacing_m,
        "track_spacing_m": spec.track_spacing_m,
        "coherence_cutoff_per_m": spec.coherence_cutoff_per_m,
        "lead_in_m": spec.lead_in_m,
        "run_out_m": spec.run_out_m,
    }
    return RoadProfile(
        x=np.concatenate([spec.spacing_m * (np.arange(lead) - lead), x]),
        left=np.concatenate([ramp * left[0] + 0.0, left]),  # + 0.0: no "-0" in files
        right=np.concatenate([ramp * right[0] + 0.0, right]),
        metadata=metadata,
    )


def superpose(
    coefficients: np.ndarray, n_start: float, dn: float, dx: float, points: int
) -> np.ndarray:
    """Re sum_i c_i exp(j 2 pi (n_start + i dn) k dx) for k < points, by one inverse FFT."""
    fft_size = int(round(1.0 / (dn * dx)))
    if coefficients.size > fft_size:
        raise RoadSpecError("frequency grid longer than the FFT: spacing too coarse")
    series = np.fft.ifft(coefficients, n=fft_size) * fft_size
    k = np.arange(points)
    periodic = series[k % fft_size]
    return np.real(np.exp(2j * np.pi * n_start * dx * k) * periodic)


def superpose_direct(
    coefficients: np.ndarray, frequencies: np.ndarray, x: np.ndarray
) -> np.ndarray:
    """The same sum as a plain double loop over frequencies (the slow, obvious reference)."""
    out = np.zeros(x.size)
    for c, n in zip(coefficients, frequencies):
        out += np.abs(c) * np.cos(2 * np.pi * n * x + np.angle(c))
    return out
