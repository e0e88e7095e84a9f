"""Wall and CPU time of `harness curve-study`, --quick (make run's) or the default grid.

Runs into a fresh temporary folder (nothing resumed) with the native builds by default
(Truck9DoFNative, TractorSemitrailerNative: the study's defaults). The CPU time (this process's
children: the command and its workers) is printed beside the wall time, since a shared machine
stretches the wall time and not the CPU time; on an idle machine wall ~ CPU / cores + start-up.
Run: python benchmarks/curve_study.py [--full] [--fmu A.fmu --fmu B.fmu] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_FMUS = ("build/Truck9DoFNative.fmu", "build/TractorSemitrailerNative.fmu")


def timed(fmus: list[str], full: bool, workers: int | None) -> tuple[float, float, int, int]:
    """(wall seconds, CPU seconds, runs stored, exit code) of one curve-study."""
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "harness", "curve-study", "--out", out, "--no-progress"]
        command += [] if full else ["--quick"]
        command += [f"--workers={workers}"] if workers else []
        for fmu in fmus:
            command += ["--fmu", str(ROOT / fmu)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        runs = len(list((Path(out) / "runs").glob("*.json")))
        if done.returncode:
            print(done.stderr.strip().splitlines()[-1], file=sys.stderr)
    return wall, cpu, runs, done.returncode


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the default grid, not --quick")
    parser.add_argument("--fmu", action="append", help="vehicle FMUs (default: the natives)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: all)")
    args = parser.parse_args()
    fmus = args.fmu or list(DEFAULT_FMUS)
    wall, cpu, runs, code = timed(fmus, args.full, args.workers)
    grid = "default grid" if args.full else "--quick"
    print(
        f"curve-study {grid} ({', '.join(Path(f).name for f in fmus)}): {runs} runs in"
        f" {wall:.1f} s wall, {cpu:.1f} s CPU on {os.cpu_count()} cores; exit code {code}"
    )
    return code


if __name__ == "__main__":
    raise SystemExit(main())
