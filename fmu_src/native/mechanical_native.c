/*
 * QuarterCarNative and PitchPlaneNative: the models built on vehicle_fmi/mechanical.py without
 * Python, one C file for every such model, its physics from the generated mechanical_model.h
 * (fmu_src/native/generate_mechanical.py, from the model's second_order and mechanical.py's
 * first_order_blocks: the model's blocks on its static tyre loads; and the 9-DoF truck's own
 * blocks, for those loads).
 *
 * This file computes at instantiation what the Python model computes numerically, in its order
 * and with its words (quartercar_lib/model.py, pitchplane_lib/model.py): the static loads each
 * corner stands on (static_loads: Truck9DoF's rest state, truck9dof_lib.model,
 * static_tyre_response), the model's first-order matrices (linear_assemble), the road geometry's
 * static load changes pressed on the tyres' coordinates (mix_geometry: mechanical_model), and
 * ExactStepper's checks. The FMI face and the stepping are the truck's (two_axle_vehicle.h,
 * linear_vehicle.h, vehicle_face.h).
 */

#include "fmi2_common.h"
#include "linalg.h"
#include "mechanical_model.h"
#include "two_axle_vehicle.h"

static const char SINGULAR[] = "LinAlgError: Singular matrix"; /* numpy's words */

/* numpy's eigvals refuses a matrix with an inf or NaN so: 1 with its words. */
static int not_finite(int n, const double *A, char *error, size_t size)
{
    for (int i = 0; i < n * n; i++)
        if (!isfinite(A[i])) {
            snprintf(error, size, "LinAlgError: Array must not contain infs or NaNs");
            return 1;
        }
    return 0;
}

/* ----- where the static loads come from: Truck9DoF's rest state ------------------------------ */

_Static_assert(TRUCK_N_GEO == N_GEO, "the truck's geometry inputs are the model's");

/* The static tyre loads (fl, fr, rl, rr [N]) on a level road with the set-up's crossfall and
 * eccentricity, and their change per unit road geometry (N_WHEELS x N_GEO, row-major), as
 * static_tyre_response computes them: the truck's blocks assembled as linear_assemble does
 * (A = [K; M^-1 Fx; Rx], c, B_geo), truck_equations' checks (check_roll_stability: the roll
 * margin, the eigenvalue test), then A [x X] = -[c B_geo] and the tyre forces of x and X. 0, or
 * -1 with "<Python exception type>: <message>" in error. */
static int truck_static_loads(const double *p, double *loads, double *per_geometry, char *error, size_t size)
{
    enum { NT = TRUCK_N_STATES, NV = TRUCK_N_VEL, W = NT + 1 + TRUCK_N_GEO, R = 1 + TRUCK_N_GEO };
    TruckBlocks *m = malloc(sizeof *m);
    TruckGeometryBlocks *g = malloc(sizeof *g);
    double *A = malloc(sizeof(double) * NT * NT), *rhs = malloc(sizeof(double) * NV * W);
    double *rest = malloc(sizeof(double) * NT * R);
    int status = -1;
    if (m == NULL || g == NULL || A == NULL || rhs == NULL || rest == NULL) {
        snprintf(error, size, "MemoryError: out of memory");
        goto done;
    }
    truck_blocks(p, m);
    truck_geometry(p, g);
    for (int i = 0; i < NV; i++) { /* M^-1 [Fx, f0, Fw] */
        memcpy(&rhs[i * W], &m->Fx[i * NT], NT * sizeof(double));
        rhs[i * W + NT] = m->f0[i];
        memcpy(&rhs[i * W + NT + 1], &g->Fw[i * TRUCK_N_GEO], TRUCK_N_GEO * sizeof(double));
    }
    if (solve(NV, m->M, rhs, W) != 0) { /* np.linalg.inv of the mass matrix */
        snprintf(error, size, "%s", SINGULAR);
        goto done;
    }
    memset(rest, 0, sizeof(double) * NT * R); /* -[c, B_geo], row by row */
    for (int i = 0; i < NT; i++) {
        double *row = &A[i * NT], *minus = &rest[i * R];
        if (i < TRUCK_N_POS) {
            memcpy(row, &m->K[i * NT], NT * sizeof(double));
        } else if (i < TRUCK_N_POS + NV) {
            const double *solved = &rhs[(i - TRUCK_N_POS) * W];
            memcpy(row, solved, NT * sizeof(double));
            for (int k = 0; k < R; k++) minus[k] = -solved[NT + k];
        } else {
            memcpy(row, &m->Rx[(i - TRUCK_N_POS - NV) * NT], NT * sizeof(double));
            minus[0] = -m->r0[i - TRUCK_N_POS - NV];
        }
    }
    size_t used = error_kind(error, PARAMETER_ERROR);
    if (roll_problem(m->roll[0], m->roll[1], error + used, size - used)) goto done;
    if (not_finite(NT, A, error, size)) goto done;
    used = error_kind(error, PARAMETER_ERROR);
    if (growing_mode_test(NT, A, error + used, size - used)) goto done;
    if (solve(NT, A, rest, R) != 0) {
        snprintf(error, size, "%s", SINGULAR);
        goto done;
    }
    for (int i = 0; i < N_WHEELS; i++)
        for (int k = 0; k < R; k++) {
            double value = k == 0 ? m->fz0[i] : g->Dzw[i * TRUCK_N_GEO + k - 1];
            for (int j = 0; j < NT; j++) value += m->Cz[i * NT + j] * rest[j * R + k];
            if (k == 0) loads[i] = value;
            else per_geometry[i * N_GEO + k - 1] = value;
        }
    status = 0;
done:
    free(m);
    free(g);
    free(A);
    free(rhs);
    free(rest);
    return status;
}

