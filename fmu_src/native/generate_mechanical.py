"""Generate the C of the native builds of the models built on vehicle_fmi/mechanical.py
(QuarterCar, PitchPlane): mechanical_model.h, for mechanical_native.c.

**The model's own physics.** Such a model is its module's `second_order(values, functions)`:
mass, damping and suspension stiffness matrices, which coordinate each tyre presses on with
which stiffness, and the diagnostics' rows. It is evaluated once with sympy symbols for the
parameters (functions=sympy: the matrices then hold objects) and handed, with symbols for the
four static tyre loads (loads[k]), to mechanical.py's `first_order_blocks`, the composition's
element-wise part: the model in the truck's block layout (generate.py, BLOCKS), the mass matrix
not inverted. Every entry is then an expression of the parameters and the loads, written out as
C (model_blocks, common subexpressions shared), so that linear_vehicle.h assembles and steps the
model as it does the truck's, and nothing of the model, its composition included, is
transcribed by hand.

**What the Python computes numerically, the C computes at instantiation**, in the order the
Python does it, so that a refused set-up is refused with the same words (mechanical_native.c):

    static_loads(p) -> loads, G    where the static loads come from (below)
    model_blocks(p, loads)         the blocks above (generated)
    linear_assemble                M^-1 of the blocks: A, B, E, the output map
    (mixing)                       the geometry's load changes G (4 x N_GEO) pressed on the tyres'
                                   coordinates so that at rest each tyre carries them, as
                                   mechanical_model's pressing @ solve(at_rest, G):
                                   Fw = -Fe (Cz A^-1 E)^-1 G, then linear_assemble_geometry
    eigenvalue test, rest state    vehicle_fmi/stepper.py's ExactStepper

**Where the static loads come from** is one stage (`TruckStatics` here, static_loads in the C):
Truck9DoF's rest state on a level road and its change per unit road geometry
(truck9dof_lib.model.static_tyre_response). Its C is the truck's own generated model_blocks and
model_geometry (generate.truck_functions, checked against TruckEquations), written again as
truck_blocks and truck_geometry, assembled and checked at instantiation as truck9dof_native.c
does (the roll-stability and eigenvalue tests of truck_equations), and its rest state solved:
A x = -c, A X = -B_geo. A symbolic solve of the truck's 17 states would be expressions far larger
than the numeric solve linalg.h does in microseconds, and the Python solves numerically too.
Another source of the static loads (a later choice of truck, quasi-static, rigid, level or
given) is another such stage, with the same signature in the C; nothing else changes.

`check_against_python` evaluates the generated stages as the C does (numpy's solves in place of
linalg.h's) at the defaults and at two disturbed set-ups, and compares the static loads with
static_tyre_response and every matrix of the first-order model with the Python model's
MechanicalModel, to 1e-9 of each: a change of the Python model, its static loads or its
composition that this file and the C do not follow stops the build.

Usage: python fmu_src/native/generate.py OUTPUT.h QuarterCar   (generate.py dispatches here)
"""

from __future__ import annotations

import importlib
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import generate  # noqa: E402  (it puts fmu_src on sys.path)
from truck9dof_lib import load_sources  # noqa: E402
from truck9dof_lib.load_sources import (  # noqa: E402
    QUASI_STATIC_UNSTABLE,
    SOURCES,
    closed_form_response,
    quasi_static_margin,
    static_load_response,
)
from vehicle_fmi.mechanical import first_order_blocks, second_order_builder  # noqa: E402

#: The blocks of the model (BLOCKS but the truck's roll margins, which only its statics check).
MODEL_BLOCKS = tuple(name for name in generate.BLOCKS if name != "roll")


@dataclass
class StaticTyreResponse:
    """truck9dof_lib.model.static_tyre_response's result, named for the comparison."""

    loads: np.ndarray
    per_geometry: np.ndarray


