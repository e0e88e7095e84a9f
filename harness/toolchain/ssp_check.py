"""`python -m harness ssp-check SYSTEM.ssp`: run an .ssp of `harness ssp` in SSP hosts and set
its tyre-force criteria beside `harness drive` on the same road.

Hosts: fmpy's simulate_ssp, libcosim (libcosimpy) and the ecos command-line tool (a C++ process,
from the ecospy wheel). Each run gives the four tyre forces at every communication point; the
front axle is then at x0 + speed t, so the traces are aligned to road stations and cut to the
test section exactly as `harness drive` does (harness/runs/drive.py: test_section). The host's
coupling (what the vehicle sees of the road in each step) is what the comparison measures.

A package whose vehicle takes the road's geometry (road_crossfall, road_curvature: connected by
`harness ssp` where the vehicle declares them) is driven by drive with the same geometry, per
station as the road FMU plays it.
"""

from __future__ import annotations

import argparse
import importlib.util
import io
import math
import os
import shutil
import stat
import subprocess
import sys
import sysconfig
import tempfile
import time
import warnings
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic_file import write_atomically
from ..cli_common import output_file
from ..road.generator import RoadProfile
from ..road.geometry import RoadGeometry
from ..road.profile_io import read_profile
from ..runs import interrupts
from ..runs.criteria import align_to_stations
from ..runs.drive import test_section
from ..runs.run import axle_positions_of, drive_section, finite_criteria
from ..vehicles.fmu_runner import FmuRunner
from .ssp import FMPY_PARAMETERS, PARAMETER_SET, VEHICLE, SystemPackage, read_system

LATE = "one step late"
#: The rows after the criteria, and their units.
FACTS = {"max_abs_force_difference_N": "N", "section_end_m": "m", "run_seconds": "s"}
#: The criteria printed: the first and last wheel's, then the paths'.
SHOWN = ("mean_{first}", "mean_{last}", "dlc_{first}", "A4_L_p95", "A4_R_p95", "pd_A4_p95")


class HostError(RuntimeError):
    """A host that is missing or failed to run the system; the message says which and why."""


class PackageRefusedError(HostError):
    """A host that would not load the package: the input is at fault (exit code 2)."""


@dataclass(frozen=True)
class HostTrace:
    """The vehicle's tyre forces at the communication points after t = 0 [s, N]."""

    time_s: np.ndarray
    forces: dict[str, np.ndarray]


# ----- the hosts ---------------------------------------------------------------------------------
def run_fmpy(package: SystemPackage, workdir: Path) -> HostTrace:
    """fmpy.ssp.simulate_ssp with the prefixed parameter set (it ignores ParameterBindings)."""
    with interrupts.loading():
        from fmpy.ssp.simulation import simulate_ssp
        from fmpy.ssp.ssd import read_ssv

    parameters = read_ssv(str(package.path), resource=FMPY_PARAMETERS)
    # fmpy unpacks the package and each FMU with tempfile.mkdtemp and removes them only when
    # it finishes; in workdir they go with it, also on Ctrl-C
    saved, tempfile.tempdir = tempfile.tempdir, str(workdir)
    try:
        result = simulate_ssp(
            str(package.path),
            stop_time=package.stop_time_s,
            step_size=package.step_s,
            parameter_set=parameters,
        )
    finally:
        tempfile.tempdir = saved
    # one row after each step; its time column adds up the step, so count the steps instead
    steps = np.arange(1, result.size + 1) * package.step_s
    return HostTrace(steps, {name: result[f"{VEHICLE}.{name}"] for name in package.force_outputs})


