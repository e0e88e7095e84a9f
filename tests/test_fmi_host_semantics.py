"""Truck9DoF as any FMI 2.0 host sees it: initialisation-mode outputs, model structure, file
modes, clean exits, no memory errors, no per-instance leak, the FMU's own log on failure."""

from __future__ import annotations

import re
import shutil
import stat
import subprocess
import sys
import textwrap
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from conftest import ROOT
from helpers import HandDriven, build_test_fmu, published_static_loads

from harness.vehicles.contract import TYRE_FORCES
from harness.vehicles.fmu_runner import FmuRunner, FmuSetupError

OK, ERROR = 0, 3


def test_outputs_read_in_initialisation_mode_are_the_static_loads(truck_fmu):
    truck = HandDriven(truck_fmu)
    truck.fmu.setupExperiment(startTime=0.0)
    truck.fmu.enterInitializationMode()
    level = truck.get(*TYRE_FORCES)
    assert level == pytest.approx(published_static_loads(0), rel=1e-3)
    truck.set(crossfall=0.05)  # a master may change the set-up and read again
    tilted = truck.get(*TYRE_FORCES)
    assert tilted == pytest.approx(published_static_loads(5), rel=1e-3)
    assert tilted[0] > tilted[1] and tilted[2] > tilted[3]  # the low (left) side carries more
    assert truck.status("exitInitializationMode") == OK
    assert truck.get(*TYRE_FORCES) == tilted  # the same state, no jump at t = 0
    truck.free()


def test_initialisation_mode_outputs_report_a_refused_set_up(truck_fmu):
    truck = HandDriven(truck_fmu)
    truck.fmu.setupExperiment(startTime=0.0)
    truck.fmu.enterInitializationMode()
    truck.set(k_f=-1.0)
    assert truck.status("getReal", [truck.vr["Fz_fl"]]) == ERROR
    assert "parameter 'k_f' must be > 0" in truck.log[-1]
    truck.free()


