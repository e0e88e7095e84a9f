"""Wall time of `harness trailer-study` with the native builds against the pythonfmu builds.

Both run the same grid into fresh temporary folders (nothing resumed), one after the other in
this run: the 6-axle tractor-semitrailer and the 4x2 truck, native (TractorSemitrailerNative,
Truck9DoFNative) and pythonfmu (TractorSemitrailer, Truck9DoF). One road seed by default (84
runs each), --seeds 0,1,2 for the study's own grid (252 runs each).
Run: python benchmarks/trailer_study.py [--seeds 0]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUILDS = {
    "native": ("TractorSemitrailerNative.fmu", "Truck9DoFNative.fmu"),
    "pythonfmu": ("TractorSemitrailer.fmu", "Truck9DoF.fmu"),
}


def timed(vehicle: str, baseline: str, seeds: str) -> tuple[float, int, int]:
    """(seconds, runs, exit code) of one trailer-study."""
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "harness", "trailer-study", "--out", out, "--no-progress"]
        command += [
            "--fmu",
            str(ROOT / "build" / vehicle),
            "--baseline",
            str(ROOT / "build" / baseline),
        ]
        command += ["--seeds", seeds]
        start = time.perf_counter()
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        runs = len(list((Path(out) / "runs").glob("*.json")))
    return elapsed, runs, done.returncode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0", help="road seeds, comma separated")
    args = parser.parse_args()
    seconds = {}
    for label, (vehicle, baseline) in BUILDS.items():
        elapsed, runs, code = timed(vehicle, baseline, args.seeds)
        seconds[label] = elapsed
        print(
            f"trailer-study, {label} builds: {runs} runs in {elapsed:.1f} s"
            f" ({elapsed / max(runs, 1):.2f} s per run, all cores); exit code {code}"
        )
    print(f"  pythonfmu / native: {seconds['pythonfmu'] / seconds['native']:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
