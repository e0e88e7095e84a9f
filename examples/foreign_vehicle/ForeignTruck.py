"""ForeignTruck: an example of a vehicle FMU that was not written for the harness.

It is the project's Truck9DoF physics (`truck9dof_lib`, docs/model.md) behind an FMI face of
its own, as a vehicle supplier might ship it: its own names, one road input per wheel (the
master feeds each wheel its own road, there is no wheelbase delay inside), road heights in
millimetres, tyre forces in kilonewtons and negative in compression, speed in km/h, no
crossfall parameter (the road is level across inside: crossfall 0). Its vehicle file,
ForeignTruck.toml beside the FMU, maps these names onto the harness's contract (README.md
in this folder).

The tyres are linear: a wheel that would leave the road reports tension (a positive force)
instead of 0 kN. Each communication step is integrated exactly for inputs held over the step
(zero-order hold): x_{k+1} = Phi x_k + Gamma u_k, with Phi and Gamma from the matrix
exponential of [[A, B], [0, 0]] h, computed once per step size h.

Exposed parameters (the rest are fixed at the Truck9DoF defaults of Table C.1):
vx [km/h], wheelbase [m], l_front [m] (front axle to the body's centre of gravity), m_body [kg]
(sprung mass), track_front, track_rear [m]; l_rear = wheelbase - l_front is calculated.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import uuid
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.variables import Real
from scipy.linalg import expm
from truck9dof_lib.equations import N_STATES, TruckEquations
from truck9dof_lib.parameters import (
    DEFAULTS,
    LENGTH,
    MASS,
    SPEED,
    ParameterError,
    parameter_problems,
)

#: Units of the FMU's variables: name -> (SI base-unit exponents, factor to SI).
UNITS: dict[str, tuple[dict[str, int], float]] = {
    "km/h": ({"m": 1, "s": -1}, 1.0 / 3.6),
    "mm": ({"m": 1}, 1.0e-3),
    "kN": ({"kg": 1, "m": 1, "s": -2}, 1.0e3),
    "m": ({"m": 1}, 1.0),
    "kg": ({"kg": 1}, 1.0),
}

#: Parameter -> (default, unit, description, low, high). Defaults are Truck9DoF's.
PARAMETERS: dict[str, tuple[float, str, str, float, float]] = {
    "vx": (80.0, "km/h", "forward speed", 0.0, SPEED.high * 3.6),
    "wheelbase": (
        DEFAULTS["a"] + DEFAULTS["b"],
        "m",
        "front axle to rear axle",
        LENGTH.low,
        LENGTH.high,
    ),
    "l_front": (
        DEFAULTS["a"],
        "m",
        "front axle to the body's centre of gravity (l_rear = wheelbase - l_front)",
        LENGTH.low,
        LENGTH.high,
    ),
    "m_body": (DEFAULTS["m_s"], "kg", "sprung mass (body and payload)", MASS.low, MASS.high),
    "track_front": (DEFAULTS["track_f"], "m", "front tyre track", LENGTH.low, LENGTH.high),
    "track_rear": (DEFAULTS["track_r"], "m", "rear tyre track", LENGTH.low, LENGTH.high),
}
WHEELS = ("FL", "FR", "RL", "RR")
ROAD_INPUTS = tuple(f"zr_{w}" for w in WHEELS)
FORCE_OUTPUTS = tuple(f"Ftz_{w}" for w in WHEELS)
WHEEL_NAMES = {"FL": "front left", "FR": "front right", "RL": "rear left", "RR": "rear right"}

#: Largest road height accepted [mm]: 10 km, beyond any height above a datum on Earth.
MAX_ROAD_MM = 1.0e7
#: Largest tyre force a step may report [kN]: beyond it the step has diverged.
MAX_FORCE_KN = 1.0e10
#: Input and output scaling: mm -> m, N -> kN with compression negative.
MM = 1.0e-3
TO_OUTPUT = -1.0e-3
N_INPUTS = len(ROAD_INPUTS)


class ForeignTruck(Fmi2Slave):
    """9-DoF pitch-roll 4x2 truck, one road input per wheel [mm], tyre forces out [kN]."""

    author = "road-damage toolkit (example of a foreign vehicle FMU)"
    license = "MIT"
    version = "1.0.0"
    description = (
        "9-DoF pitch-roll 4x2 truck with its own names and units: road heights zr_* [mm] under"
        " each wheel in, vertical tyre forces Ftz_* [kN, negative in compression, linear tyre]"
        " out"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=4.5e-4)

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._parameter_vrs: set[int] = set()
        for name, (default, unit, text, _, _) in PARAMETERS.items():
            setattr(self, name, default)
            self._parameter_vrs.add(len(self.vars))
            self._add(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                ),
                unit,
            )
        self._calculated_vr = len(self.vars)
        self._add(
            Real(
                "l_rear",
                causality=Fmi2Causality.calculatedParameter,
                variability=Fmi2Variability.fixed,
                initial=Fmi2Initial.calculated,
                description="rear axle to the body's centre of gravity: wheelbase - l_front",
                getter=lambda: self.wheelbase - self.l_front,
            ),
            "m",
        )
        # The step's operand [state deviation (N_STATES), road heights [mm] (4), 1]: the inputs
        # live in it, so the step is one matrix-vector product.
        self._operand = np.zeros(N_STATES + N_INPUTS + 1)
        self._operand[-1] = 1.0
        self._input_vrs = []
        for i, name in enumerate(ROAD_INPUTS):
            self._input_vrs.append(len(self.vars))
            self._add(
                Real(
                    name,
                    causality=Fmi2Causality.input,
                    variability=Fmi2Variability.continuous,
                    description=f"road height under the {WHEEL_NAMES[name[3:]]} wheel",
                    getter=self._input_getter(i),
                    setter=self._input_setter(i),
                ),
                "mm",
            )
        self._forces = [0.0] * len(FORCE_OUTPUTS)
        self._output_vrs = []
        for i, name in enumerate(FORCE_OUTPUTS):
            self._output_vrs.append(len(self.vars))
            self._add(
                Real(
                    name,
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    initial=Fmi2Initial.calculated,
                    description=f"{WHEEL_NAMES[name[4:]]} vertical tyre force, negative in"
                    " compression (linear tyre: positive if the wheel would leave the road)",
                    getter=self._output_getter(i),
                ),
                "kN",
            )
        self._stepping = False
        self._ready = False  # state and outputs computed for the current set-up and road
        self._equations: tuple[tuple[float, ...], dict] | None = None
        self._step_matrices: dict[float, np.ndarray] = {}

    def _add(self, variable: Real, unit: str) -> None:
        self.register_variable(variable)
        self._units[variable.name] = unit

    def _input_getter(self, i: int):
        return lambda: float(self._operand[N_STATES + i])

    def _input_setter(self, i: int):
        def setter(value: float) -> None:
            self._operand[N_STATES + i] = value

        return setter

    def _output_getter(self, i: int):
        def getter() -> float:
            self._prepare()
            return self._forces[i]

        return getter

    # ----- modelDescription.xml -----------------------------------------------------------------
    def to_xml(self, model_options=None) -> Element:
        """pythonfmu's modelDescription with units, output dependencies, InitialUnknowns and a
        GUID that is a digest of the sources (the same sources give the same FMU)."""
        root = super().to_xml(model_options or {})
        definitions = Element("UnitDefinitions")
        for unit in sorted(set(self._units.values())):
            exponents, factor = UNITS[unit]
            attributes = {k: str(v) for k, v in exponents.items()}
            if factor != 1.0:
                attributes["factor"] = repr(factor)
            SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit", attributes)
        position = [child.tag for child in root].index("CoSimulation") + 1
        root.insert(position, definitions)  # schema order: CoSimulation, UnitDefinitions, ...

        index = {}
        for i, variable in enumerate(root.find("ModelVariables"), start=1):
            index[variable.get("name")] = i
            variable.find("Real").set("unit", self._units[variable.get("name")])
        structure = root.find("ModelStructure")
        for unknown in structure.find("Outputs"):
            unknown.set("dependencies", "")  # computed from the state at the end of a step
        initial = SubElement(structure, "InitialUnknowns")
        depends = " ".join(str(index[n]) for n in ("wheelbase", "l_front"))
        SubElement(initial, "Unknown", index=str(index["l_rear"]), dependencies=depends)
        for name in FORCE_OUTPUTS:  # the static loads: every parameter and the initial road
            SubElement(initial, "Unknown", index=str(index[name]))

        digest = hashlib.sha256()
        for path in _sources(type(self)):
            digest.update(path.name.encode() + path.read_bytes())
        root.set("guid", f"{{{uuid.UUID(digest.hexdigest()[:32])}}}")
        root.attrib.pop("generationDateAndTime", None)
        return root

    # ----- values in and out --------------------------------------------------------------------
    def set_real(self, vrs: list[int], values: list[float]) -> None:
        if self._stepping and vrs == self._input_vrs:  # the per-step call
            self._operand[N_STATES:-1] = values
            return
        for vr in vrs:
            variable = self.vars.get(vr)
            if variable is None:
                raise KeyError(f"no variable with value reference {vr}")
            if vr in self._output_vrs or vr == self._calculated_vr:
                raise ValueError(f"'{variable.name}' is calculated and cannot be set")
            if self._stepping and vr in self._parameter_vrs:
                raise ValueError(
                    f"parameter '{variable.name}' is fixed and cannot be changed after"
                    " initialisation; the instance goes on with its old value"
                )
        super().set_real(vrs, [float(v) for v in values])
        if not self._stepping:
            self._ready = False  # the static state follows the set-up and the initial road

    def get_real(self, vrs: list[int]) -> list[float]:
        if self._stepping and vrs == self._output_vrs:  # the per-step call
            return self._forces
        return super().get_real(vrs)

    # ----- FMI life cycle -----------------------------------------------------------------------
    def exit_initialization_mode(self) -> None:
        self._prepare()
        self._stepping = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        if not self._stepping:
            raise RuntimeError("fmi2DoStep before fmi2ExitInitializationMode")
        if not (math.isfinite(step_size) and step_size > 0.0):
            raise ValueError(f"communication step must be a finite number > 0 s, got {step_size}")
        operand = self._operand
        road = operand[N_STATES:-1].tolist()
        if not all(abs(z) <= MAX_ROAD_MM for z in road):
            self.log(
                f"road input at t = {current_time} s is not a road height"
                f" ({', '.join(f'{n} = {z}' for n, z in zip(ROAD_INPUTS, road))} mm; finite and"
                f" within +-{MAX_ROAD_MM:g} mm); step discarded, outputs hold their last values",
                Fmi2Status.discard,
            )
            return False
        matrix = self._step_matrices.get(step_size)
        if matrix is None:
            matrix = self._step_matrix(step_size)
        result = matrix @ operand
        forces = result[N_STATES:].tolist()
        if not (math.isfinite(sum(forces)) and max(map(abs, forces)) <= MAX_FORCE_KN):
            self.log(
                f"the step to t = {current_time + step_size} s gives tyre forces {forces} kN,"
                " beyond any tyre's: step discarded, outputs hold their last values",
                Fmi2Status.discard,
            )
            return False
        operand[:N_STATES] = result[:N_STATES]
        self._forces = forces
        return True

    # ----- the model ----------------------------------------------------------------------------
    def _prepare(self) -> None:
        """The truck for the current parameters, at rest on the initial road heights."""
        if self._stepping or self._ready:
            return
        model = self._model()
        road_mm = self._operand[N_STATES:-1]
        for name, height in zip(ROAD_INPUTS, road_mm.tolist()):
            if not abs(height) <= MAX_ROAD_MM:
                raise ValueError(
                    f"initial {name} = {height} mm is not a road height (finite, within"
                    f" +-{MAX_ROAD_MM:g} mm)"
                )
        equations = model["equations"]
        road_m = road_mm * MM
        deviation = equations.static_state(road_m) - model["rest_state"]
        self._operand[:N_STATES] = deviation
        forces = equations.Cz @ deviation + equations.Dz @ road_m + model["rest_forces"]
        self._forces = (TO_OUTPUT * forces).tolist()
        self._ready = True

    def _model(self) -> dict:
        """The truck's equations for the current parameters; ParameterError (a ValueError)
        naming the parameter for a set-up it refuses."""
        values = {name: float(getattr(self, name)) for name in PARAMETERS}
        key = tuple(values.values())
        if self._equations is not None and self._equations[0] == key:
            return self._equations[1]
        problems = [
            f"parameter '{name}' = {values[name]} {unit} is outside {low:g} to {high:g} {unit}"
            for name, (_, unit, _, low, high) in PARAMETERS.items()
            if not _inside(values[name], low, high)
        ]
        l_rear = values["wheelbase"] - values["l_front"]
        if not problems and not _inside(l_rear, LENGTH.low, LENGTH.high):
            problems.append(
                f"l_rear = wheelbase - l_front = {l_rear:.6g} m is outside {LENGTH.low:g} to"
                f" {LENGTH.high:g} m: the body's centre of gravity must lie between the axles"
            )
        if problems:
            raise ParameterError("; ".join(problems))
        truck = {
            **DEFAULTS,
            "speed": values["vx"] / 3.6,
            "crossfall": 0.0,
            "a": values["l_front"],
            "b": l_rear,
            "m_s": values["m_body"],
            "track_f": values["track_front"],
            "track_r": values["track_rear"],
        }
        problems = parameter_problems(truck)  # what the ranges above leave: none
        if problems:
            raise ParameterError("the truck's physics refuses the set-up: " + "; ".join(problems))
        try:
            equations = TruckEquations(truck)
            equations.check_roll_stability()
        except ParameterError as error:
            raise ParameterError(f"the truck's physics refuses the set-up: {error}") from None
        rest_state = equations.static_state(np.zeros(N_INPUTS))
        model = {
            "equations": equations,
            "rest_state": rest_state,
            "rest_forces": equations.Cz @ rest_state + equations.fz0,
        }
        self._equations = (key, model)
        self._step_matrices.clear()
        return model

    def _step_matrix(self, step_s: float) -> np.ndarray:
        """G with [state deviation', forces [kN]] = G @ [state deviation, road [mm], 1] for
        road heights held over step_s (zero-order hold, exact)."""
        model = self._model()
        equations = model["equations"]
        n, m = N_STATES, N_INPUTS
        augmented = np.zeros((n + m, n + m))
        augmented[:n, :n] = equations.A * step_s
        augmented[:n, n:] = equations.B * step_s
        exponential = expm(augmented)
        phi, gamma = exponential[:n, :n], exponential[:n, n:] * MM
        cz, dz = equations.Cz, equations.Dz * MM
        matrix = np.zeros((n + m, n + m + 1))
        matrix[:n, :n] = phi
        matrix[:n, n : n + m] = gamma
        matrix[n:, :n] = TO_OUTPUT * (cz @ phi)
        matrix[n:, n : n + m] = TO_OUTPUT * (cz @ gamma + dz)
        matrix[n:, -1] = TO_OUTPUT * model["rest_forces"]
        if len(self._step_matrices) >= 64:
            self._step_matrices.clear()
        self._step_matrices[step_s] = matrix
        return matrix


def _inside(value: float, low: float, high: float) -> bool:
    """low <= value <= high, a lower bound of 0 being exclusive (the speed); False for NaN."""
    return (value > low if low == 0.0 else value >= low) and value <= high


def _sources(model: type) -> list[Path]:
    """This script and the Python files of the packages its physics comes from (truck9dof_lib
    and vehicle_fmi, where ParameterError lives)."""
    script = Path(inspect.getfile(model)).resolve()
    folders = {Path(inspect.getfile(c)).resolve().parent for c in (TruckEquations, ParameterError)}
    return sorted([script, *(p for folder in folders for p in folder.glob("*.py"))])
