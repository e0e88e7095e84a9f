"""Wall time of the whole study (`harness reproduce`, 870 runs of 1 km) on this machine.

Runs into a fresh temporary folder so nothing is resumed. Takes about 10 minutes on 2 cores.
Run: python benchmarks/full_study.py [--quick] [--keep DIR]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--keep", type=Path, help="write the reproduction here instead")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.keep or Path(tmp)
        start = time.perf_counter()
        command = [sys.executable, "-m", "harness", "reproduce", "--out", str(out), "--no-progress"]
        done = subprocess.run(
            command + (["--quick"] if args.quick else []), cwd=ROOT, capture_output=True, text=True
        )
        elapsed = time.perf_counter() - start
        runs = len(list((out / "runs").glob("*.json")))
    print(
        f"reproduce{' --quick' if args.quick else ''}: {runs} runs in {elapsed / 60:.1f} min"
        f" ({elapsed / max(runs, 1):.2f} s per run, all cores); exit code {done.returncode}"
    )
    print(done.stdout.splitlines()[4] if len(done.stdout.splitlines()) > 4 else done.stderr[-500:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
