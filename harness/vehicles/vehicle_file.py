"""Vehicle files: a user's own FMU mapped onto the harness's contract (docs/harness.md, "Vehicle
files").

```toml
[vehicle]
speed = "vx"                 # parameter; unit m/s or km/h from the modelDescription
crossfall = "bank_angle"     # optional parameter; unit 1, %, rad or deg
force_sign = -1              # optional: -1 where the FMU reports compression as negative
[[axle]]
x = 0.0                      # m behind the first axle, or the name of a parameter
track = 2.0                  # optional, m or a parameter: for crossfall in the road heights
left = { road = "zr_FL", force = "Ftz_FL" }
right = { road = "zr_FR", force = "Ftz_FR" }
```

Everything wrong in the file, or between the file and its FMU, is one VehicleFileError naming
the file and the key, raised before any run.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from fmpy.model_description import ModelDescription

from .contract import REAL_TYPES
from .layout import (
    CROSSFALL_UNITS,
    DIMENSIONS,
    KNOWN_UNITS,
    SI_UNITS,
    UNIT_FACTOR_WORDS,
    UNIT_FACTORS,
    Axle,
    RoadMode,
    VehicleFileError,
    VehicleLayout,
    Wheel,
    geometry_inputs_of,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

TOP_KEYS = {"vehicle", "axle"}
VEHICLE_KEYS = {"speed", "crossfall", "force_sign", "liftoff", "road_left", "road_right"}
VEHICLE_KEYS |= {"unused_inputs", "crossfall_sign", "road_crossfall", "road_curvature"}
#: The units a road geometry input may have (the harness does not convert them).
GEOMETRY_UNITS = {"road_crossfall": ("", "1"), "road_curvature": ("", "1/m")}
AXLE_KEYS = {"x", "track", "left", "right"}
WHEEL_KEYS = {"road", "force"}
#: The SI base units of a BaseUnit (and rad), as fmpy names its attributes.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
#: How far a BaseUnit's factor may be from the factor of its name where the harness knows the
#: name: room for a factor written in a few digits (0.27778 for km/h), none for a slip.
NAME_TOLERANCE = 1e-3
#: Largest file the harness reads as a vehicle file: a few axles take a few hundred bytes.
MAX_BYTES = 1 << 20


def beside(fmu: Path) -> Path:
    """The vehicle file the harness looks for when none is given: <FMU name>.toml beside it."""
    return fmu.with_suffix(".toml")


def read_vehicle_file(path: Path, md: ModelDescription, fmu: str = "the FMU") -> VehicleLayout:
    """The layout a vehicle file gives its FMU (md, read from fmu), or VehicleFileError saying
    what is wrong and where: in the file, or in the FMU's modelDescription."""
    return _Checker(str(path), md, str(fmu)).layout(_parsed(path))


def vehicle_file_bytes(path: Path) -> bytes:
    """The bytes of a vehicle file, or VehicleFileError: not a regular file (a folder, a FIFO,
    a dangling link), unreadable, or too large to be one (checked before reading)."""
    where = str(path)
    try:
        if path.is_dir():
            raise VehicleFileError(f"{where}: is a folder, not a vehicle file")
        if not path.exists():
            raise VehicleFileError(f"{where}: no such vehicle file")
        if not path.is_file():
            raise VehicleFileError(f"{where}: not a regular file")
        if path.stat().st_size > MAX_BYTES:
            raise VehicleFileError(
                f"{where}: larger than {MAX_BYTES >> 20} MiB, not a vehicle file"
            )
        return path.read_bytes()
    except OSError as error:  # permission denied, a symlink loop, ...
        raise VehicleFileError(f"{where}: cannot be read ({error.strerror or error})") from None