class TruckStatics:
    """Where the static loads come from: Truck9DoF's (static_tyre_response). The C stage is
    static_loads in mechanical_native.c, on the functions c_text writes."""

    where = "truck9dof_lib/model.py, static_tyre_response"

    def __init__(self) -> None:
        self.functions = generate.truck_functions()  # checked against TruckEquations

    def c_text(self) -> str:
        (blocks, reduced), (geometry, geometry_reduced) = self.functions.values()
        shapes = generate.BLOCKS
        return f"""/* ----- where the static loads come from ----------------------------------
 * Truck9DoF's rest state (truck9dof_lib.model, static_tyre_response; mechanical_native.c,
 * static_loads), from the truck's own generated blocks (generate.py). */
#define TRUCK_N_STATES {shapes["K"][1]}
#define TRUCK_N_POS {shapes["K"][0]}
#define TRUCK_N_VEL {shapes["M"][0]}
#define TRUCK_N_REL {shapes["Rx"][0]}
#define TRUCK_N_GEO {generate.N_GEO}

typedef struct {{
{generate.block_struct(shapes)}
}} TruckBlocks;

{generate.model_function(blocks, "truck_blocks", "TruckBlocks", reduced)}

typedef struct {{
{generate.block_struct(generate.GEOMETRY_BLOCKS)}
}} TruckGeometryBlocks;

{generate.model_function(geometry, "truck_geometry", "TruckGeometryBlocks", geometry_reduced)}"""

    def evaluate(self, p: np.ndarray) -> StaticTyreResponse:
        """The loads and their change per unit geometry as static_loads computes them."""
        truck = generate.truck_assembled(self.functions, p)
        rest = np.linalg.solve(truck["A"], -np.column_stack([truck["c"], truck["B_geo"]]))
        tyres = truck["Cz"] @ rest
        return StaticTyreResponse(tyres[:, 0] + truck["fz0"], tyres[:, 1:] + truck["Dz_geo"])


class ClosedFormStatics:
    """The other sources of the static loads (truck9dof_lib.load_sources, closed_form_response):
    for each, a C function <source>_loads(p, loads, per_geometry) generated from the closed form
    on sympy symbols, and the quasi-static roll model's margin (quasi_static_margin), whose
    sign decides whether it has a rest state."""

    where = "truck9dof_lib/load_sources.py, closed_form_response"

    def __init__(self, values: dict) -> None:
        self.sources = [k for k in range(len(SOURCES)) if k != load_sources.TRUCK]
        self.entries = {}
        for source in self.sources:
            loads, per_geometry = closed_form_response(values, source, functions=sympy)
            entries = [(f"loads[{i}]", sympy.sympify(e)) for i, e in enumerate(loads)]
            entries += [
                (f"per_geometry[{i * generate.N_GEO + k}]", sympy.sympify(e))
                for i, row in enumerate(per_geometry)
                for k, e in enumerate(row)
            ]
            self.entries[source] = entries
        self.margin = [("*out", sympy.sympify(quasi_static_margin(values, sympy)))]
        self.reduced = {k: generate._cse(e for _, e in v) for k, v in self.entries.items()}
        self.reduced_margin = generate._cse([self.margin[0][1]])

    def c_text(self) -> str:
        functions = [
            generate.c_function(
                f"static void {SOURCES[k]}_loads(const double *p, double *loads, double"
                " *per_geometry)",
                self.entries[k],
                ["(void)p;"],
                self.reduced[k],
            )
            for k in self.sources
        ]
        margin = generate.c_function(
            "static void quasi_static_margin(const double *p, double *out)",
            self.margin,
            [],
            self.reduced_margin,
        )
        codes = "\n".join(f"#define SOURCE_{name.upper()} {k}" for k, name in enumerate(SOURCES))
        return f"""/* ----- the other sources of the static loads ---------------------------------
 * truck9dof_lib/load_sources.py's closed forms (static_loads = code): fl, fr, rl, rr [N] and their
 * change per unit road geometry (N_WHEELS x N_GEO, row-major). */
{codes}
#define STATIC_LOADS {[spec.name for spec in load_sources.MODEL_PARAMETERS].index("static_loads")}
static const char QUASI_STATIC_UNSTABLE[] = {generate._c_string(QUASI_STATIC_UNSTABLE)};

{chr(10).join(functions)}

/* The quasi-static roll model's margin, min(D_f, D_r, R) [N m/rad]: a rest state only where > 0
 * (load_sources.quasi_static_margin). */
{margin}"""

    def evaluate(self, p: np.ndarray, source: int) -> StaticTyreResponse:
        """The loads and their change per unit geometry as <source>_loads computes them."""
        flat = generate._evaluator("p", self.reduced[source])(p)
        return StaticTyreResponse(flat[:4], flat[4:].reshape(4, generate.N_GEO))

    def quasi_static_margin(self, p: np.ndarray) -> float:
        return float(generate._evaluator("p", self.reduced_margin)(p)[0])


