"""Truck9DoF: the dissertation's 9-DoF pitch-roll 4x2 truck as an FMI 2.0 co-simulation slave.

The interface contract (README, "Interface contract") is what every vehicle FMU of the project
exposes. The physics lives in `truck9dof_lib`; this module maps it onto FMI variables, checks
inputs and parameters, and never raises inside `do_step` (pythonfmu turns that into fmi2Fatal).
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Real
from truck9dof_lib.fmi_xml import add_units_and_initial_unknowns, make_reproducible
from truck9dof_lib.parameters import DEFAULTS, PARAMETERS, ParameterError
from truck9dof_lib.simulator import Truck9DoFSimulator

TYRE_OUTPUTS = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")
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


class Truck9DoF(Fmi2Slave):
    """9-DoF pitch-roll 4x2 truck on a dual-track road with crossfall."""

    author = "road-damage toolkit"
    description = (
        "9-DoF pitch-roll 4x2 truck (Steenkamp 2021) on a dual-track road with crossfall;"
        " inputs: road heights under the front wheels; outputs: vertical tyre forces"
    )
    license = "MIT"
    version = "1.0.0"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=4.5e-4)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.units: dict[str, str] = {}
        self._initialised = False
        self._config_error = ""
        self._sim: Truck9DoFSimulator | None = None

        self.road_left = 0.0
        self.road_right = 0.0
        self._register(
            "road_left", "m", "road height under the front left wheel", Fmi2Causality.input
        )
        self._register(
            "road_right", "m", "road height under the front right wheel", Fmi2Causality.input
        )
        for spec in PARAMETERS:
            setattr(self, spec.name, spec.default)
            self.register_variable(
                Real(
                    spec.name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=spec.description,
                    setter=self._parameter_setter(spec.name),
                )
            )
            self.units[spec.name] = spec.unit
        # Output values live in one list that do_step replaces whole (one assignment per step
        # instead of twelve); each output variable reads its slot.
        self._values = [0.0] * (len(TYRE_OUTPUTS) + len(DIAGNOSTIC_OUTPUTS))
        for index, name in enumerate(TYRE_OUTPUTS):
            side = {"f": "front", "r": "rear"}[name[3]] + (" left" if name[4] == "l" else " right")
            self._register(
                name,
                "N",
                f"{side} vertical tyre force, >= 0",
                Fmi2Causality.output,
                getter=self._slot(index),
            )
        for index, (name, unit, text) in enumerate(DIAGNOSTIC_OUTPUTS, start=len(TYRE_OUTPUTS)):
            self._register(name, unit, text, Fmi2Causality.output, getter=self._slot(index))
        self.liftoff_time = 0.0
        self._register(
            "liftoff_time",
            "s",
            "time during which at least one wheel was off the road",
            Fmi2Causality.output,
        )

    def _register(
        self, name: str, unit: str, description: str, causality: Fmi2Causality, getter=None
    ) -> None:
        output = causality == Fmi2Causality.output
        self.register_variable(
            Real(
                name,
                causality=causality,
                variability=Fmi2Variability.continuous,
                initial=Fmi2Initial.calculated if output else None,
                description=description,
                getter=getter,
            )
        )
        self.units[name] = unit

    def _slot(self, index: int):
        return lambda: self._values[index]

    def _parameter_setter(self, name: str):
        def setter(value: float) -> None:
            if self._initialised:
                # FMI 'fixed': pythonfmu does not enforce it, and changing e.g. the speed would
                # silently break the wheelbase delay, so refuse and fail the next step.
                self._config_error = (
                    f"parameter '{name}' is fixed and cannot be changed after initialisation"
                )
                self.log(self._config_error, Fmi2Status.error)
                return
            setattr(self, name, float(value))

        return setter

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        add_units_and_initial_unknowns(root, self.units)
        here = Path(__file__).resolve().parent
        make_reproducible(root, [Path(__file__), *(here / "truck9dof_lib").glob("*.py")])
        return root

    # ----- FMI life cycle -------------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        values = {name: getattr(self, name) for name in DEFAULTS}
        try:
            self._sim = Truck9DoFSimulator(values)
        except ParameterError as error:
            self.log(str(error), Fmi2Status.error)
            _survive_pythonfmu_exception(self)
            raise
        left, right = self.road_left, self.road_right
        if not (math.isfinite(left) and math.isfinite(right)):
            left = right = 0.0
            self.log("non-finite initial road height replaced by 0 m", Fmi2Status.warning)
        self._sim.start(left, right)
        self._publish()
        self._initialised = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._config_error:
            self.log(self._config_error, Fmi2Status.error)
            return False
        left, right = self.road_left, self.road_right
        if not (math.isfinite(left) and math.isfinite(right)):
            self.log(
                f"non-finite road input at t = {current_time} s (road_left = {left},"
                f" road_right = {right}); step discarded, outputs hold their last values",
                Fmi2Status.error,
            )
            return False
        if not step_size > 0.0:
            self.log(f"communication step must be > 0 s, got {step_size}", Fmi2Status.error)
            return False
        sim = self._sim
        sim.step(current_time, step_size, left, right)
        self._values = sim.outputs
        self.liftoff_time = sim.liftoff_time_s
        return True

    def _publish(self) -> None:
        self._values = self._sim.outputs
        self.liftoff_time = self._sim.liftoff_time_s


def _survive_pythonfmu_exception(slave: Fmi2Slave) -> None:
    """Keep the process alive after a Python exception leaves pythonfmu's C++ wrapper.

    pythonfmu 0.7 reports any exception as fmi2Fatal and releases the slave object, its class
    and its log queue, then releases them a second time in fmi2FreeInstance. One extra
    reference to each makes the double release safe, so a master can free the failed
    instance and go on (tests/test_fmu_bad_input.py proves it in a subprocess).
    """
    for obj in (slave, type(slave), slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
