/*
 * The N-axle vehicles without Python (TractorSemitrailerNative, Tractor4x2SemitrailerNative):
 * one C file for every vehicle of fmu_src/multiaxle_lib, its sizes and its physics from the
 * generated multiaxle_model.h (fmu_src/native/generate.py, from multiaxle_lib/equations.py and
 * the vehicle's parameter file: the bodies with their payloads, the design-load system, the
 * design loads of its solution, and the blocks of the affine model).
 *
 * This file is the C twin of vehicle_fmi/multi_stepper.py (MultiAxleStepper) behind
 * vehicle_fmi/slave.py's face (MultiAxleSlave), with the parameter checks of
 * multiaxle_lib/model.py and their words: static loads in initialisation mode; N - 1 delayed
 * axles, each reading the first axle's road staircase through a delay line of its own; the usual
 * step one matrix-vector product with a matrix kept for its (step, split of every delayed axle);
 * RK4 sub-steps with unilateral tyres over the pieces between all the switch points near
 * lift-off; the same statuses for bad input (docs/fmi.md, docs/semitrailer.md). The road
 * geometry inputs reach every axle and every body's CoG (its station clamped at the first axle)
 * through delay lines of their own and add their own exact contribution, the lift-off steps cut
 * at their switch points too (vehicle_fmi/road_geometry.py). The delay line, the linear model,
 * the geometry and the FMI face are the truck's (delay_line.h, linear_vehicle.h, vehicle_face.h).
 */

#include "fmi2_common.h"
#include "linalg.h"
#include "multiaxle_model.h"

#define N_DELAYED (N_AXLES - 1)
#define N_GAMMAS (2 * N_AXLES + 4) /* a fast matrix takes N_AXLES exponentials */
#include "delay_line.h"
#include "linear_vehicle.h"

#define OPERAND (N + 3 + 4 * N_DELAYED) /* [d, u_1 (2), per delayed axle: u_a (2), u_b (2), 1] */
#define ROWS (N + N_Y)                  /* [d_new, outputs] */

typedef struct {
    FmuBase base; /* first: the shared functions take any instance as an FmuBase */
    double p[N_PARAMETERS];
    double road_left, road_right;
    int prepared; /* the model below matches p and the initial road */
    LinearModel model;
    double delays_s[N_DELAYED];
    /* state */
    double d[N], operand[OPERAND], result[ROWS];
    double outputs[N_OUTPUTS];
    double min_force, liftoff_s;
    DelayLine delay[N_DELAYED];
    double *ends; /* the switch points of a lift-off step */
    size_t ends_capacity;
    /* the fast matrix of the last (step, splits), rounded to 0.1 ns, and recent exponentials */
    double G[ROWS * OPERAND];
    double key[1 + N_DELAYED];
    GammaCache gammas;
    /* the road geometry (after the rest: the usual step's data keep their places) */
    double road_crossfall, road_curvature, initial_road_crossfall;
    double model_p[N_PARAMETERS]; /* p with the initial road_crossfall in 'crossfall' */
    double station_delays_s[N_STATIONS - 1]; /* the geometry's: delayed axles, then the CoGs */
    GeometryDrive geometry;
} Vehicle;

#define VEHICLE Vehicle
static int vehicle_step(Vehicle *v, double time_s, double step_s, double left, double right,
    double crossfall_change, double curvature, char *why, size_t size);

static void vehicle_release(Vehicle *v)
{
    for (int a = 0; a < N_DELAYED; a++) delay_free(&v->delay[a]);
    geometry_release(&v->geometry);
    free(v->ends);
}

#include "vehicle_face.h"

/* ----- the set-up (multiaxle_lib/model.py) ---------------------------------------------------- */

