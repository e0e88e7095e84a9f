"""Memory kept per FMU instance: instantiate, initialise, one step, free, again and again.

Side by side in one run, each in a fresh process: Truck9DoF and the empty NullTruck, each with
our FMI layer (fmu_src/bridge) and with pythonfmu 0.7's prebuilt binary in its place. Reported:
resident memory growth per instantiate/free cycle [KiB] and sys.path entries added per cycle.
Run: python benchmarks/fmu_memory.py [--cycles 1000]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import build  # noqa: E402

CYCLE = """
import gc, json, shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, cycles = sys.argv[1], int(sys.argv[2])
md = read_model_description(fmu, validate=False)
unzipped = extract(fmu)
def rss_kib():
    return int(open("/proc/self/statm").read().split()[1]) * 4
def cycle():
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="m")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1e-3)
    slave.terminate()
    slave.freeInstance()
for _ in range(200):
    cycle()
gc.collect()
before, path_before = rss_kib(), len(sys.path)
for _ in range(cycles):
    cycle()
gc.collect()
kib, path = (rss_kib() - before) / cycles, (len(sys.path) - path_before) / cycles
print(json.dumps({"kib": kib, "path": path}))
shutil.rmtree(unzipped, ignore_errors=True)
"""


def with_stock_binary(fmu: Path, dest: Path) -> Path:
    """The same FMU with pythonfmu's prebuilt linux64 binary instead of ours."""
    import pythonfmu

    stock = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    target = dest / f"stock_{fmu.name}"
    binary = f"binaries/linux64/{fmu.stem}.so"
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target, "w") as out:
        for item in source.infolist():
            data = stock.read_bytes() if item.filename == binary else source.read(item)
            out.writestr(item, data)
    return target


def measure(cycles: int) -> dict[str, dict[str, float]]:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        truck = build.build("Truck9DoF", build.fmu_sources()["Truck9DoF"], folder)
        null = build.build_fmu(ROOT / "benchmarks" / "fmus" / "NullTruck.py", folder)
        script = folder / "cycle.py"
        script.write_text(CYCLE)
        variants = {
            "Truck9DoF, our FMI layer": truck,
            "Truck9DoF, pythonfmu 0.7 binary": with_stock_binary(truck, folder),
            "NullTruck, our FMI layer": null,
            "NullTruck, pythonfmu 0.7 binary": with_stock_binary(null, folder),
        }
        results = {}
        for label, fmu in variants.items():
            done = subprocess.run(
                [sys.executable, str(script), str(fmu), str(cycles)],
                capture_output=True,
                text=True,
                check=True,
            )
            results[label] = json.loads(done.stdout.strip().splitlines()[-1])
        shutil.rmtree(folder, ignore_errors=True)
        return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000)
    args = parser.parse_args()
    results = measure(args.cycles)
    print(f"memory kept per instantiate/free cycle, {args.cycles} cycles after 200 warm-up ones")
    for label, value in results.items():
        print(f"  {label:34s} {value['kib']:6.1f} KiB   sys.path +{value['path']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