def _parsed(path: Path) -> dict:
    where = str(path)
    try:
        return tomllib.loads(vehicle_file_bytes(path).decode("utf-8-sig"))  # a BOM is allowed
    except UnicodeDecodeError as error:
        raise VehicleFileError(f"{where}: not UTF-8 text (byte {error.start})") from None
    except tomllib.TOMLDecodeError as error:
        raise VehicleFileError(f"{where}: not valid TOML ({error})") from None
    except RecursionError:
        raise VehicleFileError(f"{where}: nested too deeply to be a vehicle file") from None


class _Checker:
    """Reads the parsed file against the FMU's variables, one check per key."""

    def __init__(self, where: str, md: ModelDescription, fmu: str) -> None:
        self.where = where
        self.fmu = fmu
        self.md = md
        self.variables = {v.name: v for v in md.modelVariables}
        self.units = {u.name: u for u in md.unitDefinitions}
        self.used_inputs: dict[str, str] = {}
        self.used_outputs: dict[str, str] = {}

    def fail(self, key: str, message: str) -> VehicleFileError:
        return VehicleFileError(f"{self.where}: {key}: {message}")

    def fmu_fail(self, message: str) -> VehicleFileError:
        """A fault of the FMU's own modelDescription (a unit it defines), named as such: the
        vehicle file only maps the FMU's variables, it gives no unit."""
        return VehicleFileError(f"{self.fmu}: modelDescription.xml: {message}")

    def layout(self, data: dict) -> VehicleLayout:
        self._only(data, TOP_KEYS, "the file")
        vehicle = data.get("vehicle")
        if vehicle is None:
            raise self.fail("[vehicle]", "missing (it names the speed parameter at least)")
        if not isinstance(vehicle, dict):
            raise self.fail(
                "[vehicle]", f"must be a table ([vehicle] with speed = ...), got {vehicle!r}"
            )
        self._only(vehicle, VEHICLE_KEYS, "[vehicle]")
        axles = data.get("axle")
        if axles is None or axles == []:
            raise self.fail("[[axle]]", "missing: give one [[axle]] table per axle, front first")
        if not isinstance(axles, list) or not all(isinstance(a, dict) for a in axles):
            raise self.fail(
                "[[axle]]", f"must be one [[axle]] table per axle, front first; got {axles!r}"
            )
        if "speed" not in vehicle:
            raise self.fail("[vehicle] speed", "missing: the name of the FMU's speed parameter")
        speed = self._variable(vehicle["speed"], "parameter", "[vehicle] speed")
        speed_to_si = self._scale(self.variables[speed], "speed", "[vehicle] speed")
        crossfall, crossfall_unit = None, "1"
        if "crossfall" in vehicle:
            crossfall = self._variable(vehicle["crossfall"], "parameter", "[vehicle] crossfall")
            variable = self.variables[crossfall]
            declared = variable.declaredType
            crossfall_unit = variable.unit or getattr(declared, "unit", None) or ""
            if crossfall_unit not in CROSSFALL_UNITS:
                raise self.fail(
                    "[vehicle] crossfall",
                    f"'{crossfall}' has unit '{crossfall_unit}'; the harness takes 1, %, rad or"
                    " deg",
                )
        sign = vehicle.get("force_sign", 1)
        if isinstance(sign, bool) or sign not in (1, -1):
            raise self.fail("[vehicle] force_sign", f"must be 1 or -1, got {sign!r}")
        crossfall_sign = vehicle.get("crossfall_sign", 1)
        if isinstance(crossfall_sign, bool) or crossfall_sign not in (1, -1):
            raise self.fail("[vehicle] crossfall_sign", f"must be 1 or -1, got {crossfall_sign!r}")
        if "crossfall_sign" in vehicle and "crossfall" not in vehicle:
            raise self.fail("[vehicle] crossfall_sign", "there is no crossfall parameter to sign")
        liftoff = None
        if "liftoff" in vehicle:
            liftoff = self._variable(vehicle["liftoff"], "output", "[vehicle] liftoff")
        first = [k for k in ("road_left", "road_right") if k in vehicle]
        mode = RoadMode.FIRST_AXLE if first else RoadMode.PER_WHEEL
        if len(first) == 1:
            raise self.fail(f"[vehicle] {first[0]}", "give road_left and road_right together")
        first_inputs = (
            tuple(
                self._claim_input(vehicle[k], f"[vehicle] {k}") for k in ("road_left", "road_right")
            )
            if first
            else ()
        )
        parsed = tuple(self._axle(axle, i, mode) for i, axle in enumerate(axles, start=1))
        geometry = self._geometry_inputs(vehicle, mode)
        self._all_inputs_given(vehicle.get("unused_inputs", []))
        road_inputs = first_inputs or tuple(self.used_inputs)
        road_units = {
            self._scale(self.variables[n], "length", "road input " + n) for n in road_inputs
        }
        force_units = {
            self._scale(self.variables[n], "force", "force output " + n) for n in self.used_outputs
        }
        for what, scales in (("road inputs", road_units), ("force outputs", force_units)):
            if len(scales) > 1:
                raise self.fail("[[axle]]", f"the {what} have different units; use one unit")
        return VehicleLayout(
            source=f"vehicle file {self.where}",
            axles=parsed,
            mode=mode,
            first_axle_inputs=first_inputs or ("", ""),
            speed=speed,
            speed_to_si=speed_to_si,
            crossfall=crossfall,
            crossfall_unit=crossfall_unit,
            crossfall_sign=float(crossfall_sign),
            force_to_si=sign * force_units.pop(),
            road_to_si=road_units.pop(),
            liftoff=liftoff,
            geometry_inputs=geometry,
        )

    def _geometry_inputs(self, vehicle: dict, mode: RoadMode) -> tuple[str, str] | None:
        """The FMU's road geometry inputs under the first axle, named by road_crossfall and
        road_curvature (both or neither; unit 1 and 1/m, which the harness does not convert)."""
        given = [k for k in GEOMETRY_UNITS if k in vehicle]
        if not given:
            return self._project_geometry_inputs(mode)
        if len(given) == 1:
            raise self.fail(
                f"[vehicle] {given[0]}", "give road_crossfall and road_curvature together"
            )
        if mode is not RoadMode.FIRST_AXLE:
            raise self.fail(
                f"[vehicle] {given[0]}",
                "geometry inputs are taken under the first axle: the FMU must delay them itself,"
                " with road_left/road_right in [vehicle]",
            )
        names = []
        for key, units in GEOMETRY_UNITS.items():
            name = self._claim_input(vehicle[key], f"[vehicle] {key}")
            variable = self.variables[name]
            unit = variable.unit or getattr(variable.declaredType, "unit", None) or ""
            if unit not in units:
                raise self.fail(
                    f"[vehicle] {key}",
                    f"'{name}' has unit '{unit}'; the harness gives {units[1]} (unconverted)",
                )
            names.append(name)
        return names[0], names[1]

    def _project_geometry_inputs(self, mode: RoadMode) -> tuple[str, str] | None:
        """A file that names no geometry inputs, for an FMU with the project's
        (road_crossfall, road_curvature: a vehicle of the project): taken under the first
        axle; with a road per wheel, left at 0 (the FMU then runs straight at its crossfall
        parameter, and a run over road geometry says so)."""
        names = geometry_inputs_of(self.md)
        if names is None or any(n in self.used_inputs for n in names):
            return None
        for name in names:
            self._claim_input(name, "the project's geometry input")
        return names if mode is RoadMode.FIRST_AXLE else None

    def _all_inputs_given(self, unused) -> None:
        """Every input of the FMU gets a road, or is named in unused_inputs: an input left at
        its start value (a rear wheel of a file cut short) would give the front axle's damage
        as if it were the vehicle's."""
        key = "[vehicle] unused_inputs"
        if not isinstance(unused, list) or not all(isinstance(n, str) for n in unused):
            raise self.fail(key, f"expected a list of input names, got {unused!r}")
        for name in unused:
            self._variable(name, "input", key)
        inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        left = [n for n in inputs if n not in self.used_inputs and n not in unused]
        if left:
            raise self.fail(
                "[[axle]]",
                f"the FMU's input{'s' if len(left) > 1 else ''} {', '.join(left)} get no road;"
                " map every road input to a wheel (is the file complete?), or list inputs the"
                " harness should leave alone in [vehicle] unused_inputs",
            )

    def _only(self, table: dict, allowed: set[str], where: str) -> None:
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise self.fail(
                where, f"unknown key {', '.join(unknown)} (known: {', '.join(sorted(allowed))})"
            )

    def _variable(self, name, causality: str, key: str) -> str:
        if not isinstance(name, str) or not name:
            raise self.fail(key, f"expected the name of {_a(causality)}, got {name!r}")
        variable = self.variables.get(name)
        if variable is None:
            raise self.fail(key, f"the FMU has no variable '{name}'")
        if variable.causality != causality:
            raise self.fail(
                key, f"'{name}' is {_a(variable.causality)} of the FMU, not {_a(causality)}"
            )
        if variable.type not in REAL_TYPES:
            raise self.fail(
                key, f"'{name}' is {variable.type}, the harness needs Real (Float64 in FMI 3.0)"
            )
        return name

    def _claim_input(self, name, key: str) -> str:
        name = self._variable(name, "input", key)
        if name in self.used_inputs:
            raise self.fail(key, f"input '{name}' is already the road of {self.used_inputs[name]}")
        self.used_inputs[name] = key
        return name

    def _names(self, value, key: str) -> tuple:
        names = (value,) if isinstance(value, str) else value
        if not isinstance(names, list | tuple) or not names:
            raise self.fail(key, f"expected a name or a list of names, got {value!r}")
        return tuple(names)

    def _wheel(self, table, key: str, mode: RoadMode) -> Wheel:
        if not isinstance(table, dict):
            raise self.fail(key, "missing: give { road = ..., force = ... }")
        self._only(table, WHEEL_KEYS, key)
        if "force" not in table:
            raise self.fail(f"{key}.force", "missing: the FMU output of this wheel's force")
        forces = []
        for name in self._names(table["force"], f"{key}.force"):
            name = self._variable(name, "output", f"{key}.force")
            if name in self.used_outputs:
                raise self.fail(f"{key}.force", f"'{name}' is already {self.used_outputs[name]}")
            self.used_outputs[name] = f"{key}.force"
            forces.append(name)
        if mode is RoadMode.FIRST_AXLE:
            if "road" in table:
                raise self.fail(
                    f"{key}.road",
                    "with road_left/road_right in [vehicle] the FMU takes the road under the"
                    " first axle only; remove the wheels' road keys (or those two)",
                )
            return Wheel((), tuple(forces))
        if "road" not in table:
            raise self.fail(
                f"{key}.road",
                "missing: the FMU input of this wheel's road height (or give"
                " road_left/road_right in [vehicle] for an FMU that delays the road itself)",
            )
        roads = tuple(
            self._claim_input(n, f"{key}.road") for n in self._names(table["road"], f"{key}.road")
        )
        return Wheel(roads, tuple(forces))

    def _length(self, value, key: str):
        if isinstance(value, str):
            return (self._variable(value, "parameter", key),)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise self.fail(key, f"expected metres or a parameter name, got {value!r}")
        if value < 0:
            raise self.fail(key, f"must be >= 0 m, got {value}")
        return float(value)

    def _axle(self, table: dict, index: int, mode: RoadMode) -> Axle:
        key = f"axle {index}"
        self._only(table, AXLE_KEYS, f"[[axle]] {index}")
        if "x" not in table:
            raise self.fail(f"{key} x", "missing: metres behind the first axle, or a parameter")
        x = self._length(table["x"], f"{key} x")
        if index == 1 and x != 0.0:
            raise self.fail(
                f"{key} x",
                f"the first axle is at x = 0 (axles are measured from it), got {table['x']!r}",
            )
        track = self._length(table["track"], f"{key} track") if "track" in table else None
        if track == 0.0:
            raise self.fail(f"{key} track", "must be > 0 m")
        return Axle(
            x=x,
            left=self._wheel(table.get("left"), f"{key} left", mode),
            right=self._wheel(table.get("right"), f"{key} right", mode),
            track=track,
        )

    def _scale(self, variable, quantity: str, key: str) -> float:
        """Factor from the variable's unit (or its declared type's) to SI; no unit means SI.
        A UnitDefinition's BaseUnit is the unit's definition (FMI 2.0 and 3.0: the name only
        identifies it), so it is what is used; the harness's own factor of a name serves only
        a unit without one."""
        declared = getattr(variable.declaredType, "unit", None) if variable.declaredType else None
        unit = variable.unit or declared or ""
        if unit == "":
            return 1.0
        known = KNOWN_UNITS[quantity].get(unit)
        definition = self.units.get(unit)
        base = definition.baseUnit if definition is not None else None
        if base is None and known is not None:
            return known
        exponents = {k: getattr(base, k) for k in BASE_UNITS} if base is not None else None
        if exponents == {k: DIMENSIONS[quantity].get(k, 0) for k in BASE_UNITS}:
            return self._factor(variable, unit, base, quantity, known)
        if known is not None:  # a name the harness knows, defined as another quantity
            given = " ".join(f"{k}={v}" for k, v in exponents.items() if v) or "no exponent"
            raise self.fmu_fail(
                f"'{variable.name}' is in unit '{unit}', whose BaseUnit ({given}) is not a"
                f" {quantity} ({_exponents(quantity)})"
            )
        names = ", ".join(KNOWN_UNITS[quantity])
        raise self.fail(
            key,
            f"'{variable.name}' has unit '{unit}', which is not a {quantity} the harness knows"
            f" ({names}, or a UnitDefinition with the {quantity}'s base units)",
        )

    def _factor(self, variable, unit: str, base, quantity: str, known: float | None) -> float:
        """The BaseUnit's factor to SI, refused (naming the FMU, where it is written) with an
        offset, unless it is one a unit of the quantity can have (UNIT_FACTORS: a negative one
        inverts the road, 0 has no inverse, 1e300 makes a road of metres a flat one), or where
        it disagrees with the factor of a name the harness knows (mm at 0.01 m: one is a slip,
        and the harness cannot tell which)."""
        factor, offset, si = float(base.factor), float(base.offset), SI_UNITS[quantity]
        what = f"'{variable.name}' is in unit '{unit}', whose BaseUnit"
        if offset != 0.0:
            raise self.fmu_fail(
                f"{what} has offset {_shortest(offset)} to {si}; the harness converts a"
                f" {quantity} by a factor alone"
            )
        low, high = UNIT_FACTORS[quantity]
        if not low <= factor <= high:  # NaN fails too
            raise self.fmu_fail(
                f"{what} has factor {_shortest(factor)} to {si}; a {quantity} unit's factor must be"
                f" {low:g} to {high:g} ({UNIT_FACTOR_WORDS[quantity]})"
            )
        if known is not None and not math.isclose(factor, known, rel_tol=NAME_TOLERANCE):
            raise self.fmu_fail(
                f"{what} has factor {_shortest(factor)} to {si}, but '{unit}' is {known:.6g}"
                f" {si}: the unit's name and its definition disagree; correct one of them"
            )
        return factor


def _shortest(number: float) -> str:
    """A number as it round-trips, without a trailing '.0' (1, 0.001, 1e+300, nan)."""
    return repr(number).removesuffix(".0")


def _exponents(quantity: str) -> str:
    return " ".join(f"{k}={v}" for k, v in DIMENSIONS[quantity].items())


def _a(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word
