/*
 * The two-axle vehicles on Truck9DoF's parameters and outputs without Python (truck9dof_native.c,
 * mechanical_native.c): the C twin of vehicle_fmi/stepper.py's ExactStepper behind
 * vehicle_fmi/slave.py's face. The instance, the parameter checks of truck9dof_lib/parameters.py
 * and the refusal of a set-up that cannot stand, with their words; the rest state on the initial
 * road in initialisation mode; exact stepping by the matrix exponential with the wheelbase delay
 * cut into its constant pieces, RK4 sub-steps with unilateral tyres near lift-off, the road
 * geometry's own exact contribution (vehicle_fmi/road_geometry.py).
 *
 * The including file includes fmi2_common.h, linalg.h and its generated header (see
 * linear_vehicle.h and vehicle_face.h for what that gives, and WHEELBASE_A, WHEELBASE_B,
 * ECCENTRICITY, M_S, M_UF, M_UR, GRAVITY, the parameter indices the checks name), then this file,
 * then defines build_model: the model for model_p in t->model (linear_vehicle.h) and t->delay_s.
 */
#ifndef NATIVE_TWO_AXLE_VEHICLE_H
#define NATIVE_TWO_AXLE_VEHICLE_H

#define N_WHEELS 4 /* fl, fr, rl, rr */
#define N_GAMMAS 8
#include "delay_line.h"
#include "linear_vehicle.h"

#define OPERAND (N + 7)          /* [d, u_front(2), u_rear_a(2), u_rear_b(2), 1] */
#define LENGTH (OPERAND + N_Y)   /* the operand's successor, then the outputs */

typedef struct {
    FmuBase base; /* first: the shared functions take any instance as an FmuBase */
    double p[N_PARAMETERS];
    double road_left, road_right;
    int prepared; /* the model below matches p and the initial road */
    LinearModel model;
    double delay_s;
    /* state */
    double buffers[2][LENGTH];
    int current;
    double outputs[N_OUTPUTS];
    double min_force, liftoff_s;
    DelayLine delay;
    /* the fast matrix of the last (step, split), and recent exponentials */
    double G[LENGTH * OPERAND];
    double last_step, last_split;
    GammaCache gammas;
    /* the road geometry (after the rest: the usual step's data keep their places) */
    double road_crossfall, road_curvature, initial_road_crossfall;
    double model_p[N_PARAMETERS]; /* p with the initial road_crossfall in 'crossfall' */
    GeometryDrive geometry;
    double *ends; /* the switch points of a lift-off step */
    size_t ends_capacity;
} TwoAxle;

#define VEHICLE TwoAxle
static int vehicle_step(TwoAxle *t, double time_s, double step_s, double left, double right,
    double crossfall_change, double curvature, char *why, size_t size);

static void vehicle_release(TwoAxle *t)
{
    delay_free(&t->delay);
    geometry_release(&t->geometry);
    free(t->ends);
}

#include "vehicle_face.h"

/* ----- the set-up (Truck9DoF's parameter table and checks) ------------------------------------ */

/* An error begins with the Python exception the pythonfmu twin reports: error_kind writes it
 * and returns its length. */
static const char PARAMETER_ERROR[] = "ParameterError: ";

static size_t error_kind(char *error, const char *kind)
{
    strcpy(error, kind);
    return strlen(kind);
}

/* Build the model for model_p (the hook of the including file): A, B, c, E, the geometry's B_geo
 * and D_geo, the output map, the rest state (checked to stand) and delay_s. 0, or -1 with
 * "<Python exception type>: <message>" in error, as the pythonfmu twin reports it. */
static int build_model(TwoAxle *t, char *error, size_t size);

/* Truck9DoF's parameter checks (truck9dof_lib/parameters.py, parameter_problems). */
static int parameter_problems(const TwoAxle *t, char *out, size_t size)
{
    const double *p = t->model_p;
    if (!range_problems(p, out, size) && fabs(p[CROSSFALL]) > MAX_ABS_CROSSFALL)
        crossfall_problem(p[CROSSFALL], out, size);
    return out[0] != '\0';
}

static const char *const WHEELS[4] = {"front left", "front right", "rear left", "rear right"};

/* Refuse a static equilibrium with a tyre at or below 0 N (vehicle_fmi/stepper.py,
 * _check_stands): 1 with the message, naming the tyre. */
