"""Dual-track road generation: the FFT generator against the naive double loop, side by side.

The naive generator is Eqs. 8 and 17 summed term by term: 9 991 frequencies x 100 001 stations
x 3 cosine series. Its cost is linear in the stations, so by default it runs on every 20th
station and its time is scaled by the station count (--full runs all of it, ~1 min).
Run: python benchmarks/road_generator.py [--full]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from harness.road.generator import RoadSpec, generate, superpose_direct  # noqa: E402
from harness.road.spectrum import iso8608_psd, isotropic_coherency  # noqa: E402


def naive(spec: RoadSpec, stride: int) -> float:
    """Seconds for the direct sums over every stride-th station."""
    n = spec.frequencies()
    amplitude = np.sqrt(2 * iso8608_psd(n, 1e-5) * spec.frequency_step)
    g = isotropic_coherency(n, spec.track_spacing_m, spec.coherence_cutoff_per_m)
    rng = np.random.default_rng(spec.seed)
    phi, theta = rng.uniform(0, 2 * np.pi, n.size), rng.uniform(0, 2 * np.pi, n.size)
    x = np.arange(0, spec.length_m + spec.spacing_m / 2, spec.spacing_m)[::stride]
    start = time.perf_counter()
    superpose_direct(amplitude * np.exp(1j * phi), n, x)
    superpose_direct(amplitude * g * np.exp(1j * phi), n, x)
    superpose_direct(amplitude * np.sqrt(1 - g**2) * np.exp(1j * theta), n, x)
    return (time.perf_counter() - start) * stride


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="run the naive loop on every station")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    spec = RoadSpec(iri=2.0, seed=1)
    fft = min(_timed(lambda: generate(spec)) for _ in range(args.repeats))
    slow = naive(spec, 1 if args.full else 20)
    print("one dual-track kilometre at 10 mm (plus 50 m lead-in)")
    print(f"  FFT generator (best of {args.repeats}): {fft * 1e3:8.1f} ms   (target < 100 ms)")
    print(f"  naive double loop{'' if args.full else ' (1/20 of stations, scaled)'}: {slow:8.1f} s")
    print(f"  speed-up: {slow / fft:,.0f}x")
    return 0


def _timed(job) -> float:
    start = time.perf_counter()
    job()
    return time.perf_counter() - start


if __name__ == "__main__":
    raise SystemExit(main())
