"""Per-step cost of Truck9DoF through fmpy against an empty FMU with the same interface.

Both FMUs are driven by the harness's own loop (FmuRunner) over the same road, interleaved,
best of several repeats; the ratio is what the FMI call costs with our model inside.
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
from harness.contract import TYRE_FORCES  # noqa: E402
from harness.fmu_runner import FmuRunner  # noqa: E402


def build_null(dest: Path) -> Path:
    return build.build_fmu(Path(__file__).parent / "fmus" / "NullTruck.py", dest)


def measure(steps: int, repeats: int) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        truck = FmuRunner(build.build("Truck9DoF", build.fmu_sources()["Truck9DoF"], Path(tmp)))
        null = FmuRunner(build_null(Path(tmp)))
        x = np.arange(steps) * 0.01
        left = 0.005 * np.sin(2 * np.pi * x / 4.0)
        right = 0.005 * np.sin(2 * np.pi * x / 6.5)
        step = 0.01 / (80 / 3.6)
        best: dict[str, float] = {}
        for _ in range(repeats):
            for label, runner, outputs in (
                ("null, all outputs", null, None),
                ("truck, all outputs", truck, None),
                ("null, tyre forces", null, TYRE_FORCES),
                ("truck, tyre forces", truck, TYRE_FORCES),
            ):
                start = time.perf_counter()
                runner.run(left, right, step, outputs=outputs)
                per_step = (time.perf_counter() - start) / steps * 1e6
                best[label] = min(best.get(label, np.inf), per_step)
        return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    best = measure(args.steps, args.repeats)
    print(f"per-step cost through fmpy, best of {args.repeats} x {args.steps} steps [us]")
    for label, value in best.items():
        print(f"  {label:22s} {value:7.2f}")
    for what in ("all outputs", "tyre forces"):
        ratio = best[f"truck, {what}"] / best[f"null, {what}"]
        print(f"  ratio truck/null ({what}): {ratio:.2f}x  (target 1.5x, limit 2.5x)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