def run_libcosim(package: SystemPackage, workdir: Path) -> HostTrace:
    """libcosim's own SSP loader; the step comes from the package's OSP annotation."""
    try:
        with interrupts.loading():
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimObserver import CosimObserver
    except ImportError as error:
        raise HostError("libcosimpy is not installed (pip install libcosimpy)") from error
    log_output_level(CosimLogLevel.ERROR)
    try:
        execution = CosimExecution.from_ssp_file(str(package.path))
    except AssertionError as error:  # libcosimpy's way of saying that the C library refused it
        raise PackageRefusedError(f"cannot load the package: {error}") from None
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    truck = next(s.index for s in execution.slave_infos() if s.name.decode() == VEHICLE)
    references = {v.name.decode(): v.reference for v in execution.slave_variables(truck)}
    forces = [references[name] for name in package.force_outputs]
    steps = math.ceil(package.stop_time_s / package.step_s - 1e-9)
    rows, times = [], []
    for _ in range(steps):
        if not execution.step():
            raise HostError(f"the step to t = {times[-1] if times else 0:.6g} s failed")
        rows.append(observer.last_real_values(truck, forces))
        times.append(execution.status().current_time * 1e-9)
    table = np.asarray(rows, dtype=float)
    return HostTrace(
        np.asarray(times), {n: table[:, i] for i, n in enumerate(package.force_outputs)}
    )


def ecos_binary(workdir: Path) -> Path:
    """The ecos command-line tool of the ecospy wheel, copied with its run bit set."""
    try:
        with interrupts.loading():
            import ecospy
    except ImportError as error:
        raise HostError("ecospy is not installed (pip install ecospy)") from error
    source = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not source.is_file():
        raise HostError(f"no command-line tool at {source}")
    target = workdir / "ecos"
    shutil.copy(source, target)
    target.chmod(target.stat().st_mode | stat.S_IXUSR)
    return target


def needs_python(fmu: bytes) -> bool:
    """A pythonfmu-style FMU: its binary calls Python, which a C++ host must preload."""
    with zipfile.ZipFile(io.BytesIO(fmu)) as archive:
        return "resources/slavemodule.txt" in archive.namelist()


def ecos_environment(package: SystemPackage) -> dict[str, str]:
    """A clean environment; for a pythonfmu vehicle, our libpython preloaded, its home and our
    site-packages.

    (docs/toolchains.md: a C++ host segfaults on a pythonfmu FMU without the preload.)
    """
    environment = {"PATH": "/usr/bin:/bin", "HOME": str(Path.home())}
    with zipfile.ZipFile(package.path) as archive:
        vehicle = archive.read(package.vehicle_entry)
    if needs_python(vehicle):
        library = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
        if not library.is_file():
            raise HostError(f"a pythonfmu vehicle needs a shared libpython; no {library}")
        environment["LD_PRELOAD"] = str(library)
        environment["PYTHONHOME"] = sys.base_prefix  # else the stdlib of another Python
        environment["PYTHONPATH"] = os.pathsep.join(
            dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
        )
    return environment


def run_ecos(package: SystemPackage, workdir: Path) -> HostTrace:
    """The ecos command-line tool, with --parameterSet (it applies no .ssv without it)."""
    ecos = ecos_binary(workdir)
    command = [str(ecos), "simulate", "--path", str(package.path.resolve())]
    command += ["--stepSize", repr(package.step_s), "--stopTime", repr(package.stop_time_s)]
    command += ["--noParallel", "--parameterSet", PARAMETER_SET, "--logLevel", "warn"]
    try:
        done = subprocess.run(
            command,
            cwd=workdir,
            env={**ecos_environment(package), "TMPDIR": str(workdir)},  # it leaves its copy
            capture_output=True,
            text=True,
            timeout=600,
        )
    except subprocess.TimeoutExpired as error:
        raise HostError("no result after 600 s") from error
    results = workdir / f"{package.path.stem}.csv"
    if done.returncode != 0 or not results.is_file():
        tail = (done.stdout + done.stderr).strip().splitlines()[-5:]
        raise HostError(f"exit status {done.returncode}: {' | '.join(tail)}")
    with warnings.catch_warnings():  # the rows end in ", ": one more field than the header
        warnings.simplefilter("ignore", pd.errors.ParserWarning)
        table = pd.read_csv(results, skipinitialspace=True, index_col=False)
    table.columns = [c.split("[")[0] for c in table.columns]
    table = table[table["iterations"] > 0]  # ecos also writes the initial values
    return HostTrace(  # its time column has 6 significant digits: count the steps instead
        table["iterations"].to_numpy(float) * package.step_s,
        {name: table[f"{VEHICLE}::{name}"].to_numpy(float) for name in package.force_outputs},
    )