static int check_stands(const TwoAxle *t, const double *tyre_forces, const char *what, char *out, size_t size)
{
    int lowest = 0;
    for (int i = 1; i < 4; i++)
        if (tyre_forces[i] < tyre_forces[lowest]) lowest = i;
    if (tyre_forces[lowest] > 0.0) return 0;
    char e[64], cf[64];
    const double *p = t->model_p; /* the set-up the model is built for, as Python's values */
    double weight = (p[M_S] + p[M_UF] + p[M_UR]) * p[GRAVITY];
    snprintf(out, size,
        "%s cannot stand: its static equilibrium puts the %s tyre at %.4g N (<= 0 N) against a"
        " weight of %.4g N; check 'eccentricity' (= %s m), 'crossfall' (= %s), 'h_s', 'track_f'"
        " and 'track_r'",
        what, WHEELS[lowest], tyre_forces[lowest], weight, repr(e, sizeof e, p[ECCENTRICITY]),
        repr(cf, sizeof cf, p[CROSSFALL]));
    return 1;
}

/* Truck9DoF's roll-stability test (truck9dof_lib/equations.py, check_roll_stability): 1 with
 * the message if gravity's overturning stiffness reaches the roll stiffness. */
static int roll_problem(double roll_stiffness, double overturning, char *error, size_t size)
{
    if (overturning < roll_stiffness) return 0;
    snprintf(error, size,
        "roll-unstable set-up: gravity's overturning stiffness m_s*g*(h_s - h_rc) = %.4g N"
        " m/rad exceeds the roll stiffness %.4g N m/rad of springs (k_f, k_r,"
        " spring_track_f/r), anti-roll bars (k_arb_f/r) and tyres (k_t_f/r, track_f/r);"
        " lower h_s or stiffen the suspension",
        overturning, roll_stiffness);
    return 1;
}

static void publish(TwoAxle *t, const double *values)
{
    memcpy(t->outputs, values, N_Y * sizeof(double));
    t->outputs[N_Y] = t->liftoff_s;
    t->min_force = lowest_wheel_force(values);
}

/* At rest on the initial road heights under all four wheels, and the initial curvature at both
 * axles (its crossfall is the model's: no change). */
static int start(TwoAxle *t, char *error, size_t size)
{
    double road[4] = {t->road_left, t->road_right, t->road_left, t->road_right}, w[N_GEO];
    int geometry = geometry_start(&t->geometry, &t->delay_s, 0.0, t->road_curvature, w);
    if (geometry < 0 || delay_start(&t->delay, t->delay_s, t->road_left, t->road_right) != 0) {
        snprintf(error, size, "out of memory");
        return -1;
    }
    const double *initial = geometry ? w : NULL;
    memset(t->buffers, 0, sizeof t->buffers);
    t->current = 0;
    double *z = t->buffers[0];
    linear_static_deviation(&t->model, road, initial, z);
    z[OPERAND - 1] = 1.0;
    t->last_step = t->last_split = NAN;
    t->gammas.count = t->gammas.next = 0;
    t->liftoff_s = 0.0;
    double unclipped[N_WHEELS];
    linear_wheel_forces(&t->model, z, road, initial, unclipped);
    char what[512];
    initial_road_words(what, sizeof what, t->road_left, t->road_right, t->road_curvature, t->model_p[SPEED]);
    if (check_stands(t, unclipped, what, error, size)) return -1;
    double values[N_Y];
    linear_outputs(&t->model, z, road, initial, values);
    publish(t, values);
    return 0;
}

/* Build the model and put the vehicle at rest, unless that is done for the current set-up. An
 * error is "<Python exception type>: <message>", as the pythonfmu twin reports it. */
static int model_prepare(fmi2Component c, char *error, size_t size)
{
    TwoAxle *t = c;
    if (t->base.phase == STEPPING || t->prepared) return 0;
    if (initial_road_problem(t->road_left, t->road_right, error, size)) return -1;
    if (initial_geometry(t, error, size)) return -1;
    if (build_model(t, error, size) != 0) return -1;
    size_t used = error_kind(error, PARAMETER_ERROR);
    if (start(t, error + used, size - used) != 0) return -1;
    t->prepared = 1;
    return 0;
}

/* ----- exact discretisation (vehicle_fmi/stepper.py) ----------------------------------------- */

/* G: [d_new, 0 (6), 1, outputs] = G [d, u_f, u_rear_a, u_rear_b, 1]. */
static int fast_matrix(TwoAxle *t, double step_s, double split_s)
{
    double key_step = round10(step_s), key_split = round10(split_s);
    memset(t->G, 0, sizeof t->G);
    if (linear_fast_matrix(&t->model, &t->gammas, key_step, &key_split, 1, t->G, OPERAND) != 0) return -1;
    t->G[(OPERAND - 1) * OPERAND + OPERAND - 1] = 1.0; /* carry the 1 */
    t->last_step = step_s;
    t->last_split = split_s;
    return 0;
}