def _matrix(block: np.ndarray) -> sympy.Matrix:
    rows, columns = block.shape
    return sympy.Matrix(rows, columns, [sympy.sympify(e) for e in block.flat])


class MechanicalStages:
    """The stages of the native build of the Python FMU fmu_src/<model>.py, on sympy symbols:
    p[k] the parameters (Truck9DoF's table), loads[k] the static tyre loads."""

    def __init__(self, model: str) -> None:
        self.model = model
        self.slave = getattr(importlib.import_module(model), model)
        builder = second_order_builder(self.slave)
        if builder is None:
            raise ValueError(f"{model} is not built on vehicle_fmi/mechanical.py")
        self.library = builder.__module__
        self.specs = tuple(self.slave.parameters)
        if self.specs[: len(load_sources.MODEL_PARAMETERS)] != load_sources.MODEL_PARAMETERS:
            raise ValueError(
                f"{model}'s parameters do not start with Truck9DoF's and the load source's"
                " (truck9dof_lib.load_sources.MODEL_PARAMETERS): its static loads need them"
            )
        p = generate._symbols("p", len(self.specs))
        values = {spec.name: symbol for spec, symbol in zip(self.specs, p)}
        loads = generate._symbols("loads", 4)
        second = builder(values, functions=sympy)
        blocks = first_order_blocks(second, loads)
        if tuple(blocks) != MODEL_BLOCKS:
            raise ValueError(f"first_order_blocks gives {tuple(blocks)}, the C {MODEL_BLOCKS}")
        self.blocks = {name: _matrix(block) for name, block in blocks.items()}
        n_vel = self.blocks["M"].shape[0]
        #: the geometry's blocks: Fw mixed at instantiation, Dzw and Dyw 0 (as Dz_geo, Dy_geo)
        self.geometry_shapes = dict(generate.GEOMETRY_BLOCKS, Fw=(n_vel, generate.N_GEO))
        self.entries = generate.block_entries(self.blocks)
        self.reduced = generate._cse(e for _, e in self.entries)
        self.statics = TruckStatics()
        self.closed_forms = ClosedFormStatics(values)

    def shapes(self) -> dict[str, tuple[int, int]]:
        return {name: matrix.shape for name, matrix in self.blocks.items()}

    def evaluate(self, values: dict) -> tuple[StaticTyreResponse, dict]:
        """The static loads and the first-order model (named as MechanicalModel's attributes,
        and c) as mechanical_native.c's build_model computes them, numpy's solves in place of
        linalg.h's."""
        p = np.array([values[spec.name] for spec in self.specs])
        source = int(values["static_loads"])
        if source == load_sources.TRUCK:
            statics = self.statics.evaluate(p[: len(generate.PARAMETERS)])
        else:
            statics = self.closed_forms.evaluate(p, source)
        blocks = generate._evaluate(
            self.entries, self.reduced, self.shapes(), "p, loads", p, statics.loads
        )
        zero = {name: np.zeros(shape) for name, shape in self.geometry_shapes.items()}
        first = generate._assembled(blocks, zero)
        at_rest = first["Cz"] @ np.linalg.solve(first["A"], first["tyre_force_input"])
        mixed = -blocks["Fe"] @ np.linalg.solve(at_rest, statics.per_geometry)
        ours = generate._assembled(blocks, dict(zero, Fw=mixed))
        ours["speed"], ours["wheelbase"] = values["speed"], values["a"] + values["b"]
        return statics, ours


