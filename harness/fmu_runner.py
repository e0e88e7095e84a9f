"""Drive any contract-following vehicle FMU through fmpy over a sampled dual-track road.

The FMU is extracted once per process and its instances are created and freed per run;
re-extracting per run (as fmpy.simulate_fmu does) is the known cost this avoids. The FMI calls
go through pre-allocated ctypes arrays, which halves fmpy's per-call overhead.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2OK,
    free,
)
from fmpy.logging import addLoggerProxy

from .contract import ROAD_INPUTS, check_contract

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


class FmuRunError(RuntimeError):
    """The FMU refused a parameter, an input, or a step; the message carries its log."""


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class RunResult:
    """Outputs of one run, sampled at every communication point including t = 0."""

    time_s: np.ndarray
    outputs: dict[str, np.ndarray]
    log: list[str] = field(default_factory=list)


class FmuRunner:
    """One vehicle FMU, extracted once, run as often as needed."""

    _extracted: dict[str, str] = {}

    def __init__(self, fmu_path: str | Path) -> None:
        path = Path(fmu_path)
        if not path.is_file():
            raise FileNotFoundError(f"no FMU at {path}")
        self.path = path
        self.sha256 = file_sha256(path)
        try:
            self.md = read_model_description(str(path), validate=False)
        except Exception as error:  # fmpy raises bare Exceptions for broken archives
            raise FmuRunError(f"{path} is not a readable FMU: {error}") from error
        self.contract = check_contract(self.md, str(path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.output_names = tuple(v.name for v in self.md.modelVariables if v.causality == "output")
        if self.sha256 not in self._extracted:
            target = tempfile.mkdtemp(prefix=f"fmu_{path.stem}_")
            self._extracted[self.sha256] = extract(str(path), unzipdir=target)
        self.unzip_dir = self._extracted[self.sha256]

    def defaults(self) -> dict[str, float]:
        """Parameter start values from modelDescription.xml."""
        return {
            v.name: float(v.start)
            for v in self.md.modelVariables
            if v.causality == "parameter" and v.type == "Real" and v.start is not None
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
        """Feed the front-axle road heights, one sample per communication step.

        Sample k is held over [k*step_s, (k+1)*step_s]; the outputs are read at every
        communication point, so each array has len(road) + 1 values.
        """
        left = np.ascontiguousarray(road_left_m, dtype=float)
        right = np.ascontiguousarray(road_right_m, dtype=float)
        if left.shape != right.shape or left.ndim != 1 or left.size == 0:
            raise ValueError(
                f"road tracks must be equal-length 1-D arrays, got {left.shape} and {right.shape}"
            )
        if not (np.isfinite(step_s) and step_s > 0):
            raise ValueError(f"communication step must be > 0 s, got {step_s}")
        names = tuple(outputs) if outputs is not None else self.output_names
        unknown = [n for n in names if n not in self.variables]
        if unknown:
            raise ValueError(f"{self.path.name} has no output named {', '.join(unknown)}")
        parameters = dict(parameters or {})
        unknown = [
            n
            for n in parameters
            if self.variables.get(n) is None or self.variables[n].causality != "parameter"
        ]
        if unknown:
            raise ValueError(f"{self.path.name} has no parameter named {', '.join(unknown)}")

        log: list[str] = []

        def logger(_env, _instance, status, _category, message):
            log.append(f"[{_STATUS[status] if 0 <= status < 6 else status}] {message.decode()}")

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(callbacks))
        fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.path.stem,
        )
        n = left.size
        samples = np.empty((n + 1, len(names)))
        try:
            fmu.instantiate(callbacks=callbacks, loggingOn=True)
        except Exception as error:
            raise FmuRunError(f"{self.path.name} failed to instantiate: {error}") from error
        instantiated = True
        try:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            if parameters:
                fmu.setReal(
                    [self._vr(k) for k in parameters], [float(v) for v in parameters.values()]
                )
            fmu.setReal([self._vr(ROAD_INPUTS[0]), self._vr(ROAD_INPUTS[1])], [left[0], right[0]])
            try:
                fmu.exitInitializationMode()
            except Exception as error:
                instantiated = not _is_fatal(error)
                raise FmuRunError(
                    f"{self.path.name} rejected its set-up: {' '.join(log) or error}"
                ) from error
            self._loop(fmu, left, right, step_s, names, samples, log)
        finally:
            if instantiated:
                with contextlib.suppress(Exception):  # already failing: free it regardless
                    fmu.terminate()
            fmu.freeInstance()
            fmu.freeLibrary()
        bad = ~np.isfinite(samples)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise FmuRunError(
                f"{self.path.name} returned a non-finite {names[col]} at t = {row * step_s:.6g} s"
            )
        return RunResult(
            time_s=np.arange(n + 1) * step_s, outputs=dict(zip(names, samples.T)), log=log
        )

    def _loop(self, fmu, left, right, step_s, names, samples, log) -> None:
        """The hot loop: raw fmi2 calls on pre-allocated arrays."""
        component = fmu.component
        raw = fmu._functions  # the bare ctypes functions, without fmpy's per-call checks
        set_real, do_step, get_real = raw["fmi2SetReal"], raw["fmi2DoStep"], raw["fmi2GetReal"]
        in_vr = (ctypes.c_uint * 2)(self._vr(ROAD_INPUTS[0]), self._vr(ROAD_INPUTS[1]))
        in_val = (ctypes.c_double * 2)()
        m = len(names)
        out_vr = (ctypes.c_uint * m)(*[self._vr(k) for k in names])
        out_val = (ctypes.c_double * m)()
        view = np.ctypeslib.as_array(out_val)
        get_real(component, out_vr, m, out_val)
        samples[0] = view
        for k in range(left.size):
            in_val[0] = left[k]
            in_val[1] = right[k]
            set_real(component, in_vr, 2, in_val)
            status = do_step(component, k * step_s, step_s, 1)
            if status != fmi2OK:
                raise FmuRunError(
                    f"{self.path.name} doStep at t = {k * step_s:.6g} s returned"
                    f" {_STATUS[status] if 0 <= status < 6 else status}: {' '.join(log[-3:])}"
                )
            get_real(component, out_vr, m, out_val)
            samples[k + 1] = view


def _is_fatal(error: Exception) -> bool:
    return "fatal" in str(error).lower()


def communication_step(spacing_m: float, speed_m_s: float) -> float:
    """One road sample per step: spacing / speed [s]."""
    if not (spacing_m > 0 and speed_m_s > 0 and math.isfinite(spacing_m / speed_m_s)):
        raise ValueError(f"spacing {spacing_m} m and speed {speed_m_s} m/s must be > 0")
    return spacing_m / speed_m_s
