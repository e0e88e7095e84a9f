"""Drive any contract-following vehicle FMU through fmpy over a sampled dual-track road.

The FMU is extracted once per process and its instances are created and freed per run;
re-extracting per run (as fmpy.simulate_fmu does) is the known cost this avoids. The FMI calls
go through pre-allocated ctypes arrays, which halves fmpy's per-call overhead.

FMI 2.0 and FMI 3.0 co-simulation FMUs run the same way: a run differs between the two only in
the calls of `_Fmi2` and `_Fmi3` (fmpy's FMU2Slave or FMU3Slave, how an instance is made and
initialised, and the shapes of the three calls of the hot loop).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import hashlib
import math
import shutil
import tempfile
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException, printLogMessage
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Warning,
    free,
)
from fmpy.fmi3 import FMU3Slave
from fmpy.fmi3 import printLogMessage as printLogMessage3
from fmpy.logging import addLoggerProxy

from ..runs import interrupts
from .archive import extract_checked
from .contract import (
    FMI_VERSIONS,
    MAX_ABS_CROSSFALL,
    MAX_ROAD_HEIGHT_M,
    REAL_TYPES,
    check_start_values,
    unreadable_fmu,
)
from .fmu_identity import model_identifier_problem
from .layout import RoadMode, VehicleLayout, layout_from_model
from .vehicle_file import beside, read_vehicle_file, vehicle_file_bytes

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class FmuRunError(RuntimeError):
    """The FMU failed a call during a run; the message carries its log."""


class FmuSetupError(FmuRunError):
    """The FMU could not be loaded or instantiated, or refused its parameters or set-up."""


class RunInputError(ValueError):
    """What the caller asked the runner to do is unusable (unknown names, bad road, bad step)."""


# fmpy's logger proxy (which formats the FMU's printf-style messages) keeps ONE global pointer
# to the Python logger it forwards to: the last one handed to addLoggerProxy. A per-run ctypes
# callback would leave that pointer dangling after the run, and the next FMU that logs through
# fmpy's default callbacks would crash the process. So there is one logger for the life of the
# process; it files messages under the run of its thread, or prints them as fmpy would.
# FMI 3.0 has no proxy (its messages come formatted) and fmpy keeps the callback of each
# instance; it files messages the same way.
_RUN_LOG = threading.local()


def _filed(status: int, message: bytes) -> bool:
    """File a message under the run of this thread; False when no run collects one."""
    lines = getattr(_RUN_LOG, "lines", None)
    if lines is None:
        return False
    label = _STATUS[status] if 0 <= status < len(_STATUS) else status
    lines.append(f"[{label}] {message.decode('utf-8', errors='replace')}")
    return True


def _problems(log: list[str], last: int | None = None) -> str:
    """The messages of a run's log that say why a call failed (the last `last` of them): its
    warnings and worse, not the events an FMU reports with logging on (the static loads, a
    lift-off)."""
    problems = [line for line in log if not line.startswith("[ok]")]
    return " ".join(problems[-last:] if last else problems)


def _log_to_current_run(environment, instance, status, category, message) -> None:
    if not _filed(status, message):
        printLogMessage(environment, instance, status, category, message)


def _log3_to_current_run(environment, status, category, message) -> None:
    if not _filed(status, message):
        printLogMessage3(environment, status, category, message)


_LOG_TO_CURRENT_RUN = fmi2CallbackLoggerTYPE(_log_to_current_run)


class _Fmi2:
    """What a run does in FMI 2.0 where FMI 3.0 differs."""

    slave = FMU2Slave
    #: fmpy's call that sets Reals
    set_reals = "setReal"
    #: the hot loop's calls: set the inputs, step, get the outputs
    raw = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")
    #: (fmpy call, keyword arguments) from instantiated to initialisation mode
    enter = (("setupExperiment", {"startTime": 0.0}), ("enterInitializationMode", {}))

    @staticmethod
    def instantiate(fmu: FMU2Slave) -> None:
        callbacks = fmi2CallbackFunctions()  # fmpy keeps it with the instance
        callbacks.logger = _LOG_TO_CURRENT_RUN
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))
        fmu.instantiate(callbacks=callbacks, loggingOn=True)


class _Fmi3:
    """What a run does in FMI 3.0 where FMI 2.0 differs: no event mode, no early return."""

    slave = FMU3Slave
    set_reals = "setFloat64"
    raw = ("fmi3SetFloat64", "fmi3DoStep", "fmi3GetFloat64")
    enter = (("enterInitializationMode", {"startTime": 0.0}),)

    @staticmethod
    def instantiate(fmu: FMU3Slave) -> None:
        fmu.instantiate(loggingOn=True, logMessage=_log3_to_current_run)


_FACES = dict(zip(FMI_VERSIONS, (_Fmi2, _Fmi3)))


@contextlib.contextmanager
def _collecting_log(lines: list[str]):
    previous = getattr(_RUN_LOG, "lines", None)
    _RUN_LOG.lines = lines
    try:
        yield
    finally:
        _RUN_LOG.lines = previous


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class RunResult:
    """Outputs of one run, sampled at every communication point including t = 0.

    outputs are the FMU's own, in its names and units; forces (from `FmuRunner.drive`) are the
    vertical tyre forces per wheel label [N, compression positive]."""

    time_s: np.ndarray
    outputs: dict[str, np.ndarray]
    log: list[str] = field(default_factory=list)
    forces: dict[str, np.ndarray] = field(default_factory=dict)
    #: What the run left out of what it was given (road geometry an FMU has no inputs for).
    notes: list[str] = field(default_factory=list)


class FmuRunner:
    """One vehicle FMU, extracted once, run as often as needed.

    vehicle_file maps an FMU with names of its own onto the contract; without one, the harness
    uses `<FMU name>.toml` beside the FMU if there is one, else the project's conventions
    (`layout`).
    """

    _extracted: dict[str, str] = {}

    def __init__(self, fmu_path: str | Path, vehicle_file: str | Path | None = None) -> None:
        path = Path(fmu_path)
        if not path.is_file():
            raise FileNotFoundError(f"no FMU at {path}")
        self.path = path
        self.sha256 = file_sha256(path)
        if self.sha256 not in self._extracted:  # checked first: nothing unpacks outside target
            target = tempfile.mkdtemp(prefix=f"fmu_{path.stem}_")
            atexit.register(shutil.rmtree, target, ignore_errors=True)
            self._extracted[self.sha256] = str(extract_checked(path, Path(target)))
        self.unzip_dir = self._extracted[self.sha256]
        try:
            self.md = read_model_description(self.unzip_dir, validate=False)
        except Exception as error:  # fmpy raises bare Exceptions for broken archives
            md_file = Path(self.unzip_dir) / "modelDescription.xml"
            raise FmuSetupError(unreadable_fmu(path, md_file, error)) from error
        self._check_model_identifiers()
        check_start_values(self.md, str(path))
        self._face = _FACES.get(self.md.fmiVersion)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.output_names = tuple(v.name for v in self.md.modelVariables if v.causality == "output")
        self.parameter_names = tuple(
            v.name for v in self.md.modelVariables if v.causality == "parameter"
        )
        near = beside(path)
        if vehicle_file is None and (near.exists() or near.is_symlink()):
            vehicle_file = near  # whatever it is: a folder or a dangling link is named, not passed
        self.vehicle_file = Path(vehicle_file) if vehicle_file is not None else None
        self.layout: VehicleLayout = (
            read_vehicle_file(self.vehicle_file, self.md, str(path))
            if self.vehicle_file is not None
            else layout_from_model(self.md, str(path))
        )
        #: The FMU's sha256, or with a vehicle file the sha256 of both: what results are keyed by.
        self.identity = self.sha256
        if self.vehicle_file is not None:
            both = self.sha256.encode() + vehicle_file_bytes(self.vehicle_file)
            self.identity = hashlib.sha256(both).hexdigest()
        if self._face is None or self.md.coSimulation is None:  # a vehicle file checks neither
            raise FmuSetupError(
                f"{path.name} is an FMI {self.md.fmiVersion}"
                f"{'' if self.md.coSimulation else ' model-exchange'} FMU: the harness drives"
                " FMI 2.0 and 3.0 co-simulation FMUs"
            )
        #: Static wheel loads per set-up (runs.static_wheel_loads).
        self.static_loads: dict[tuple, tuple[float, ...]] = {}

    def _check_model_identifiers(self) -> None:
        """Refuse a modelIdentifier that is no plain file name before fmpy loads the library
        binaries/<platform>/<modelIdentifier>.so: `../../tmp/x` would load /tmp/x.so."""
        md = self.md
        for interface in (md.coSimulation, md.modelExchange, md.scheduledExecution):
            identifier = getattr(interface, "modelIdentifier", None)
            if interface is not None and (problem := model_identifier_problem(identifier)):
                raise FmuSetupError(f"{self.path}: modelIdentifier {identifier!r} {problem}")

    def defaults(self) -> dict[str, float]:
        """Parameter start values from modelDescription.xml."""
        return {
            v.name: float(v.start)
            for v in self.md.modelVariables
            if v.causality == "parameter" and v.type in REAL_TYPES and v.start is not None
        }

    def _vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def run(
        self,
        road_left_m: np.ndarray,
        road_right_m: np.ndarray,
        step_s: float,
        parameters: Mapping[str, float] | None = None,
        outputs: Sequence[str] | None = None,
    ) -> RunResult:
        """Feed the road heights under the first axle of an FMU that takes them there (the
        two-axle contract), one sample per communication step; parameters and outputs in the
        FMU's names. Sample k is held over [k*step_s, (k+1)*step_s]; see run_inputs."""
        left = np.ascontiguousarray(road_left_m, dtype=float)
        right = np.ascontiguousarray(road_right_m, dtype=float)
        if left.shape != right.shape or left.ndim != 1 or left.size == 0:
            raise RunInputError(
                f"road tracks must be equal-length 1-D arrays, got {left.shape} and {right.shape}"
            )
        if self.layout.mode is not RoadMode.FIRST_AXLE:
            raise RunInputError(
                f"{self.path.name} takes the road under each wheel ({self.layout.source}):"
                " drive it with FmuRunner.drive"
            )
        scale = self.layout.road_to_si  # m -> the FMU's unit
        return self.run_inputs(
            self.layout.first_axle_inputs,
            np.column_stack([left, right]) / scale,
            step_s,
            parameters,
            outputs,
            road_to_si=scale,
        )

    def drive(
        self,
        road_left_m: np.ndarray,
        road_right_m: np.ndarray,
        step_s: float,
        speed_m_s: float,
        crossfall: float,
        overrides: Mapping[str, float] | None = None,
        outputs: Sequence[str] = (),
        geometry: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> RunResult:
        """Drive the vehicle over the road under its first axle (one sample per step, spacing =
        speed x step) at a speed [m/s] and crossfall [1], whatever its layout: the result's
        forces are per wheel label in N. overrides are FMU parameters in its own names.

        geometry: the road's crossfall [1] (added to `crossfall`) and path curvature [1/m]
        under the first axle, one value per road sample; an FMU without geometry inputs runs
        without them, and the result's notes say so."""
        layout = self.layout
        parameters = layout.fmu_parameters(speed_m_s, crossfall, overrides or {})
        self.check_parameters(parameters)
        values = {**self.defaults(), **parameters}
        road = layout.road_matrix(road_left_m, road_right_m, speed_m_s * step_s, crossfall, values)
        inputs = layout.road_inputs
        notes = []
        if geometry is not None:
            columns = _geometry_columns(geometry, road.shape[0], crossfall)
            if layout.geometry_inputs is not None:
                road = np.column_stack([road, *columns])
                inputs = (*inputs, *layout.geometry_inputs)
            elif note := layout.ignored_geometry(*columns):
                notes.append(note)
        wanted = [*layout.force_outputs, *(n for n in outputs if n not in layout.force_outputs)]
        result = self.run_inputs(
            inputs,
            road,
            step_s,
            parameters,
            wanted,
            road_to_si=layout.road_to_si,
            heights=len(layout.road_inputs),
        )
        result.forces = layout.wheel_forces(result.outputs)
        result.notes = notes
        return result

    def run_inputs(
        self,
        inputs: Sequence[str],
        road: np.ndarray,
        step_s: float,
        parameters: Mapping[str, float] | None = None,
        outputs: Sequence[str] | None = None,
        road_to_si: float = 1.0,
        heights: int | None = None,
    ) -> RunResult:
        """Feed road[k] (one column per input, FMU units; road_to_si converts to m) over step k.

        heights: how many leading columns are road heights (checked as such; default all);
        the rest (road geometry) go to the FMU as they are.

        The outputs are read at every communication point, so each array has len(road) + 1
        values. Any FMI call that does not return OK (or warning) fails the run with the FMU's
        log; so does Ctrl-C, between two steps (`interrupts`), so that no half-done call ever
        yields numbers.
        """
        road = np.ascontiguousarray(road, dtype=float)
        if road.ndim != 2 or road.shape[1] != len(inputs) or road.shape[0] == 0:
            raise RunInputError(
                f"the road must be one column per input ({len(inputs)}), got shape {road.shape}"
            )
        for column, name in enumerate(inputs[:heights]):
            track = road[:, column]
            bad = ~(np.abs(track * road_to_si) <= MAX_ROAD_HEIGHT_M)
            if bad.any():
                index = int(np.argmax(bad))
                raise RunInputError(
                    f"{name} sample {index} is {track[index] * road_to_si} m: road heights must"
                    f" be finite and within +-{MAX_ROAD_HEIGHT_M:g} m"
                )
        if not (np.isfinite(step_s) and step_s > 0):
            raise RunInputError(f"communication step must be > 0 s, got {step_s}")
        names = tuple(outputs) if outputs is not None else self.output_names
        unknown = [n for n in (*names, *inputs) if n not in self.variables]
        if unknown:
            raise RunInputError(f"{self.path.name} has no variable named {', '.join(unknown)}")
        parameters = dict(parameters or {})
        self.check_parameters(parameters)

        log: list[str] = []
        face = self._face
        n = road.shape[0]
        samples = np.empty((n + 1, len(names)))
        with interrupts.deferred(), _collecting_log(log):
            try:
                fmu = face.slave(
                    guid=self.md.guid,
                    unzipDirectory=self.unzip_dir,
                    modelIdentifier=self.md.coSimulation.modelIdentifier,
                    instanceName=self.path.stem,
                )
            except Exception as error:  # fmpy raises bare Exceptions for a library it cannot load
                raise FmuSetupError(f"{self.path.name}: {error}") from error
            try:
                face.instantiate(fmu)
            except Exception as error:
                fmu.freeLibrary()
                raise FmuSetupError(
                    f"{self.path.name} failed to instantiate: {_problems(log) or error}"
                ) from error
            initialised = False
            try:
                for function, arguments in face.enter:
                    self._call(fmu, log, function, **arguments)
                if parameters:
                    self._call(
                        fmu,
                        log,
                        face.set_reals,
                        [self._vr(k) for k in parameters],
                        [float(v) for v in parameters.values()],
                        what="rejected a parameter",
                        error=FmuSetupError,
                    )
                self._call(fmu, log, face.set_reals, [self._vr(i) for i in inputs], list(road[0]))
                self._call(
                    fmu,
                    log,
                    "exitInitializationMode",
                    what="rejected its set-up",
                    error=FmuSetupError,
                )
                initialised = True
                self._loop(fmu, inputs, road, step_s, names, samples, log)
            finally:
                if initialised:
                    with contextlib.suppress(Exception):  # already failing: free it regardless
                        fmu.terminate()
                fmu.freeInstance()  # fmpy unloads the library here too
        bad = ~np.isfinite(samples)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise FmuRunError(
                f"{self.path.name} returned a non-finite {names[col]} at t = {row * step_s:.6g} s"
            )
        return RunResult(
            time_s=np.arange(n + 1) * step_s, outputs=dict(zip(names, samples.T)), log=log
        )

    def check_setup(
        self,
        speed_m_s: float,
        crossfall: float,
        overrides: Mapping[str, float] | None = None,
        geometry: tuple[float, float] | None = None,
    ) -> RunResult:
        """Raise what drive() would raise for this set-up, at the cost of one 1 ms step; the
        result's forces at t = 0 are the static wheel loads on a level road with the crossfall
        (and the road geometry (crossfall [1], curvature [1/m]) at the start, if given).

        A static load at or below 0 N is refused: a vehicle that stands carries its weight on
        every wheel, so the sign (force_sign) or the output is wrong."""
        initial = None if geometry is None else tuple(np.array([float(g)]) for g in geometry)
        result = self.drive(
            np.zeros(1), np.zeros(1), 1e-3, speed_m_s, crossfall, overrides, geometry=initial
        )
        standing = {label: float(force[0]) for label, force in result.forces.items()}
        label = min(standing, key=standing.get)
        if standing[label] <= 0.0:
            raise FmuSetupError(
                f"{self.path.name}: the static load of wheel {label} is {standing[label]:.6g} N"
                f" ({self.layout.source}); a standing vehicle presses on every wheel: check the"
                " force outputs and force_sign (-1 where the FMU reports compression as negative)"
            )
        return result

    def check_parameters(self, parameters: Mapping[str, float]) -> None:
        """Refuse names the FMU has no parameter for, and non-numbers, naming them."""
        unknown = [
            n
            for n in parameters
            if self.variables.get(n) is None or self.variables[n].causality != "parameter"
        ]
        if unknown:
            known = ", ".join(self.parameter_names)
            raise RunInputError(
                f"{self.path.name} has no parameter named {', '.join(unknown)} (it has: {known})"
            )
        for name, value in parameters.items():
            if not math.isfinite(value):
                raise RunInputError(f"parameter {name} = {value} is not a finite number")

    def _call(
        self, fmu, log: list[str], function: str, *args, what: str = "", error=FmuRunError, **kw
    ):
        """One fmpy call; a non-OK status becomes `error` with the FMU's own log."""
        try:
            return getattr(fmu, function)(*args, **kw)
        except FMICallException as failure:
            raise error(
                f"{self.path.name} {what or function + ' failed'}:"
                f" {_problems(log) or _STATUS[failure.status]}"
            ) from failure

    def _loop(self, fmu, inputs, road, step_s, names, samples, log) -> None:
        """The hot loop: raw FMI calls, every status checked. The road heights are read from,
        and the outputs written into, one buffer each by pointer offset: no per-step copies."""
        # Fresh function objects without argtypes, fed ctypes values of the exact C types: no
        # per-call conversion (fmpy's own objects check and convert every argument).
        component = ctypes.c_void_p(fmu.component)
        set_real, do_step, get_real = (fmu.dll[f] for f in self._face.raw)
        setter, getter = (f"{f[4].lower()}{f[5:]}" for f in self._face.raw[::2])  # setReal, ...
        width = len(inputs)
        in_vr = (ctypes.c_uint * width)(*[self._vr(name) for name in inputs])
        road_c = ctypes.c_double.from_buffer(road)  # the first height; byref offsets reach the rest
        m = len(names)
        out_vr = (ctypes.c_uint * m)(*[self._vr(k) for k in names])
        samples_c = ctypes.c_double.from_buffer(samples)
        byref, pending = ctypes.byref, interrupts.pending
        row = 8 * m  # bytes per sample

        def failed(call: str, status: int, k: int, why: str = "") -> FmuRunError:
            label = _STATUS[status] if 0 <= status < 6 else status
            return FmuRunError(
                f"{self.path.name} {call} at t = {k * step_s:.6g} s returned {label}{why}:"
                f" {_problems(log, last=3)}"
            )

        n_in, n_out, step = ctypes.c_size_t(width), ctypes.c_size_t(m), ctypes.c_double(step_s)
        in_row = 8 * width  # bytes per road sample
        time_s, n = ctypes.c_double, road.shape[0]
        # One loop per FMI version (fmi2Warning = fmi3Warning = 1): their calls differ in their
        # arguments, and one loop that unpacked the difference into each call cost 12 % of a
        # native step more.
        if self._face is _Fmi2:
            status = get_real(component, out_vr, n_out, byref(samples_c))
            if status > fmi2Warning:
                raise failed(getter, status, 0)
            for k in range(n):
                if pending():
                    raise interrupts.Interrupted
                status = set_real(component, in_vr, n_in, byref(road_c, in_row * k))
                if status > fmi2Warning:
                    raise failed(setter, status, k)
                status = do_step(component, time_s(k * step_s), step, 1)
                if status > fmi2Warning:
                    raise failed("doStep", status, k)
                status = get_real(component, out_vr, n_out, byref(samples_c, row * (k + 1)))
                if status > fmi2Warning:
                    raise failed(getter, status, k + 1)
            return
        # FMI 3.0: the number of values follows the values; doStep answers through pointers
        # (event handling and early return are off: only terminateSimulation can be set).
        no_prior_state, event, terminate, early = (ctypes.c_bool(v) for v in (1, 0, 0, 0))
        last_time = ctypes.c_double()
        event_p, terminate_p, early_p, last_p = map(byref, (event, terminate, early, last_time))
        status = get_real(component, out_vr, n_out, byref(samples_c), n_out)
        if status > fmi2Warning:
            raise failed(getter, status, 0)
        for k in range(n):
            if pending():
                raise interrupts.Interrupted
            status = set_real(component, in_vr, n_in, byref(road_c, in_row * k), n_in)
            if status > fmi2Warning:
                raise failed(setter, status, k)
            status = do_step(
                component,
                time_s(k * step_s),
                step,
                no_prior_state,
                event_p,
                terminate_p,
                early_p,
                last_p,
            )
            if status > fmi2Warning:
                raise failed("doStep", status, k)
            if terminate:
                raise failed("doStep", status, k, ", asking to terminate the simulation")
            status = get_real(component, out_vr, n_out, byref(samples_c, row * (k + 1)), n_out)
            if status > fmi2Warning:
                raise failed(getter, status, k + 1)


def _geometry_columns(geometry, samples: int, crossfall: float) -> tuple[np.ndarray, np.ndarray]:
    """(crossfall, curvature) as float arrays of one value per road sample, or RunInputError
    (also where the road's crossfall with the set-up's passes the models' 15 %)."""
    columns = tuple(np.ascontiguousarray(c, dtype=float) for c in geometry)
    if len(columns) != 2 or any(c.shape != (samples,) for c in columns):
        shapes = ", ".join(str(c.shape) for c in columns)
        raise RunInputError(
            f"road geometry must be two arrays (crossfall, curvature) of {samples} samples, one"
            f" per road sample; got {shapes}"
        )
    for name, values in zip(("crossfall", "curvature"), columns):
        if not np.all(np.isfinite(values)):
            index = int(np.argmax(~np.isfinite(values)))
            raise RunInputError(f"road {name} sample {index} is {values[index]}: not a number")
    total = crossfall + columns[0]
    if np.any(np.abs(total) > MAX_ABS_CROSSFALL):
        index = int(np.argmax(np.abs(total) > MAX_ABS_CROSSFALL))
        raise RunInputError(
            f"the road's crossfall {columns[0][index]:g} at sample {index} with the set-up's"
            f" {crossfall:g} is {total[index]:g}, beyond the models' +-{MAX_ABS_CROSSFALL:g}"
        )
    return columns


def communication_step(spacing_m: float, speed_m_s: float) -> float:
    """One road sample per step: spacing / speed [s]."""
    if not (spacing_m > 0 and speed_m_s > 0 and math.isfinite(spacing_m / speed_m_s)):
        raise ValueError(f"spacing {spacing_m} m and speed {speed_m_s} m/s must be > 0")
    return spacing_m / speed_m_s