/* ----- where the static loads come from: the source static_loads names ----------------------- */

/* The static tyre loads and their change per unit road geometry of the source the parameter
 * static_loads picks (truck9dof_lib/load_sources.py, static_load_response, after the parameter
 * checks): the truck's rest state, or a closed form (generated: mechanical_model.h), the
 * quasi-static roll model only where it has a rest state. 0, or -1 with the message in error. */
static int static_loads(const double *p, double *loads, double *per_geometry, char *error, size_t size)
{
    switch ((int)p[STATIC_LOADS]) {
    case SOURCE_TRUCK: return truck_static_loads(p, loads, per_geometry, error, size);
    case SOURCE_QUASI_STATIC: {
        double margin;
        quasi_static_margin(p, &margin);
        if (!(margin > 0.0)) {
            size_t used = error_kind(error, PARAMETER_ERROR);
            snprintf(error + used, size - used, "%s", QUASI_STATIC_UNSTABLE);
            return -1;
        }
        quasi_static_loads(p, loads, per_geometry);
        return 0;
    }
    case SOURCE_RIGID: rigid_loads(p, loads, per_geometry); return 0;
    case SOURCE_LEVEL: level_loads(p, loads, per_geometry); return 0;
    case SOURCE_GIVEN: given_loads(p, loads, per_geometry); return 0;
    default: /* parameter_problems refused any other code */
        snprintf(error, size, "ValueError: static_loads = %g is no source", p[STATIC_LOADS]);
        return -1;
    }
}

/* ----- the model (vehicle_fmi/mechanical.py) ------------------------------------------------- */

/* The static load changes per unit geometry G (N_WHEELS x N_GEO) as forces Fw on the tyres'
 * coordinates such that at rest each tyre carries exactly its change (mechanical_model: pressing
 * @ solve(at_rest, G), pressing = -E, at_rest = Cz A^-1 E): Fw = -Fe X, at_rest X = G. 0, or
 * -1: a solve is singular. */
static int mix_geometry(const LinearModel *v, const ModelBlocks *m, const double *G, GeometryBlocks *g)
{
    double pushed[N * N_WHEELS], at_rest[N_WHEELS * N_WHEELS], X[N_WHEELS * N_GEO];
    memcpy(pushed, v->E, sizeof pushed);
    if (solve(N, v->A, pushed, N_WHEELS) != 0) return -1;
    for (int i = 0; i < N_WHEELS; i++) /* the tyre forces: the H rows of Cz */
        for (int k = 0; k < N_WHEELS; k++) {
            double value = 0.0;
            for (int j = 0; j < N; j++) value += v->H[i * N + j] * pushed[j * N_WHEELS + k];
            at_rest[i * N_WHEELS + k] = value;
        }
    memcpy(X, G, sizeof X);
    if (solve(N_WHEELS, at_rest, X, N_GEO) != 0) return -1;
    memset(g, 0, sizeof *g);
    for (int i = 0; i < N_VEL; i++)
        for (int k = 0; k < N_GEO; k++) {
            double value = 0.0;
            for (int j = 0; j < N_WHEELS; j++) value -= m->Fe[i * N_WHEELS + j] * X[j * N_GEO + k];
            g->Fw[i * N_GEO + k] = value;
        }
    return 0;
}

/* The model for model_p (two_axle_vehicle.h's hook), as the Python model and ExactStepper build
 * it: the parameter checks, the static loads, the blocks, the first-order matrices and the
 * geometry's, the eigenvalue test, the rest state, which must stand. */
static int build_model(TwoAxle *t, char *error, size_t size)
{
    const double *p = t->model_p;
    size_t used = error_kind(error, PARAMETER_ERROR);
    if (parameter_problems(t, error + used, size - used)) return -1;
    double loads[N_WHEELS], per_geometry[N_WHEELS * N_GEO];
    if (static_loads(p, loads, per_geometry, error, size) != 0) return -1;
    ModelBlocks m;
    GeometryBlocks geometry;
    model_blocks(p, loads, &m);
    if (linear_assemble(&t->model, &m) != 0 || mix_geometry(&t->model, &m, per_geometry, &geometry) != 0
        || linear_assemble_geometry(&t->model, &m, &geometry) != 0) {
        snprintf(error, size, "%s", SINGULAR);
        return -1;
    }
    if (not_finite(N, t->model.A, error, size)) return -1;
    used = error_kind(error, PARAMETER_ERROR);
    if (growing_mode_problem(&t->model, error + used, size - used)) return -1;
    if (linear_rest(&t->model, &m) != 0) {
        snprintf(error, size, "%s", SINGULAR);
        return -1;
    }
    used = error_kind(error, PARAMETER_ERROR);
    if (check_stands(t, t->model.out_rest, "the set-up", error + used, size - used)) return -1;
    t->delay_s = (p[WHEELBASE_A] + p[WHEELBASE_B]) / p[SPEED];
    return 0;
}
