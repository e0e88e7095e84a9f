"""Per-step cost of the vehicle FMUs through fmpy against an empty FMU with the same interface.

Every model of fmu_src/ (Truck9DoF, QuarterCar, PitchPlane, the semitrailers), every native
build of one, and the empty NullTruck (a pythonfmu FMU that does nothing: the floor of any
pythonfmu FMU) are driven by the harness's own loop (FmuRunner) over
the same road, interleaved, best of several repeats; the ratio to NullTruck is what the FMI
call costs with the model inside ("tyre forces": each model's own, 4 or 12).
Run: python benchmarks/fmu_step.py [--steps 20000 --repeats 7]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import build  # noqa: E402
from harness.vehicles.fmu_runner import FmuRunner  # noqa: E402

#: Every pythonfmu model, then every native build of one (build.NATIVE_FMUS).
MODELS = (*build.fmu_sources(), *build.NATIVE_FMUS)


def build_null(dest: Path) -> Path:
    return build.build_fmu(Path(__file__).parent / "fmus" / "NullTruck.py", dest)


def measure(steps: int, repeats: int) -> dict[tuple[str, str], float]:
    """Best per-step time [us] of (model, outputs read)."""
    with tempfile.TemporaryDirectory() as tmp:
        sources = build.fmu_sources()
        runners = {"null": FmuRunner(build_null(Path(tmp)))}
        for name in MODELS:
            if name in build.NATIVE_FMUS:
                runners[name] = FmuRunner(build.build_native(name, Path(tmp)))
            else:
                runners[name] = FmuRunner(build.build(name, sources[name], Path(tmp)))
        x = np.arange(steps) * 0.01
        left = 0.005 * np.sin(2 * np.pi * x / 4.0)
        right = 0.005 * np.sin(2 * np.pi * x / 6.5)
        step = 0.01 / (80 / 3.6)
        best: dict[tuple[str, str], float] = {}
        for _ in range(repeats):
            for what in ("all outputs", "tyre forces"):
                for label, runner in runners.items():
                    outputs = None if what == "all outputs" else runner.layout.force_outputs
                    start = time.perf_counter()
                    runner.run(left, right, step, outputs=outputs)
                    per_step = (time.perf_counter() - start) / steps * 1e6
                    best[label, what] = min(best.get((label, what), np.inf), per_step)
        return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    best = measure(args.steps, args.repeats)
    print(f"per-step cost through fmpy, best of {args.repeats} x {args.steps} steps [us]")
    width = max(len(name) for name in MODELS)
    for what in ("all outputs", "tyre forces"):
        null = best["null", what]
        print(f"  reading {what}: empty FMU {null:.2f}")
        for name in MODELS:
            value = best[name, what]
            print(f"    {name:{width}s} {value:6.2f}   {value / null:.2f}x the empty FMU")
    print("  (targets: Truck9DoF 1.5x, limit 2.5x; Truck9DoFNative below 0.5x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