/* Every reason the parameter set is unusable, each naming the parameter at fault. */
static int parameter_problems(const Vehicle *v, char *out, size_t size)
{
    const double *p = v->model_p;
    if (range_problems(p, out, size)) return 1;
    char problem[512], a[64], b[64];
    if (fabs(p[CROSSFALL]) > MAX_ABS_CROSSFALL) {
        crossfall_problem(p[CROSSFALL], problem, sizeof problem);
        append_problem(out, size, problem);
    }
    if (p[X_AXLE[0]] != 0.0) {
        snprintf(problem, sizeof problem,
            "parameter '%s' = %s m must be 0: stations are measured from the first axle",
            PARAMETER_TABLE[X_AXLE[0]].name, repr(a, sizeof a, p[X_AXLE[0]]));
        append_problem(out, size, problem);
    }
    for (int i = 1; i < N_AXLES; i++)
        if (!(p[X_AXLE[i]] > p[X_AXLE[i - 1]])) {
            snprintf(problem, sizeof problem, "parameter '%s' = %s m must lie behind axle %d (%s = %s m)",
                PARAMETER_TABLE[X_AXLE[i]].name, repr(a, sizeof a, p[X_AXLE[i]]), i,
                PARAMETER_TABLE[X_AXLE[i - 1]].name, repr(b, sizeof b, p[X_AXLE[i - 1]]));
            append_problem(out, size, problem);
        }
    for (int i = 0; i < N_AXLES; i++)
        if (!(p[AXLE_H_U[i]] < p[AXLE_H_RC[i]])) {
            snprintf(problem, sizeof problem,
                "parameter '%s' = %s m must lie above the axle's wheel centre '%s' = %s m",
                PARAMETER_TABLE[AXLE_H_RC[i]].name, repr(a, sizeof a, p[AXLE_H_RC[i]]),
                PARAMETER_TABLE[AXLE_H_U[i]].name, repr(b, sizeof b, p[AXLE_H_U[i]]));
            append_problem(out, size, problem);
        }
    return out[0] != '\0';
}

/* Refuse a static equilibrium with a wheel at or below 0 N (multi_stepper.py,
 * check_wheels_stand), naming the wheel. */
static int check_stands(const Vehicle *v, const double *forces, const char *what, char *out, size_t size)
{
    int lowest = 0;
    for (int i = 1; i < N_WHEELS; i++)
        if (forces[i] < forces[lowest]) lowest = i;
    if (forces[lowest] > 0.0) return 0;
    char cf[64];
    snprintf(out, size,
        "ParameterError: %s cannot stand: its static equilibrium puts wheel %s at %.4g N (<= 0 N);"
        " check the load offsets (eccentricities), the 'crossfall' (= %s), the CoG heights and the"
        " tracks",
        what, WHEEL_NAMES[lowest], forces[lowest], repr(cf, sizeof cf, v->model_p[CROSSFALL]));
    return 1;
}

/* VehicleEquations (multiaxle_lib/equations.py) and MultiAxleStepper's model for model_p: the
 * bodies, the design loads, the blocks, A, B, c, E, the geometry's B_geo, D_geo and stations,
 * the output map and the rest state. An error is "<Python exception type>: <message>", as the
 * pythonfmu vehicle reports it. */
static int build_model(Vehicle *v, char *error, size_t size)
{
    static const char *const kind = "ParameterError: ";
    strcpy(error, kind);
    if (parameter_problems(v, error + strlen(kind), size - strlen(kind))) return -1;
    const double *p = v->model_p;
    double body[N_BODY_VALUES], qd[N_DESIGN], loads[N_LOADS], offsets[N_STATIONS];
    double *design = malloc(sizeof(double) * N_DESIGN * N_DESIGN);
    ModelBlocks *m = malloc(sizeof *m);
    GeometryBlocks *geometry = malloc(sizeof *geometry);
    int status = -1;
    if (design == NULL || m == NULL || geometry == NULL) {
        snprintf(error, size, "MemoryError: out of memory");
        goto done;
    }
    model_bodies(p, body);
    model_design(p, body, design, qd);
    if (solve(N_DESIGN, design, qd, 1) != 0) {
        snprintf(error, size,
            "ParameterError: the set-up of %s has no static equilibrium (Singular matrix): check that"
            " every body stands on its axles and the coupling",
            VEHICLE_NAME);
        goto done;
    }
    model_loads(p, body, qd, loads);
    model_blocks(p, body, loads, m);
    model_geometry(p, body, loads, geometry);
    if (linear_assemble(&v->model, m) != 0 || linear_assemble_geometry(&v->model, m, geometry) != 0) {
        /* np.linalg.inv of the mass matrix */
        snprintf(error, size,
            "ParameterError: the set-up of %s has no static equilibrium (Singular matrix): check that"
            " every body stands on its axles and the coupling",
            VEHICLE_NAME);
        goto done;
    }
    for (int i = 0; i < N * N; i++)
        if (!isfinite(v->model.A[i])) { /* numpy's eigvals refuses it so */
            snprintf(error, size, "LinAlgError: Array must not contain infs or NaNs");
            goto done;
        }
    strcpy(error, kind);
    if (growing_mode_problem(&v->model, error + strlen(kind), size - strlen(kind))) goto done;
    if (linear_rest(&v->model, m) != 0) {
        snprintf(error, size, "LinAlgError: Singular matrix");
        goto done;
    }
    if (check_stands(v, v->model.out_rest, "the set-up", error, size)) goto done;
    for (int a = 0; a < N_DELAYED; a++) v->delays_s[a] = (p[X_AXLE[a + 1]] - p[X_AXLE[0]]) / p[SPEED];
    model_stations(p, body, offsets);
    for (int s = 1; s < N_STATIONS; s++) v->station_delays_s[s - 1] = offsets[s] / p[SPEED];
    status = 0;
done:
    free(design);
    free(m);
    free(geometry);
    return status;
}