def check_against_python(stages: MechanicalStages, values: dict) -> None:
    """The static loads and the first-order model as the C computes them, against
    static_tyre_response and the Python model's MechanicalModel, to 1e-9 of each matrix."""
    statics, ours = stages.evaluate(values)
    source = int(values["static_loads"])
    where = stages.statics.where if source == load_sources.TRUCK else stages.closed_forms.where
    expected = StaticTyreResponse(*static_load_response(values, stages.specs))
    generate._compare(vars(statics), expected, stages.model, where)
    if source == load_sources.QUASI_STATIC:
        p = np.array([values[spec.name] for spec in stages.specs])
        margin = quasi_static_margin(values)
        if abs(stages.closed_forms.quasi_static_margin(p) - margin) > 1e-9 * abs(margin):
            raise ValueError(
                f"the generated quasi_static_margin of {stages.model} differs from Python"
            )
    if np.any(ours.pop("c") != 0.0):
        raise ValueError(
            f"the generated model of {stages.model} has a constant rate c, which MechanicalModel"
            " has not (vehicle_fmi/mechanical.py): generate_mechanical.py no longer follows it"
        )
    model = stages.slave.make_stepper(values).eq
    generate._compare(ours, model, stages.model, "vehicle_fmi/mechanical.py, mechanical_model")


def _disturbed(specs: tuple) -> dict:
    """Defaults disturbed otherwise than generate._truck_disturbed: the other crossfall and load
    offset, another wheelbase split, CoG and roll centres (PitchPlane's pitch arm)."""
    values = {spec.name: spec.default for spec in specs}
    values.update(crossfall=-0.03, eccentricity=-0.05, a=2.3, b=1.4, h_s=1.7, h_rc_f=0.7)
    return values


def checked_set_ups(specs: tuple) -> list[dict]:
    """The set-ups each build checks: the defaults and two disturbed ones, each on every load
    source (the given loads uneven), and the other codes of any further variant parameter
    (PitchPlane's half_car) on the disturbed ones."""
    defaults = {spec.name: spec.default for spec in specs}
    bases = [defaults, {**defaults, **generate._truck_disturbed()}, _disturbed(specs)]
    given = {name: 2.0e4 + 3.0e3 * k for k, name in enumerate(load_sources.GIVEN_LOADS)}
    set_ups = [
        {**base, **given, "static_loads": float(source)}
        for base in bases
        for source in range(len(SOURCES))
    ]
    for spec in specs[len(load_sources.MODEL_PARAMETERS) :]:
        set_ups += [
            {**base, spec.name: float(k)} for base in bases[1:] for k in range(1, len(spec.choices))
        ]
    return set_ups


def mechanical_header(model: str) -> str:
    """mechanical_model.h of the Python FMU fmu_src/<model>.py (QuarterCar, PitchPlane)."""
    stages = MechanicalStages(model)
    for values in checked_set_ups(stages.specs):
        check_against_python(stages, values)
    signature = "static void model_blocks(const double *p, const double *loads, ModelBlocks *out)"
    blocks = generate.c_function(
        signature,
        stages.entries,
        ["(void)p, (void)loads;", "memset(out, 0, sizeof *out);"],
        stages.reduced,
    )
    library = stages.library.split(".")[0]
    return f"""/* Generated by fmu_src/native/generate_mechanical.py from {library} ({model}),
 * vehicle_fmi/mechanical.py and truck9dof_lib: do not edit. */
#ifndef MECHANICAL_MODEL_H
#define MECHANICAL_MODEL_H

#include <math.h>
#include <string.h>

#define VEHICLE_NAME {generate._c_string(model)}
{generate.two_axle_defines(model, stages.shapes(), stages.specs)}

/* Row-major blocks of the model (vehicle_fmi/mechanical.py, first_order_blocks of
 * {stages.library}.second_order), in the truck's layout (generate.py, BLOCKS). */
typedef struct {{
{generate.block_struct(stages.shapes())}
}} ModelBlocks;

/* The blocks of the set-up p standing on the static tyre loads `loads` (fl, fr, rl, rr [N]). */
{blocks}

/* What the road geometry w (crossfall change, curvature of the front, then of the rear axle)
 * adds per unit, row-major: Fw, the static load changes pressed on the tyres' coordinates (mixed
 * at instantiation: mechanical_native.c), nothing to the outputs (mechanical_model). */
typedef struct {{
{generate.block_struct(stages.geometry_shapes)}
}} GeometryBlocks;

{stages.statics.c_text()}

{stages.closed_forms.c_text()}

#endif
"""
