"""Wall time of the whole `harness reproduce --quick` (630 runs) with the pythonfmu Truck9DoF
and with Truck9DoFNative, one after the other into fresh folders, all cores.
Run: python benchmarks/reproduce_quick.py
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import build  # noqa: E402


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        fmus = {
            "Truck9DoF": build.build("Truck9DoF", build.fmu_sources()["Truck9DoF"], folder),
            "Truck9DoFNative": build.build_native("Truck9DoFNative", folder),
        }
        print("harness reproduce --quick, 630 runs, wall time")
        for name, fmu in fmus.items():
            start = time.perf_counter()
            done = subprocess.run(
                [sys.executable, "-m", "harness", "reproduce", "--quick", "--fmu", str(fmu)]
                + ["--out", str(folder / name), "--no-progress"],
                cwd=ROOT,
                capture_output=True,
                text=True,
            )
            seconds = time.perf_counter() - start
            verdict = "all compared values within tolerance" if done.returncode == 0 else "FAILED"
            print(f"  {name:15s} {seconds:6.0f} s   {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