static void publish(Vehicle *v, const double *values)
{
    memcpy(v->outputs, values, N_Y * sizeof(double));
    v->outputs[N_Y] = v->liftoff_s;
    v->min_force = lowest_wheel_force(values);
}

/* At rest on the initial road heights under every wheel, and the initial curvature at every
 * station (its crossfall is the model's: no change) (MultiAxleStepper.start). */
static int start(Vehicle *v, char *error, size_t size)
{
    double road[N_WHEELS], w[N_GEO];
    for (int i = 0; i < N_AXLES; i++) {
        road[2 * i] = v->road_left;
        road[2 * i + 1] = v->road_right;
    }
    int geometry = geometry_start(&v->geometry, v->station_delays_s, 0.0, v->road_curvature, w);
    if (geometry < 0) {
        snprintf(error, size, "MemoryError: out of memory");
        return -1;
    }
    const double *initial = geometry ? w : NULL;
    linear_static_deviation(&v->model, road, initial, v->d);
    memset(v->operand, 0, sizeof v->operand);
    v->operand[OPERAND - 1] = 1.0;
    for (int a = 0; a < N_DELAYED; a++)
        if (delay_start(&v->delay[a], v->delays_s[a], v->road_left, v->road_right) != 0) {
            snprintf(error, size, "MemoryError: out of memory");
            return -1;
        }
    v->key[0] = NAN;
    v->gammas.count = v->gammas.next = 0;
    v->liftoff_s = 0.0;
    double unclipped[N_WHEELS];
    linear_wheel_forces(&v->model, v->d, road, initial, unclipped);
    char what[512];
    initial_road_words(what, sizeof what, v->road_left, v->road_right, v->road_curvature, v->model_p[SPEED]);
    if (check_stands(v, unclipped, what, error, size)) return -1;
    double values[N_Y];
    linear_outputs(&v->model, v->d, road, initial, values);
    publish(v, values);
    return 0;
}

/* Build the model and put the vehicle at rest, unless that is done for the current set-up. */
static int model_prepare(fmi2Component c, char *error, size_t size)
{
    Vehicle *v = c;
    if (v->base.phase == STEPPING || v->prepared) return 0;
    if (initial_road_problem(v->road_left, v->road_right, error, size)) return -1;
    if (initial_geometry(v, error, size)) return -1;
    if (build_model(v, error, size) != 0 || start(v, error, size) != 0) return -1;
    v->prepared = 1;
    return 0;
}

/* ----- stepping (vehicle_fmi/multi_stepper.py) ------------------------------------------------ */

/* RK4 over each piece between the switch points of all delayed axles (and geometry stations,
 * when active), with unilateral tyre contact. 0; -1 with why filled when the result is not
 * finite or a tyre force is beyond any tyre's; -2 out of memory. */
