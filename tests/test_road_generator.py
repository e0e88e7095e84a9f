"""The ISO 8608 dual-track generator against its definition, its spectra and its IRI."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from harness.road.generator import RoadSpec, RoadSpecError, generate, superpose_direct
from harness.road.iri import expected_iri, iri
from harness.road.spectra import band_smoothed, fitted_slope, track_spectra
from harness.road.spectrum import g_n0_from_iri_source, iso8608_psd, isotropic_coherency

SEEDS = range(5)


@pytest.fixture(scope="module")
def roads():
    return {seed: generate(RoadSpec(iri=2.0, seed=seed)) for seed in SEEDS}


def test_same_seed_is_bit_identical_across_processes(roads):
    code = (
        "from harness.road.generator import RoadSpec, generate; import hashlib;"
        "p = generate(RoadSpec(iri=2.0, seed=3));"
        "print(hashlib.sha256(p.left.tobytes() + p.right.tobytes()).hexdigest())"
    )
    from conftest import ROOT

    other = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    ).stdout.strip()
    import hashlib

    here = hashlib.sha256(roads[3].left.tobytes() + roads[3].right.tobytes()).hexdigest()
    assert other == here
    assert not np.array_equal(roads[3].left, roads[4].left)


def test_fft_equals_the_direct_sum_of_cosines():
    """Eqs. 8 and 17 summed term by term at 400 stations spread over the kilometre."""
    spec = RoadSpec(iri=3.0, seed=11)
    profile = generate(spec)
    n = spec.frequencies()
    g = iso8608_psd(n, profile.metadata["g_n0"])
    amplitude = np.sqrt(2 * g * spec.frequency_step)
    rng = np.random.default_rng(11)
    phi, theta = rng.uniform(0, 2 * np.pi, n.size), rng.uniform(0, 2 * np.pi, n.size)
    coherency = isotropic_coherency(n, 2.0, 0.5)
    index = np.linspace(0, 100000, 400).astype(int)
    x0, left, right = profile.test_section()
    x = x0[index]
    direct_left = superpose_direct(amplitude * np.exp(1j * phi), n, x)
    direct_right = superpose_direct(
        amplitude * coherency * np.exp(1j * phi), n, x
    ) + superpose_direct(amplitude * np.sqrt(1 - coherency**2) * np.exp(1j * theta), n, x)
    scale = np.max(np.abs(direct_left))
    assert np.max(np.abs(left[index] - direct_left)) < 1e-9 * scale
    assert np.max(np.abs(right[index] - direct_right)) < 1e-9 * scale


def test_lead_in_ramps_from_zero_over_50_m(roads):
    p = roads[0]
    lead = p.x < 0
    assert np.count_nonzero(lead) == 5000 and p.x[0] == pytest.approx(-50.0)
    assert p.left[0] == 0.0 and p.right[0] == 0.0
    x, left, _ = p.test_section()
    assert x[0] == 0.0 and x[-1] == pytest.approx(1000.0) and x.size == 100001
    ramp = p.left[lead]
    assert np.allclose(np.diff(ramp), left[0] / 5000)  # linear up to the first profile point


def test_psd_slope_is_minus_two(roads):
    for p in roads.values():
        _, left, right = p.test_section()
        s = track_spectra(left, right, p.spacing_m)
        for psd in (s.psd_left, s.psd_right):
            assert fitted_slope(s.n, psd, 0.02, 5.0) == pytest.approx(-2.0, abs=0.05)


def test_octave_band_psd_matches_design(roads):
    """ISO 8608 octave bands 0.05-6.4 1/m, averaged over five seeds: within 10 %.

    Lower bands hold too few Welch estimates of a steep spectrum (leakage biases them up).
    """
    ratios = []
    for p in roads.values():
        _, left, right = p.test_section()
        s = track_spectra(left, right, p.spacing_m)
        for psd in (s.psd_left, s.psd_right):
            centres, values = band_smoothed(s.n, psd)
            keep = (centres >= 0.05) & (centres <= 6.4)
            ratios.append(values[keep] / iso8608_psd(centres[keep], p.metadata["g_n0"]))
    mean = np.mean(ratios, axis=0)
    assert np.all(np.abs(mean - 1) < 0.10), mean


def test_coherency_follows_isotropic_design_where_welch_can_see_it(roads):
    """Re(G_LR)/G against x K1(x) for 0.012 <= n <= 0.2 1/m (the 1 km Welch limit)."""
    estimates = []
    for p in roads.values():
        _, left, right = p.test_section()
        s = track_spectra(left, right, p.spacing_m)
        keep = (s.n >= 0.012) & (s.n <= 0.2)
        estimates.append(s.coherency[keep])
    n = s.n[keep]
    measured = np.mean(estimates, axis=0)
    design = isotropic_coherency(n, 2.0, 0.5)
    assert np.mean(np.abs(measured - design)) < 0.06
    # Eq. 17 read literally (coherent power G_x) would give sqrt(g): far off at 0.05-0.15 1/m.
    mid = (n > 0.05) & (n < 0.15)
    assert np.mean(np.abs(measured[mid] - np.sqrt(design[mid]))) > 2 * np.mean(
        np.abs(measured[mid] - design[mid])
    )


def test_design_coherency_values():
    assert isotropic_coherency(np.array([0.1]), 2.0, 0.5)[0] == pytest.approx(0.500, abs=1e-3)
    assert isotropic_coherency(np.array([0.5]), 2.0, 0.5)[0] == pytest.approx(0.0062, abs=2e-4)
    assert isotropic_coherency(np.array([0.51]), 2.0, 0.5)[0] == 0.0


def test_calibrated_roads_measure_the_design_iri(roads):
    for design in (0.5, 2.0, 8.0):
        for seed in SEEDS:
            p = roads[seed] if design == 2.0 else generate(RoadSpec(iri=design, seed=seed))
            _, left, right = p.test_section()
            for track in (left, right):
                assert iri(track, p.spacing_m) == pytest.approx(design, rel=0.02)


def test_source_relation_measures_low_as_in_table_2_1():
    errors = []
    for seed in SEEDS:
        _, left, right = generate(RoadSpec(iri=2.0, seed=seed, relation="source")).test_section()
        errors += [iri(left, 0.01) / 2.0 - 1, iri(right, 0.01) / 2.0 - 1]
    assert -0.022 < np.mean(errors) < -0.010  # Table 2.1: -1.7 % and -0.6 %


def test_analytic_iri_relation_recovers_eq7_without_the_moving_average():
    """The golden car's mean response to a w = 2 PSD gives Eq. 7's coefficient 2.21 (1 %)."""
    n = np.geomspace(1e-4, 1e3, 200001)
    g = g_n0_from_iri_source(2.0)
    assert expected_iri(g, n, iso8608_psd, moving_average=False) == pytest.approx(2.0, rel=0.01)
    with_average = expected_iri(g, n, iso8608_psd, moving_average=True)
    assert with_average / 2.0 - 1 == pytest.approx(-0.017, abs=0.002)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"iri": 0}, "IRI must be within 0.001..100 m/km"),
        ({"iri": -2}, "IRI must be within 0.001..100 m/km"),
        ({"iri": float("nan")}, "IRI must be within 0.001..100 m/km"),
        ({"iri": 2, "length_m": 0}, "length must be > 0"),
        ({"iri": 2, "spacing_m": 0.07}, "spacing must be in"),
        ({"iri": 2, "spacing_m": 0.03}, "does not divide"),
        ({"iri": 2, "length_m": 0.6, "spacing_m": 0.003, "lead_in_m": 0}, "does not fit"),
        ({"iri": 2, "lead_in_m": -5}, "lead-in"),
        ({"iri": 2, "lead_in_m": 0.005}, "lead-in"),
        ({"iri": 2, "relation": "magic"}, "relation must be"),
    ],
)
def test_bad_requests_are_refused(kwargs, message):
    with pytest.raises(RoadSpecError, match=message):
        generate(RoadSpec(**kwargs))


def test_longer_sections_do_not_repeat():
    p = generate(RoadSpec(iri=2.0, seed=1, length_m=2000.0))
    _, left, _ = p.test_section()
    assert not np.allclose(left[:100000], left[100000:200000])