def test_model_structure_tells_the_truth(truck_fmu):
    with zipfile.ZipFile(truck_fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    assert len(outputs) == 13
    # Outputs come from the state at the end of a step: no direct dependence on any input.
    assert all(unknown.get("dependencies") == "" for unknown in outputs)
    # At initialisation they are the static loads: they depend on all knowns (no attribute).
    initial = structure.find("InitialUnknowns")
    assert [u.get("index") for u in initial] == [u.get("index") for u in outputs]
    assert all(u.get("dependencies") is None for u in initial)


def test_the_fmu_file_and_its_binary_are_readable_by_everyone(truck_fmu):
    assert stat.S_IMODE(truck_fmu.stat().st_mode) & 0o044 == 0o044
    with zipfile.ZipFile(truck_fmu) as archive:
        names = archive.namelist()
        binary = archive.getinfo("binaries/linux64/Truck9DoF.so")
    assert (binary.external_attr >> 16) & 0o755 == 0o755
    assert not any(name.startswith("binaries/win64") for name in names)


LIFECYCLE = textwrap.dedent("""
    import sys, tempfile
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu, scratch = sys.argv[1], sys.argv[2]
    md = read_model_description(fmu)  # fmpy's default: validating (lxml loaded)
    unzipped = extract(fmu, unzipdir=tempfile.mkdtemp(dir=scratch))  # the test's, not /tmp
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="life")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([vr["crossfall"]], [0.02])
    slave.exitInitializationMode()
    for k in range(500):
        slave.setReal([vr["road_left"], vr["road_right"]], [0.01 * (k > 100), 0.0])
        slave.doStep(k * 1e-3, 1e-3)
    print(slave.getReal([vr["Fz_fl"]])[0])
    slave.terminate()
    slave.freeInstance()
""")


@pytest.mark.slow
def test_the_full_lifecycle_exits_cleanly_in_30_fresh_processes(truck_fmu, tmp_path):
    """pythonfmu 0.7's binary aborted 5-8 of 10 such processes at exit ("corrupted
    double-linked list"): its global PyState was released twice."""
    script = tmp_path / "lifecycle.py"
    script.write_text(LIFECYCLE)
    processes = [
        subprocess.Popen(
            [sys.executable, str(script), str(truck_fmu), str(tmp_path)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(30)
    ]
    outcomes = [(p.wait(timeout=300), *p.communicate()) for p in processes]
    codes = [code for code, _, _ in outcomes]
    assert codes == [0] * 30, [err[-500:] for code, _, err in outcomes if code][:3]
    assert len({out for _, out, _ in outcomes}) == 1  # and every process got the same force


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_no_invalid_memory_access_in_the_fmu_binary_over_its_lifecycle(truck_fmu, tmp_path):
    """The root cause of the exit abort, seen directly: valgrind reports no invalid read,
    write or free in a frame of the FMU's binary, unloading and process exit included."""
    script = tmp_path / "lifecycle.py"
    script.write_text(LIFECYCLE)
    done = subprocess.run(
        [
            "valgrind",
            "--error-limit=no",
            sys.executable,
            str(script),
            str(truck_fmu),
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=600,
        env={"PYTHONMALLOC": "malloc", "PATH": "/usr/bin:/bin"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    errors = re.split(r"\n==\d+== \n", done.stderr)
    ours = [
        e
        for e in errors
        if re.search(r"Invalid (read|write|free)", e) and "binaries/linux64/Truck9DoF.so" in e
    ]
    assert not ours, ours[0]


def test_instances_leave_nothing_behind_in_the_interpreter(truck_fmu):
    """pythonfmu 0.7's binary re-ran the model module per instance (a class and its MRO leaked,
    some 25 KiB) and put the resources folder on sys.path once more each time."""
    script = textwrap.dedent(f"""
        import gc, sys
        import numpy as np
        from harness.vehicles.fmu_runner import FmuRunner
        runner = FmuRunner({str(truck_fmu)!r})
        def counts():
            gc.collect()
            module = next(m for n, m in sys.modules.items() if n.startswith("Truck9DoF_"))
            return len(sys.path), sys.getrefcount(module.__dict__), len(gc.get_objects())
        runner.run(np.zeros(10), np.zeros(10), 1e-3)
        first = counts()
        for _ in range(40):
            runner.run(np.zeros(10), np.zeros(10), 1e-3)
        print(first, counts())
    """)
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    (path_a, refs_a, objects_a), (path_b, refs_b, objects_b) = (
        eval(part) for part in re.findall(r"\([^)]*\)", done.stdout)
    )
    assert path_b == path_a and refs_b == refs_a
    assert objects_b - objects_a < 40  # not a class and its functions per instance


def test_an_fmu_that_cannot_start_shows_its_own_error(tmp_path):
    fmu = build_test_fmu("MissingModuleTruck", tmp_path, ("StaticTruck.py",))
    with pytest.raises(FmuSetupError) as failure:
        FmuRunner(fmu).run(np.zeros(5), np.zeros(5), 1e-3)
    message = str(failure.value)
    assert "failed to instantiate" in message
    assert "ModuleNotFoundError: No module named 'no_such_physics_package'" in message


def test_a_wrong_guid_is_refused_with_a_message(truck_fmu):
    runner = FmuRunner(truck_fmu)
    runner.md.guid = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(FmuSetupError, match="GUID .* does not match"):
        runner.run(np.zeros(5), np.zeros(5), 1e-3)


def test_reset_gives_a_fresh_instance(truck_fmu):
    truck = HandDriven(truck_fmu)
    assert truck.initialise(crossfall=0.05) == OK
    truck.set(road_left=0.01, road_right=0.0)
    assert truck.status("doStep", 0.0, 0.1) == OK
    assert truck.status("reset") == OK
    assert truck.initialise() == OK  # default set-up again: level road, symmetric loads
    loads = truck.get(*TYRE_FORCES)
    assert loads[0] == pytest.approx(loads[1]) and loads[2] == pytest.approx(loads[3])
    truck.free()


@pytest.mark.slow
def test_two_builds_of_one_model_in_one_process_keep_their_own_code(truck_fmu, light_truck_fmu):
    """A changed copy of Truck9DoF (7.5 t body, same model identifier) beside the real one: each
    runs its own modules, though both are called Truck9DoF and ship truck9dof_lib."""
    light = light_truck_fmu
    road = np.zeros(10)
    loads = {}
    for name, fmu in (("real", truck_fmu), ("light", light), ("real again", truck_fmu)):
        out = FmuRunner(fmu).run(road, road, 1e-3).outputs
        loads[name] = sum(out[f][-1] for f in TYRE_FORCES)
    g, unsprung = 9.81, 706.0 + 1000.0
    assert loads["real"] == pytest.approx((12500.0 + unsprung) * g, rel=1e-9)
    assert loads["light"] == pytest.approx((7500.0 + unsprung) * g, rel=1e-9)
    assert loads["real again"] == loads["real"]


FREE_TWICE = textwrap.dedent("""
    import os, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    fmu = sys.argv[1]
    md, unzipped = read_model_description(fmu), extract(fmu, unzipdir=os.path.abspath("fmu"))
    first, other = (
        FMU2Slave(guid=md.guid, unzipDirectory=unzipped, instanceName=name,
                  modelIdentifier=md.coSimulation.modelIdentifier)
        for name in ("first", "other")
    )  # one library (dlopen of one file), two instances
    first.instantiate()
    other.instantiate()
    first.fmi2FreeInstance(first.component)
    first.fmi2FreeInstance(first.component)  # undefined in FMI 2.0: the guard ignores it
    other.setupExperiment(startTime=0.0)  # the library's other instance is untouched
    other.enterInitializationMode()
    other.exitInitializationMode()
    other.doStep(0.0, 1e-3)
    other.freeInstance()
    print("alive")
""")


@pytest.mark.parametrize("which", ["Truck9DoF", "Truck9DoFNative", "RoadProfile"])
def test_freeing_an_instance_twice_is_ignored_with_a_message(
    truck_fmu, native_fmu, road_fmu, tmp_path, which
):
    """All three C binaries crashed the host (a double free); each library now keeps its live
    instances, and a free of one it does not hold is reported on stderr and ignored."""
    fmu = {"Truck9DoF": truck_fmu, "Truck9DoFNative": native_fmu, "RoadProfile": road_fmu}[which]
    done = subprocess.run(
        [sys.executable, "-c", FREE_TWICE, str(fmu)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]  # a crash is a signal: rc < 0
    assert done.stdout.strip() == "alive"
    [line] = [line for line in done.stderr.splitlines() if "fmi2FreeInstance" in line]
    assert "is not a live instance of this FMU (freed already?); the call is ignored" in line