HOSTS = {"fmpy": run_fmpy, "libcosim": run_libcosim, "ecos": run_ecos}
#: The Python package each host comes in (libcosimpy and ecospy are in the dev extra).
HOST_PACKAGES = {"fmpy": "fmpy", "libcosim": "libcosimpy", "ecos": "ecospy"}


def installed(host: str) -> bool:
    return importlib.util.find_spec(HOST_PACKAGES[host]) is not None


# ----- the comparison ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """`harness drive` on the package's road: criteria and the raw force traces, and the
    criteria of a vehicle fed each road sample one step late (what a host with a one-step
    coupling delay would give)."""

    criteria: dict[str, float]
    one_step_late: dict[str, float]
    time_s: np.ndarray
    forces: dict[str, np.ndarray]
    section_m: tuple[float, float]
    axle_positions_m: tuple[float, ...]
    first_station_m: float
    seconds: float  # wall time of the drive run


def package_profile(package: SystemPackage, workdir: Path) -> RoadProfile:
    """The road the package's RoadProfile FMU plays, read as `harness drive` reads files."""
    profile_file = workdir / "profile.csv"
    profile_file.write_bytes(package.profile_csv)
    return read_profile(profile_file)


def drive_reference(
    package: SystemPackage, workdir: Path, last_front_station_m: float = math.inf
) -> Reference:
    """drive's run; its test section ends early if a host stopped before the front axle passed
    last_front_station_m (a host may take one step fewer than another: ssp.stop_time)."""
    profile = package_profile(package, workdir)
    runner = FmuRunner(package.extract_vehicle(workdir))
    setup = (package.speed_m_s, package.crossfall, ())
    positions = tuple(float(x) for x in axle_positions_of(runner, *setup))
    start, end = test_section(profile, positions[-1], package.path.name)
    section_m = (start, min(end, last_front_station_m - positions[-1]))
    geometry = package.geometry()

    def drive(shift):
        fed = None
        if geometry is not None:
            tracks = (shift(geometry.crossfall), shift(geometry.curvature_1_m))
            fed = RoadGeometry(geometry.x_m, *tracks, geometry.source)
        left, right = shift(profile.left), shift(profile.right)
        x, spacing = profile.x, profile.spacing_m
        return drive_section(runner, x, left, right, spacing, setup, section_m, geometry=fed)

    started = time.perf_counter()
    section, result = drive(lambda track: track)
    seconds = time.perf_counter() - started
    late, _ = drive(lambda track: np.concatenate([track[:1], track[:-1]]))
    return Reference(
        criteria=finite_criteria(section),
        one_step_late=finite_criteria(late),
        time_s=result.time_s[1:],
        forces={name: result.outputs[name][1:] for name in package.force_outputs},
        section_m=section_m,
        axle_positions_m=positions,
        first_station_m=float(profile.x[0]),
        seconds=seconds,
    )


def trace_criteria(trace: HostTrace, package: SystemPackage, reference: Reference) -> dict:
    """The criteria of a host's run: its forces at stations x0 + speed t, cut like drive's."""
    if all(not np.any(trace.forces[name]) for name in package.force_outputs):
        raise HostError(
            "all tyre forces are 0 N: the vehicle FMU did not run (ecos, for one, goes on"
            " when fmi2Instantiate fails; its --logLevel debug says why)"
        )
    stations = reference.first_station_m + package.speed_m_s * trace.time_s
    try:
        labels = package.labels
        forces = {t: trace.forces[name] for t, name in zip(labels, package.force_outputs)}
        section = align_to_stations(
            forces, stations, reference.axle_positions_m, reference.section_m, labels
        )
        return finite_criteria(section)
    except (ValueError, ArithmeticError) as error:
        raise HostError(str(error)) from error


def largest_force_difference(trace: HostTrace, reference: Reference) -> float:
    """max |F_host - F_drive| over the four tyres at drive's communication points [N].

    The host's trace is interpolated linearly in time, which changes nothing where its step
    is drive's (one road sample) and is a fair measure where libcosim's whole nanoseconds
    make it differ.
    """
    times = reference.time_s[reference.time_s <= trace.time_s[-1] + 1e-12]
    return max(
        float(
            np.max(
                np.abs(
                    np.interp(times, trace.time_s, trace.forces[n])
                    - reference.forces[n][: times.size]
                )
            )
        )
        for n in trace.forces
    )