static int step_with_liftoff(Vehicle *v, double time_s, double step_s, double left, double right,
    const int *counts, int geometry, char *why, size_t size)
{
    int unique = switch_points(v->delay, counts, N_DELAYED, geometry ? &v->geometry : NULL, step_s, &v->ends,
        &v->ends_capacity);
    if (unique < 0) return -2;
    double d[N], road[N_WHEELS] = {0}, w[N_GEO];
    const double *piece_w = geometry ? w : NULL;
    memcpy(d, v->d, sizeof d);
    road[0] = left;
    road[1] = right;
    double begin = 0.0, airborne = 0.0;
    for (int e = 0; e < unique; e++) {
        double end = v->ends[e];
        for (int a = 0; a < N_DELAYED; a++) { /* the piece covering [begin, end] */
            const Piece *pieces = v->delay[a].pieces;
            int i = 0;
            while (pieces[i].end < end) i++;
            road[2 * (a + 1)] = pieces[i].left;
            road[2 * (a + 1) + 1] = pieces[i].right;
        }
        if (geometry) geometry_values_at(&v->geometry, end, w);
        double duration = end - begin;
        if (duration > 0.0) linear_substeps(&v->model, d, road, piece_w, duration, &airborne);
        begin = end;
    }
    double values[N_Y];
    linear_outputs(&v->model, d, road, piece_w, values);
    if (linear_result_problem(d, values, time_s + step_s, left, right, why, size) != 0) return -1;
    memcpy(v->d, d, sizeof d);
    v->liftoff_s += airborne;
    publish(v, values);
    return 0;
}

/* Advance from time_s by step_s with the first axle's heights held at (left, right) and its
 * geometry at (crossfall_change, curvature); the delayed axles and stations read their part of
 * the stored staircases. 0; -1, the step discarded, with why filled; -2 out of memory. */
static int vehicle_step(Vehicle *v, double time_s, double step_s, double left, double right,
    double crossfall_change, double curvature, char *why, size_t size)
{
    if (step_too_long(step_s, why, size)) return -1;
    int counts[N_DELAYED], fast = v->min_force > v->model.margin_n;
    for (int a = 0; a < N_DELAYED; a++) {
        counts[a] = delay_advance(&v->delay[a], time_s, step_s, left, right);
        if (counts[a] < 0) return -2;
        if (counts[a] > 2) fast = 0;
    }
    int geometry = geometry_advance(&v->geometry, time_s, step_s, crossfall_change, curvature);
    if (geometry < 0) return -2;
    if (fast) {
        double *operand = v->operand, key[1 + N_DELAYED];
        memcpy(operand, v->d, sizeof v->d);
        operand[N] = left;
        operand[N + 1] = right;
        key[0] = round10(step_s);
        for (int a = 0; a < N_DELAYED; a++) {
            const Piece *pieces = v->delay[a].pieces;
            double split = 0.0, a_left = 0.0, a_right = 0.0;
            if (counts[a] == 2) {
                split = pieces[0].end;
                a_left = pieces[0].left;
                a_right = pieces[0].right;
            }
            double *slot = &operand[N + 2 + 4 * a];
            slot[0] = a_left;
            slot[1] = a_right;
            slot[2] = pieces[counts[a] - 1].left;
            slot[3] = pieces[counts[a] - 1].right;
            key[1 + a] = round10(split); /* 0.1 ns: the same matrix is found again */
        }
        int same = 1;
        for (int i = 0; i <= N_DELAYED; i++) same &= key[i] == v->key[i];
        if (!same) {
            if (linear_fast_matrix(&v->model, &v->gammas, key[0], key + 1, N_DELAYED, v->G, N) != 0) {
                v->key[0] = NAN;
                return -2;
            }
            memcpy(v->key, key, sizeof key);
        }
        for (int i = 0; i < ROWS; i++) {
            double value = 0.0;
            const double *row = &v->G[i * OPERAND];
            for (int j = 0; j < OPERAND; j++) value += row[j] * operand[j];
            v->result[i] = value;
        }
        int piecewise = 0; /* a station's geometry switches more than once in the step */
        if (geometry) {
            double added[ROWS];
            piecewise = geometry_contribution(&v->model, &v->geometry, step_s, added);
            if (piecewise < 0) return -2;
            if (!piecewise)
                for (int i = 0; i < ROWS; i++) v->result[i] += added[i];
        }
        const double *values = v->result + N;
        double lowest;
        if (!piecewise && linear_fast_accepted(&v->model, values, &lowest)) {
            memcpy(v->d, v->result, sizeof v->d);
            memcpy(v->outputs, values, N_Y * sizeof(double));
            v->outputs[N_Y] = v->liftoff_s;
            v->min_force = lowest;
            return 0;
        }
    }
    return step_with_liftoff(v, time_s, step_s, left, right, counts, geometry, why, size);
}
