"""IRI against Sayers' published coefficients and the golden car's analytic response."""

from __future__ import annotations

import numpy as np
import pytest

from harness.road import golden_car as gc
from harness.road.iri import iri, iri_direct


def test_state_transition_matches_sayers_for_quarter_metre_spacing():
    st, pr = gc.transition(0.25)
    assert st[0, 0] == pytest.approx(0.9966071, abs=5e-8)
    assert pr == pytest.approx([0.0054762, 1.38878, 0.22760, 35.7926], rel=2e-5)


@pytest.mark.parametrize("wavelength_m", [0.8, 2.0, 5.0, 15.0, 40.0])
def test_iri_of_a_sinusoid_matches_the_analytic_response(wavelength_m):
    """Steady state: IRI = 1000 (2/pi) A |H(n)| M(n) for z = A sin(2 pi x / lambda)."""
    spacing, amplitude = 0.01, 0.002
    x = np.arange(0, 3000, spacing)
    profile = amplitude * np.sin(2 * np.pi * x / wavelength_m)
    n = 1 / wavelength_m
    expected = (
        1000
        * (2 / np.pi)
        * amplitude
        * gc.relative_velocity_response(n)
        * gc.moving_average_gain(n)
    )
    assert iri(profile, spacing) == pytest.approx(float(expected), rel=0.01)


def test_fast_algorithm_equals_the_plain_loop():
    """To rounding: the ss2tf + lfilter form was 1e-8 off at 10 mm (issue 25, item 17)."""
    rng = np.random.default_rng(5)
    heights = np.cumsum(rng.normal(size=30000)) * 2e-4
    for spacing in (0.01, 0.05, 0.25):
        assert iri(heights, spacing) == pytest.approx(iri_direct(heights, spacing), rel=1e-11)


def test_flat_and_tilted_roads_have_zero_iri():
    x = np.arange(0, 200, 0.01)
    assert iri(np.zeros_like(x), 0.01) == pytest.approx(0.0, abs=1e-9)
    assert iri(0.02 * x, 0.01) == pytest.approx(0.0, abs=1e-6)  # a 2 % grade is not roughness
    assert iri(-0.1 * x + 3.0, 0.01) == pytest.approx(0.0, abs=1e-6)  # nor a 10 % one


@pytest.mark.parametrize("spacing, length, message", [(0.3, 100, "spacing"), (0.01, 5, "11 m")])
def test_unusable_input_is_refused(spacing, length, message):
    with pytest.raises(ValueError, match=message):
        iri(np.zeros(int(length / spacing)), spacing)