def compare(package: SystemPackage, hosts: list[str], workdir: Path) -> pd.DataFrame:
    """One column of criteria each: drive, drive one step late, and every host, all over the
    same test section; the last rows are the largest force difference, the section's end and
    each run's wall time."""
    traces, seconds = {}, {LATE: math.nan}
    for host in hosts:
        folder = workdir / host
        folder.mkdir()
        started = time.perf_counter()
        try:
            traces[host] = HOSTS[host](package, folder)
        except HostError as error:
            raise type(error)(f"{host}: {error}") from error
        seconds[host] = time.perf_counter() - started
    first = float(package_profile(package, workdir).x[0])
    last = min(
        (first + package.speed_m_s * t.time_s[-1] for t in traces.values()), default=math.inf
    )
    reference = drive_reference(package, workdir, last)
    seconds["drive"] = reference.seconds
    table = pd.DataFrame(
        {"drive": pd.Series(reference.criteria), LATE: pd.Series(reference.one_step_late)}
    )
    worst = {"drive": 0.0, LATE: math.nan}
    for host, trace in traces.items():
        try:
            table[host] = pd.Series(trace_criteria(trace, package, reference))
            worst[host] = largest_force_difference(trace, reference)
        except HostError as error:
            raise type(error)(f"{host}: {error}") from error
    table.loc["max_abs_force_difference_N"] = pd.Series(worst)
    table.loc["section_end_m"] = reference.section_m[1]
    table.loc["run_seconds"] = pd.Series(seconds)
    return table


# ----- the command -------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("system", type=Path, help="an .ssp written by 'harness ssp'")
    parser.add_argument(
        "--host",
        action="append",
        choices=list(HOSTS),
        help="host to run it in (repeatable; default: each one installed)",
    )
    parser.add_argument("--out", type=Path, help="CSV of every criterion, drive and each host")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    package = read_system(args.system)
    out = output_file(args.out) if args.out else None
    hosts = list(dict.fromkeys(args.host or [h for h in HOSTS if installed(h)]))
    for host in HOSTS:
        if not args.host and host not in hosts:
            print(f"skipped {host}: pip install {HOST_PACKAGES[host]}", file=sys.stderr)
    with tempfile.TemporaryDirectory(prefix="ssp-check-") as folder:
        # the hosts get a fresh archive of the checked entries they read, never the user's file
        copy = Path(folder) / "checked" / args.system.name  # not where the vehicle goes
        package = replace(package, path=package.checked_copy(copy))
        # refuses one that breaks the contract; its layout names the forces the hosts give
        layout = FmuRunner(package.extract_vehicle(Path(folder))).layout
        package = replace(package, force_outputs=layout.force_outputs, labels=layout.labels)
        try:
            table = compare(package, hosts, Path(folder))
        except HostError as error:
            print(f"error: ssp-check: {error}", file=sys.stderr)
            return 2 if isinstance(error, PackageRefusedError) else 1
    columns = [LATE, *hosts]
    print(f"{'criterion':28s}{'drive':>12s}" + "".join(f"{c + ' - drive':>22s}" for c in columns))
    shown = [k.format(first=package.labels[0], last=package.labels[-1]) for k in SHOWN]
    for key in [*shown, *FACTS]:
        drive = table.at[key, "drive"]
        cells = "".join(f"{_difference(table.at[key, c], drive, key):>22s}" for c in columns)
        print(f"{key:28s}{drive:12.6g}{cells}")
    if out:
        write_atomically(out, table.to_csv(index_label="criterion"))
        print(f"wrote {out}")
    return 0


def _difference(value: float, drive: float, key: str) -> str:
    """Relative for criteria, absolute (in points or N) where drive's value can be ~0."""
    if key in FACTS:
        return "-" if math.isnan(value) else f"{value:.6g} {FACTS[key]}"
    if key.startswith("pd_"):
        return f"{value - drive:+.3g} points"
    return f"{(value - drive) / drive:+.2e}"
