/*
 * Truck9DoFNative: the Truck9DoF FMU without Python, for any FMI 2.0 host.
 *
 * The physics is not written here: truck9dof_model.h is generated from
 * fmu_src/truck9dof_lib/equations.py (fmu_src/native/generate.py) and gives the mass matrix,
 * the force, output and relaxation Jacobians, the parameter table and the value references.
 * This file builds the truck's model from them; the FMI face and the stepping are the Python
 * FMU's (fmu_src/vehicle_fmi/slave.py and stepper.py) in C, which it shares with QuarterCar and
 * PitchPlane (mechanical_native.c) in two_axle_vehicle.h: parameter checks with the same
 * messages, static loads in initialisation mode, exact stepping by the matrix exponential with
 * the wheelbase delay cut into its constant pieces, RK4 sub-steps with unilateral tyres near
 * lift-off, and the same statuses for bad input (docs/fmi.md). The road geometry inputs
 * (road_crossfall, road_curvature) reach the rear axle through a delay line of their own and add
 * their own exact contribution (vehicle_fmi/road_geometry.py). What it shares with the N-axle
 * vehicles (multiaxle_native.c) is in delay_line.h, linear_vehicle.h and vehicle_face.h.
 */

#include "fmi2_common.h"
#include "linalg.h"
#include "truck9dof_model.h"
#include "two_axle_vehicle.h"

/* ----- the model (generated blocks -> first-order matrices) ---------------------------------- */

/* The truck's model for model_p (two_axle_vehicle.h's hook): A, B, c, E, the geometry's B_geo
 * and D_geo, the output map and the rest state; every refusal is a ParameterError. */
static int build_model(TwoAxle *t, char *error, size_t size)
{
    size_t used = error_kind(error, PARAMETER_ERROR);
    error += used;
    size -= used;
    if (parameter_problems(t, error, size)) return -1;
    const double *p = t->model_p;
    ModelBlocks blocks;
    ModelBlocks *m = &blocks;
    GeometryBlocks geometry;
    model_blocks(p, m);
    model_geometry(p, &geometry);
    double roll_stiffness = m->roll[0], overturning = m->roll[1];
    if (linear_assemble(&t->model, m) != 0 || linear_assemble_geometry(&t->model, m, &geometry) != 0) {
        snprintf(error, size, "the mass matrix is singular: check the masses and inertias");
        return -1;
    }
    if (roll_problem(roll_stiffness, overturning, error, size)) return -1;
    if (growing_mode_problem(&t->model, error, size)) return -1; /* vehicle_fmi/stepper.py */
    if (linear_rest(&t->model, m) != 0) {
        snprintf(error, size, "unstable set-up: the model has no rest state");
        return -1;
    }
    if (check_stands(t, t->model.out_rest, "the set-up", error, size)) return -1;
    t->delay_s = (p[WHEELBASE_A] + p[WHEELBASE_B]) / p[SPEED];
    return 0;
}
