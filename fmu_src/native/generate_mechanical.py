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
from truck9dof_lib.model import static_tyre_response  # noqa: E402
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
        if tuple(self.slave.parameters) != tuple(generate.PARAMETERS):
            raise ValueError(f"{model}'s parameters are not Truck9DoF's: its static loads are")
        p = generate._symbols("p", len(generate.PARAMETERS))
        values = {spec.name: symbol for spec, symbol in zip(generate.PARAMETERS, p)}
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

    def shapes(self) -> dict[str, tuple[int, int]]:
        return {name: matrix.shape for name, matrix in self.blocks.items()}

    def evaluate(self, values: dict) -> tuple[StaticTyreResponse, dict]:
        """The static loads and the first-order model (named as MechanicalModel's attributes,
        and c) as mechanical_native.c's build_model computes them, numpy's solves in place of
        linalg.h's."""
        p = np.array([values[spec.name] for spec in generate.PARAMETERS])
        statics = self.statics.evaluate(p)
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
    generate._compare(
        vars(statics), StaticTyreResponse(*static_tyre_response(values)), stages.model,
        stages.statics.where,
    )  # fmt: skip
    if np.any(ours.pop("c") != 0.0):
        raise ValueError(
            f"the generated model of {stages.model} has a constant rate c, which MechanicalModel"
            " has not (vehicle_fmi/mechanical.py): generate_mechanical.py no longer follows it"
        )
    model = stages.slave.make_stepper(values).eq
    generate._compare(ours, model, stages.model, "vehicle_fmi/mechanical.py, mechanical_model")


def _disturbed() -> dict:
    """Defaults disturbed otherwise than generate._truck_disturbed: the other crossfall and load
    offset, another wheelbase split, CoG and roll centres (PitchPlane's pitch arm)."""
    values = {spec.name: spec.default for spec in generate.PARAMETERS}
    values.update(crossfall=-0.03, eccentricity=-0.05, a=2.3, b=1.4, h_s=1.7, h_rc_f=0.7)
    return values


def mechanical_header(model: str) -> str:
    """mechanical_model.h of the Python FMU fmu_src/<model>.py (QuarterCar, PitchPlane)."""
    stages = MechanicalStages(model)
    defaults = {spec.name: spec.default for spec in generate.PARAMETERS}
    for values in (defaults, generate._truck_disturbed(), _disturbed()):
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
{generate.two_axle_defines(model, stages.shapes())}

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

#endif
"""
