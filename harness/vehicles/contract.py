"""The interface contract every vehicle FMU of the project follows (README, "Interface contract").

The harness checks an FMU against it before driving it, and names whatever is missing.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

from fmpy.model_description import ModelDescription

ROAD_INPUTS = ("road_left", "road_right")
TYRE_FORCES = ("Fz_fl", "Fz_fr", "Fz_rl", "Fz_rr")
REQUIRED_PARAMETERS = ("speed", "crossfall")
#: The FMI versions the harness drives (co-simulation): fmpy's FMU2Slave or FMU3Slave.
FMI_VERSIONS = ("2.0", "3.0")
#: A real variable's type: Real in FMI 2.0, Float64 in FMI 3.0 (the harness feeds doubles).
REAL_TYPES = ("Real", "Float64")
#: Outputs a vehicle FMU may offer for the validation plots; the harness uses those present.
DIAGNOSTICS = ("roll_s", "pitch_s", "roll_uf", "roll_ur", "Fy_f", "Fy_r", "M_arb_f", "M_arb_r")
LIFTOFF = "liftoff_time"
#: Road heights the contract admits [m]: finite and within +-10 km of the datum. A vehicle FMU
#: discards a step with anything else; the harness refuses such a road before it starts.
MAX_ROAD_HEIGHT_M = 1.0e4
#: Forward speeds the harness drives at [km/h]: above 0 and at most this. No road vehicle runs
#: faster; a larger number is a slip of a digit (800 for 80) or of the units, and at 1e9 km/h a
#: run used to give criteria of a truck standing still.
MAX_SPEED_KMH = 250.0
#: Where the vehicle models keep the limits they share (the harness lives beside them).
MODEL_PARAMETERS = Path(__file__).resolve().parents[2] / "fmu_src" / "vehicle_fmi" / "parameters.py"


def _model_parameters():
    """fmu_src/vehicle_fmi/parameters.py, loaded under a name of the harness's own: a pythonfmu
    FMU imports `vehicle_fmi` from its own resources into this interpreter, and must not find
    the checkout's in sys.modules."""
    spec = importlib.util.spec_from_file_location("harness._model_parameters", MODEL_PARAMETERS)
    module = sys.modules[spec.name] = importlib.util.module_from_spec(spec)  # its dataclasses
    spec.loader.exec_module(module)
    return module


#: The crossfall every vehicle model takes, the set-up's and the road's together [1] (the
#: models' own limit, fmu_src/vehicle_fmi/parameters.py): the harness refuses more for every
#: FMU, also one that takes the crossfall in its road heights and checks nothing itself.
MAX_ABS_CROSSFALL: float = _model_parameters().MAX_ABS_CROSSFALL


def speed_problem(speed_kmh: float) -> str | None:
    """Why the harness will not drive at this speed [km/h], or None."""
    if math.isfinite(speed_kmh) and 0 < speed_kmh <= MAX_SPEED_KMH:
        return None
    return f"must be > 0 and at most {MAX_SPEED_KMH:g} km/h, got {speed_kmh:g}"


def crossfall_problem(crossfall: float) -> str | None:
    """Why no vehicle model takes this crossfall [1, + = left side lower], or None."""
    if math.isfinite(crossfall) and abs(crossfall) <= MAX_ABS_CROSSFALL:
        return None
    limit = 100.0 * MAX_ABS_CROSSFALL
    return (
        f"{_beyond(100.0 * crossfall, limit)} % is beyond the +-{limit:g} % the vehicle"
        " models take (their small-angle range)"
    )


def _beyond(value: float, limit: float) -> str:
    """value in the fewest significant digits (3 at least) that still differ from +-limit:
    `:g` wrote 15.0000001 % as "15 % is beyond the +-15 %"."""
    for digits in range(3, 17):
        text = f"{value:.{digits}g}"
        if abs(float(text)) != limit:
            return text
    return repr(value)


def unreadable_fmu(fmu: Path, model_description: Path, error: Exception) -> str:
    """Why fmpy could not read an FMU's modelDescription.xml, in words that name the FMI
    version where it is one the harness does not drive (fmpy fails on an FMI 1.0 file with
    errors such as "int() argument must be ..., not 'NoneType'")."""
    try:
        _, root = next(ElementTree.iterparse(model_description, events=("start",)))
        version = root.get("fmiVersion")
    except (OSError, StopIteration, ElementTree.ParseError):
        version = None
    if version is not None and version not in FMI_VERSIONS:
        return (
            f"{fmu} is an FMI {version} FMU: the harness drives FMI"
            f" {' and '.join(FMI_VERSIONS)} co-simulation FMUs"
        )
    return f"{fmu} is not a readable FMU: {error}"


def check_start_values(md: ModelDescription, source: str) -> None:
    """Refuse (ContractError) Real parameters whose start value is not a finite number, naming
    each: fmpy keeps start values as text (start="abc" too), and the harness takes them as the
    defaults of every run."""
    problems = []
    for variable in md.modelVariables:
        if variable.causality != "parameter" or variable.type not in REAL_TYPES:
            continue
        if variable.start is not None and not _finite_number(variable.start):
            problems.append(f"'{variable.name}' has start=\"{variable.start}\"")
    if problems:
        raise ContractError(
            f"{source}: the start value of a parameter must be a finite number;"
            f" {'; '.join(problems)}"
        )


def _finite_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except (TypeError, ValueError):
        return False


class ContractError(ValueError):
    """The FMU does not follow the interface contract; the message says how."""


class CrossfallError(ContractError):
    """A crossfall beyond what the contract admits (crossfall_problem), whatever the FMU."""


@dataclass(frozen=True)
class ContractCheck:
    """Which optional parts of the contract an FMU offers."""

    diagnostics: tuple[str, ...]
    has_liftoff: bool
    parameters: tuple[str, ...]


def check_contract(md: ModelDescription, source: str) -> ContractCheck:
    """Check a model description against the contract; raise ContractError naming every gap."""
    problems = []
    if md.fmiVersion not in FMI_VERSIONS:
        problems.append(f"FMI version is {md.fmiVersion}, the contract needs 2.0 or 3.0")
    if md.coSimulation is None:
        problems.append("it has no CoSimulation interface")
    by_name = {v.name: v for v in md.modelVariables}

    def need(names: tuple[str, ...], causality: str) -> None:
        for name in names:
            variable = by_name.get(name)
            if variable is None:
                problems.append(f"missing {causality} '{name}'")
            elif variable.causality != causality:
                problems.append(
                    f"'{name}' is {_article(variable.causality)} {variable.causality}, the"
                    f" contract needs {causality}"
                )
            elif variable.type not in REAL_TYPES:
                problems.append(
                    f"'{name}' is {variable.type}, the contract needs Real (Float64 in FMI 3.0)"
                )

    need(ROAD_INPUTS, "input")
    need(TYRE_FORCES, "output")
    need(REQUIRED_PARAMETERS, "parameter")
    if problems:
        raise ContractError(f"{source} breaks the interface contract: " + "; ".join(problems))
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    return ContractCheck(
        diagnostics=tuple(n for n in DIAGNOSTICS if n in outputs),
        has_liftoff=LIFTOFF in outputs,
        parameters=tuple(v.name for v in md.modelVariables if v.causality == "parameter"),
    )


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"