/* RK4 over each constant-input piece, with unilateral tyre contact; with the geometry active, the
 * pieces are cut at its switch points too. 0, or -1 with why filled when the result is not
 * finite or a tyre force is beyond any tyre's (vehicle_fmi/stepper.py); -2 out of memory. */
static int step_with_liftoff(TwoAxle *t, double step_s, double end_s, double left, double right, const Piece *pieces,
    int n_pieces, int geometry, char *why, size_t size)
{
    int n_ends = switch_points(&t->delay, &n_pieces, 1, geometry ? &t->geometry : NULL, step_s, &t->ends,
        &t->ends_capacity);
    if (n_ends < 0) return -2;
    double d[N], road[4] = {0}, w[N_GEO];
    const double *piece_w = geometry ? w : NULL;
    memcpy(d, t->buffers[t->current], sizeof d);
    double begin = 0.0, airborne = 0.0;
    for (int e = 0; e < n_ends; e++) {
        double end = t->ends[e];
        int p = 0;
        while (pieces[p].end < end) p++; /* the piece covering [begin, end] */
        road[0] = left;
        road[1] = right;
        road[2] = pieces[p].left;
        road[3] = pieces[p].right;
        if (geometry) geometry_values_at(&t->geometry, end, w);
        linear_substeps(&t->model, d, road, piece_w, end - begin, &airborne);
        begin = end;
    }
    double values[N_Y];
    linear_outputs(&t->model, d, road, piece_w, values);
    if (linear_result_problem(d, values, end_s, left, right, why, size) != 0) return -1;
    memcpy(t->buffers[t->current], d, sizeof d);
    t->liftoff_s += airborne;
    publish(t, values);
    return 0;
}

/* Advance from time_s by step_s with the front heights and geometry held. 0; -1, the step
 * discarded, with why filled; -2 out of memory. */
static int vehicle_step(TwoAxle *t, double time_s, double step_s, double left, double right,
    double crossfall_change, double curvature, char *why, size_t size)
{
    if (step_too_long(step_s, why, size)) return -1;
    int n = delay_advance(&t->delay, time_s, step_s, left, right);
    if (n < 0) return -2;
    int geometry = geometry_advance(&t->geometry, time_s, step_s, crossfall_change, curvature);
    if (geometry < 0) return -2;
    const Piece *pieces = t->delay.pieces;
    if (n <= 2 && t->min_force > t->model.margin_n) {
        double split = 0.0, a_left = 0.0, a_right = 0.0, b_left, b_right;
        if (n == 2) {
            split = pieces[0].end;
            a_left = pieces[0].left;
            a_right = pieces[0].right;
        }
        b_left = pieces[n - 1].left;
        b_right = pieces[n - 1].right;
        if (step_s != t->last_step || !(fabs(split - t->last_split) <= 1e-10))
            if (fast_matrix(t, step_s, split) != 0) return -2;
        double *z = t->buffers[t->current], *next = t->buffers[1 - t->current];
        z[N] = left;
        z[N + 1] = right;
        z[N + 2] = a_left;
        z[N + 3] = a_right;
        z[N + 4] = b_left;
        z[N + 5] = b_right;
        for (int i = 0; i < LENGTH; i++) {
            double value = 0.0;
            const double *row = &t->G[i * OPERAND];
            for (int j = 0; j < OPERAND; j++) value += row[j] * z[j];
            next[i] = value;
        }
        int piecewise = 0; /* the geometry switches more than once in the step */
        if (geometry) {
            double added[N + N_Y];
            piecewise = geometry_contribution(&t->model, &t->geometry, step_s, added);
            if (piecewise < 0) return -2;
            if (!piecewise) {
                for (int i = 0; i < N; i++) next[i] += added[i];
                for (int i = 0; i < N_Y; i++) next[OPERAND + i] += added[N + i];
            }
        }
        const double *values = next + OPERAND;
        double lowest;
        if (!piecewise && linear_fast_accepted(&t->model, values, &lowest)) {
            t->current = 1 - t->current;
            memcpy(t->outputs, values, N_Y * sizeof(double));
            t->outputs[N_Y] = t->liftoff_s;
            t->min_force = lowest;
            return 0;
        }
    }
    return step_with_liftoff(t, step_s, time_s + step_s, left, right, pieces, n, geometry, why, size);
}

#endif
