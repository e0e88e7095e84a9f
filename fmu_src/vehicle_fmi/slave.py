"""The FMI face every vehicle FMU of the project shares, written once (as in Reference-FMUs).

A model is a physics package plus a short FMU script whose class derives from VehicleSlave and
names its parameter table, its libraries and how to build its stepper. This class maps the
interface contract (README, "Interface contract") onto FMI variables and checks what a master
hands in: fixed parameters, road heights, step sizes, call order. The FMU's binary
(fmu_src/bridge) turns an exception raised here into fmi2Error with the exception's message
logged, and leaves the instance usable; do_step returns False (fmi2Discard) for a step whose
result it refuses, the state left as before the step.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from pathlib import Path

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Real

from .fmi_xml import LOG_CATEGORIES, complete_model_description, make_reproducible
from .parameters import MAX_ABS_CROSSFALL, ParameterSpec
from .road_geometry import MAX_ABS_CURVATURE_1_M
from .stepper import MAX_ROAD_HEIGHT_M, ExactStepper, StepError

TYRE_OUTPUTS = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")
#: The road heights under the first axle, the inputs of every vehicle.
ROAD_INPUTS = ("road_left", "road_right")
DIAGNOSTIC_OUTPUTS = (
    ("roll_s", "rad", "sprung-mass roll angle, ISO 8855 (+ = right side down)"),
    ("pitch_s", "rad", "sprung-mass pitch angle (+ = nose down)"),
    ("roll_uf", "rad", "front axle roll angle"),
    ("roll_ur", "rad", "rear axle roll angle"),
    ("Fy_f", "N", "front axle lateral tyre force (+ = left), crossfall reaction included"),
    ("Fy_r", "N", "rear axle lateral tyre force (+ = left), crossfall reaction included"),
    ("M_arb_f", "N.m", "front anti-roll bar moment"),
    ("M_arb_r", "N.m", "rear anti-roll bar moment"),
)
LIFTOFF_OUTPUT = ("liftoff_time", "s", "time during which at least one wheel was off the road")
#: The road geometry inputs (name, unit, description), after the outputs so that the value
#: references of the older variables stay as they were.
GEOMETRY_INPUTS = (
    (
        "road_crossfall",
        "1",
        "road crossfall under the first axle, + = left side lower, added to the parameter"
        " 'crossfall' (each axle sees it at its own station)",
    ),
    (
        "road_curvature",
        "1/m",
        "path curvature under the first axle, + = curving left: lateral acceleration"
        " speed^2 * curvature toward the centre (each axle sees it at its own station)",
    ),
)


class FixedParameterError(ValueError):
    """A master tried to change a fixed parameter after initialisation."""


class VehicleSlave(Fmi2Slave):
    """A vehicle under the interface contract; subclasses say which model it is."""

    author = "road-damage toolkit"
    license = "MIT"
    version = "1.0.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=4.5e-4)
    log_categories = LOG_CATEGORIES
    #: The model's parameter table, one fixed FMI parameter per entry.
    parameters: tuple[ParameterSpec, ...] = ()
    #: The packages of fmu_src/ the model imports (the FMU ships them; its GUID hashes them).
    libraries: tuple[str, ...] = ()
    #: Descriptions replacing DIAGNOSTIC_OUTPUTS' for outputs the model has no physics for.
    absent_diagnostics: Mapping[str, str] = {}
    #: Parameters -> the model's stepper; raises ParameterError for a set-up it refuses.
    make_stepper: Callable[[Mapping[str, float]], ExactStepper]
    #: What the road inputs are the heights under (their descriptions).
    road_input_wheels = ("front left", "front right")

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.units: dict[str, str] = {}
        self._stepping = False  # after fmi2ExitInitializationMode
        self._airborne = False  # a wheel was off the road in the last step
        # The stepper for the current parameters and initial road, built on demand before
        # stepping starts (so outputs read in initialisation mode are the static loads).
        self._sim: ExactStepper | None = None

        self.road_left = 0.0
        self.road_right = 0.0
        left_wheel, right_wheel = self.road_input_wheels
        self._register("road_left", "m", f"road height under the {left_wheel} wheel", "input")
        self._register("road_right", "m", f"road height under the {right_wheel} wheel", "input")
        self._input_vrs = list(self.vars)  # [road_left, road_right]
        self._parameter_vrs: dict[int, str] = {}
        for spec in self.parameters:
            setattr(self, spec.name, spec.default)
            vr = len(self.vars)
            self.register_variable(
                Real(
                    spec.name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=spec.description,
                )
            )
            self.units[spec.name] = spec.unit
            self._parameter_vrs[vr] = spec.name
        # Outputs live in one list that do_step replaces whole: [Fz(4), diagnostics(8), lift-off].
        outputs, diagnostics = self._tyre_output_specs(), self._diagnostic_specs()
        self._values = [0.0] * (len(outputs) + len(diagnostics) + 1)
        self._output_slot: dict[int, int] = {}
        for slot, (name, unit, text) in enumerate([*outputs, *diagnostics, LIFTOFF_OUTPUT]):
            self._output_slot[len(self.vars)] = slot
            self._register(name, unit, text, "output", getter=self._slot_getter(slot))
        self.road_crossfall = 0.0
        self.road_curvature = 0.0
        for name, unit, text in GEOMETRY_INPUTS:
            self._input_vrs.append(len(self.vars))
            self._register(name, unit, text, "input")
        self._height_vrs = self._input_vrs[:2]
        # The crossfall the equations are built for: the parameter plus the initial input.
        self._initial_road_crossfall = 0.0

    def _tyre_output_specs(self) -> list[tuple[str, str, str]]:
        """(name, unit, description) of the vertical tyre-force outputs, in output order."""
        return [(name, "N", f"{_wheel(name)} vertical tyre force, >= 0") for name in TYRE_OUTPUTS]

    def _diagnostic_specs(self) -> list[tuple[str, str, str]]:
        """(name, unit, description) of the diagnostic outputs after the tyre forces."""
        return [
            (name, unit, self.absent_diagnostics.get(name, text))
            for name, unit, text in DIAGNOSTIC_OUTPUTS
        ]

    def _data_files(self) -> list[Path]:
        """Files besides the Python sources that the model reads (hashed into the GUID)."""
        return []

    def _register(self, name: str, unit: str, description: str, causality: str, getter=None):
        output = causality == "output"
        self.register_variable(
            Real(
                name,
                causality=Fmi2Causality[causality],
                variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated if output else None,
                description=description,
                getter=getter,
            )
        )
        self.units[name] = unit

    def _slot_getter(self, slot: int):
        def getter() -> float:
            self._ensure_prepared()
            return self._values[slot]

        return getter

    def _ranges(self) -> dict[str, tuple[float, float]]:
        """The values each range-checked variable takes (modelDescription's min and max): a
        parameter's plausible range, the crossfall's small-angle limit, the road heights and
        curvature a step takes."""
        specs = self.parameters
        ranges = {s.name: (s.plausible.low, s.plausible.high) for s in specs if s.plausible}
        ranges["crossfall"] = (-MAX_ABS_CROSSFALL, MAX_ABS_CROSSFALL)
        ranges.update({name: (-MAX_ROAD_HEIGHT_M, MAX_ROAD_HEIGHT_M) for name in ROAD_INPUTS})
        ranges["road_curvature"] = (-MAX_ABS_CURVATURE_1_M, MAX_ABS_CURVATURE_1_M)
        return ranges

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        complete_model_description(root, self.units, self._ranges())
        script = Path(inspect.getfile(type(self))).resolve()
        packages = [Path(__file__).resolve().parent]  # this package, then the model's
        packages += [script.parent / name for name in self.libraries]
        sources = [script, *(p for d in packages for p in d.glob("*.py")), *self._data_files()]
        make_reproducible(root, sources)
        return root

    # ----- values in and out -------------------------------------------------------------------
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if self._stepping:  # the per-step calls: road heights, with or without the geometry
            if vrs == self._input_vrs:
                self.road_left, self.road_right, self.road_crossfall, self.road_curvature = values
                return
            if vrs == self._height_vrs:
                self.road_left, self.road_right = values
                return
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None:
                raise KeyError(f"no variable with value reference {vr}")
            if var.causality == Fmi2Causality.output:
                raise ValueError(f"'{var.name}' is an output and cannot be set")
            if self._stepping and vr in self._parameter_vrs:
                raise FixedParameterError(
                    f"parameter '{var.name}' is fixed and cannot be changed after"
                    " initialisation; the instance goes on with its old value"
                )
        for vr, value in zip(vrs, values):
            setattr(self, self.vars[vr].name, float(value))
        if not self._stepping:
            self._sim = None  # the set-up changed: the static state is computed anew

    def get_real(self, vrs: list[int]) -> list[float]:
        values, slots = self._values, self._output_slot
        if self._stepping:
            try:
                return [values[slots[vr]] for vr in vrs]
            except KeyError:
                pass
        unknown = [vr for vr in vrs if vr not in self.vars]
        if unknown:  # in set_real's words, as the native FMUs say it for both
            raise KeyError(f"no variable with value reference {unknown[0]}")
        return super().get_real(vrs)

    # ----- FMI life cycle -------------------------------------------------------------------
    def _ensure_prepared(self) -> None:
        """Build the simulator for the current set-up, at rest on the initial road.

        Raises ParameterError naming the parameter when the set-up is refused.
        """
        if self._stepping or self._sim is not None:
            return
        left, right = self.road_left, self.road_right
        for name, height in (("road_left", left), ("road_right", right)):
            if not abs(height) <= MAX_ROAD_HEIGHT_M:
                raise ValueError(
                    f"initial {name} = {height} m is not a road height (finite, within"
                    f" +-{MAX_ROAD_HEIGHT_M:g} m)"
                )
        values = {spec.name: getattr(self, spec.name) for spec in self.parameters}
        crossfall, curvature = self.road_crossfall, self.road_curvature
        if problem := geometry_problem(values["crossfall"], crossfall, curvature, initial=True):
            raise ValueError(f"initial {problem}")
        values["crossfall"] += crossfall  # the operating point: exact there, linear about it
        sim = type(self).make_stepper(values)
        sim.start(left, right, 0.0, curvature)
        self._initial_road_crossfall = crossfall
        self._sim = sim
        self._values = sim.outputs

    def exit_initialization_mode(self) -> None:
        self._ensure_prepared()
        self._stepping = True
        loads = zip(self._tyre_output_specs(), self._values)
        self.log(f"static wheel loads: {', '.join(f'{n} = {f!r} N' for (n, _, _), f in loads)}")

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One step (the binary calls it in step-complete state only, fmi2_states.h)."""
        if not (math.isfinite(step_size) and step_size > 0.0):  # FMI 2.0 requires > 0
            raise ValueError(f"communication step must be a finite number > 0 s, got {step_size}")
        left, right = self.road_left, self.road_right
        if not (abs(left) <= MAX_ROAD_HEIGHT_M and abs(right) <= MAX_ROAD_HEIGHT_M):
            self.log(
                f"road input at t = {current_time} s is not a road height (road_left = {left},"
                f" road_right = {right}; finite and within +-{MAX_ROAD_HEIGHT_M:g} m);"
                " step discarded, outputs hold their last values",
                Fmi2Status.discard,
            )
            return False
        crossfall, curvature = self.road_crossfall, self.road_curvature
        if problem := geometry_problem(self.crossfall, crossfall, curvature):
            self.log(
                f"at t = {current_time} s: {problem}; step discarded, outputs hold their last"
                " values",
                Fmi2Status.discard,
            )
            return False
        sim = self._sim
        try:
            sim.step(
                current_time,
                step_size,
                left,
                right,
                crossfall - self._initial_road_crossfall,
                curvature,
            )
        except StepError as error:
            self.log(f"{error}; step discarded, outputs hold their last values", Fmi2Status.discard)
            return False
        airborne = sim.outputs[-1] > self._values[-1]  # liftoff_time grew
        self._values = sim.outputs
        if airborne != self._airborne:
            end = current_time + step_size
            self.log(
                f"lift-off: a wheel left the road in the step from t = {current_time!r} s to"
                f" {end!r} s"
                if airborne
                else f"landing: every wheel is on the road again by t = {end!r} s"
            )
            self._airborne = airborne
        return True


def geometry_problem(
    parameter: float, crossfall: float, curvature: float, initial: bool = False
) -> str | None:
    """Why the road geometry inputs cannot be taken (None if they can). At initialisation a
    road_crossfall of 0 leaves the parameter to the model's own check, which names it; in a
    step the sum is checked whatever the input."""
    if not (initial and crossfall == 0.0) and not (
        math.isfinite(crossfall) and abs(parameter + crossfall) <= MAX_ABS_CROSSFALL
    ):
        return (
            f"road_crossfall = {crossfall} with the parameter crossfall = {parameter} is not a"
            f" crossfall the model takes (finite, their sum within +-{MAX_ABS_CROSSFALL})"
        )
    if not (math.isfinite(curvature) and abs(curvature) <= MAX_ABS_CURVATURE_1_M):
        return (
            f"road_curvature = {curvature} 1/m is not a path curvature the model takes (finite,"
            f" within +-{MAX_ABS_CURVATURE_1_M} 1/m: radius 10 m or more)"
        )
    return None


def _wheel(name: str) -> str:
    """'Fz_fl' -> 'front left'."""
    axle = {"f": "front", "r": "rear"}[name[3]]
    return f"{axle} {'left' if name[4] == 'l' else 'right'}"


class MultiAxleSlave(VehicleSlave):
    """A vehicle with N axles (vehicle_fmi.multi_stepper): road heights under the first axle
    in, `Fz_<i>l`, `Fz_<i>r` per axle (a dual pair is one wheel station) and the model's
    diagnostics out. The FMU script names them with the model's parameter table."""

    road_input_wheels = ("first axle's left", "first axle's right")
    #: (name, unit, description) of the wheel-force outputs, axle 1 left, right, ...
    wheel_outputs: tuple[tuple[str, str, str], ...] = ()
    #: (name, unit, description) of the diagnostic outputs after them.
    diagnostic_outputs: tuple[tuple[str, str, str], ...] = ()
    #: Data files the model reads (e.g. its parameter file), hashed into the GUID.
    data_files: tuple[str, ...] = ()

    def _tyre_output_specs(self) -> list[tuple[str, str, str]]:
        return list(self.wheel_outputs)

    def _diagnostic_specs(self) -> list[tuple[str, str, str]]:
        return list(self.diagnostic_outputs)

    def _data_files(self) -> list[Path]:
        return [Path(p) for p in self.data_files]
