"""The checked extraction (harness/vehicles/archive.py) against fmpy's plain extract, side by side.

Every FMU the harness runs is unpacked once per process; the check reads each entry through
before unpacking it, so it costs about one more decompression of the archive.
Run: python benchmarks/archive_check.py (after build.py)
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract  # noqa: E402

from harness.vehicles.archive import extract_checked  # noqa: E402

FMUS = ("Truck9DoF", "Truck9DoFNative", "RoadProfile")
REPEATS = 20


def best_ms(unpack, fmu: Path) -> float:
    """The fastest of REPEATS unpackings into a fresh folder [ms]."""
    best = float("inf")
    for _ in range(REPEATS):
        folder = Path(tempfile.mkdtemp())
        start = time.perf_counter()
        unpack(fmu, folder)
        best = min(best, time.perf_counter() - start)
        shutil.rmtree(folder)
    return best * 1e3


def main() -> int:
    print(f"unpacking an FMU, best of {REPEATS} [ms]")
    for name in FMUS:
        fmu = ROOT / "build" / f"{name}.fmu"
        plain = best_ms(lambda f, d: extract(str(f), unzipdir=d), fmu)
        checked = best_ms(extract_checked, fmu)
        print(
            f"  {name:16s} {fmu.stat().st_size / 1e6:5.2f} MB  fmpy.extract {plain:6.2f}"
            f"  checked {checked:6.2f}  {checked / plain:.2f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
