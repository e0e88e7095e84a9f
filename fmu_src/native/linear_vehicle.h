/*
 * A linear vehicle as both native vehicles step it (vehicle_fmi/stepper.py, multi_stepper.py):
 * the first-order model assembled from the generated blocks, its rest state, its outputs, the
 * exact step's matrix from the matrix exponential, and RK4 sub-steps with unilateral tyres near
 * lift-off. two_axle_vehicle.h (truck9dof_native.c, mechanical_native.c) is the two-axle case,
 * multiaxle_native.c the N-axle one.
 *
 * The including file first includes fmi2_common.h, linalg.h, its generated header and
 * delay_line.h; the header gives N_STATES, N_POS, N_VEL, N_REL, N_DIAGNOSTICS, ModelBlocks (K,
 * M, Fx, Fu, Fe, f0, Rx, r0, Cz, Dz, fz0, Cy, Dy, y0: generate.py), N_STATIONS and N_GEO (the
 * road geometry stations: the first axle's, then the delayed ones; two inputs each),
 * GeometryBlocks (Fw, Dzw, Dyw: what the geometry w adds to the generalised forces, the tyre
 * forces and the diagnostics per unit), OUTPUT_NAMES, TYRE_FORCE_SLOTS and the stepping
 * constants. The including file defines N_WHEELS (the road inputs, one per wheel station, and
 * the tyre forces) and N_GAMMAS (how many exponentials an instance keeps).
 *
 * Deviation coordinates d about the rest state on a level road throughout: d' = A d + B u
 * (+ B_geo w on a road with geometry). Functions taking a geometry w take NULL while the road
 * has had none: their arithmetic is then that of the model without geometry inputs, bit for
 * bit (vehicle_fmi/road_geometry.py).
 */
#ifndef NATIVE_LINEAR_VEHICLE_H
#define NATIVE_LINEAR_VEHICLE_H

#define N N_STATES
#define N_Y (N_WHEELS + N_DIAGNOSTICS) /* tyre forces and diagnostics */

typedef struct {
    double A[N * N], B[N * N_WHEELS], c[N], E[N * N_WHEELS];
    double H[N_Y * N], D[N_Y * N_WHEELS], out_rest[N_Y], x_rest[N];
    double margin_n; /* below this wheel force a step is redone with lift-off */
    double B_geo[N * N_GEO], D_geo[N_Y * N_GEO]; /* what the road geometry w adds */
} LinearModel;

typedef struct {
    double duration;
    double phi[N * N], gamma[N * N_WHEELS];
} Gammas;

/* The exponentials of recent durations, oldest replaced first. */
typedef struct {
    Gammas items[N_GAMMAS];
    int count, next;
} GammaCache;

/* ----- the model (generated blocks -> first-order matrices) ---------------------------------- */

/* positions: K x; velocities: M^-1 (Fx x + Fu u + Fe e + f0); relaxation: Rx x + r0; outputs
 * [Fz, diagnostics] = H x + D u + (fz0, y0). 0, or -1: the mass matrix is singular (or no
 * memory for the solve). */
static int linear_assemble(LinearModel *v, const ModelBlocks *m)
{
    memset(v->A, 0, sizeof v->A);
    memset(v->B, 0, sizeof v->B);
    memset(v->c, 0, sizeof v->c);
    memset(v->E, 0, sizeof v->E);
    for (int i = 0; i < N_POS; i++) memcpy(&v->A[i * N], &m->K[i * N], N * sizeof(double));
    int width = N + N_WHEELS + N_WHEELS + 1;
    double *rhs = malloc(sizeof(double) * N_VEL * width);
    if (rhs == NULL) return -1;
    for (int i = 0; i < N_VEL; i++) {
        memcpy(&rhs[i * width], &m->Fx[i * N], N * sizeof(double));
        memcpy(&rhs[i * width + N], &m->Fu[i * N_WHEELS], N_WHEELS * sizeof(double));
        memcpy(&rhs[i * width + N + N_WHEELS], &m->Fe[i * N_WHEELS], N_WHEELS * sizeof(double));
        rhs[i * width + N + 2 * N_WHEELS] = m->f0[i];
    }
    if (solve(N_VEL, m->M, rhs, width) != 0) {
        free(rhs);
        return -1;
    }
    for (int i = 0; i < N_VEL; i++) {
        int row = N_POS + i;
        memcpy(&v->A[row * N], &rhs[i * width], N * sizeof(double));
        memcpy(&v->B[row * N_WHEELS], &rhs[i * width + N], N_WHEELS * sizeof(double));
        memcpy(&v->E[row * N_WHEELS], &rhs[i * width + N + N_WHEELS], N_WHEELS * sizeof(double));
        v->c[row] = rhs[i * width + N + 2 * N_WHEELS];
    }
    free(rhs);
    for (int i = 0; i < N_REL; i++) {
        int row = N_POS + N_VEL + i;
        memcpy(&v->A[row * N], &m->Rx[i * N], N * sizeof(double));
        v->c[row] = m->r0[i];
    }
    for (int i = 0; i < N_WHEELS; i++) {
        memcpy(&v->H[i * N], &m->Cz[i * N], N * sizeof(double));
        memcpy(&v->D[i * N_WHEELS], &m->Dz[i * N_WHEELS], N_WHEELS * sizeof(double));
    }
    for (int i = 0; i < N_DIAGNOSTICS; i++) {
        memcpy(&v->H[(N_WHEELS + i) * N], &m->Cy[i * N], N * sizeof(double));
        memcpy(&v->D[(N_WHEELS + i) * N_WHEELS], &m->Dy[i * N_WHEELS], N_WHEELS * sizeof(double));
    }
    return 0;
}

/* B_geo = [0; M^-1 Fw; 0] and D_geo = [Dzw; Dyw] (the Python models' B_geo, Dz_geo, Dy_geo),
 * solved apart from linear_assemble's system so that A, B, c and E stay what they were. 0, or
 * -1: the mass matrix is singular (or no memory for the solve). */
static int linear_assemble_geometry(LinearModel *v, const ModelBlocks *m, const GeometryBlocks *g)
{
    memset(v->B_geo, 0, sizeof v->B_geo);
    double rhs[N_VEL * N_GEO];
    memcpy(rhs, g->Fw, sizeof rhs);
    if (solve(N_VEL, m->M, rhs, N_GEO) != 0) return -1;
    memcpy(&v->B_geo[N_POS * N_GEO], rhs, sizeof rhs);
    memcpy(v->D_geo, g->Dzw, sizeof g->Dzw);
    memcpy(&v->D_geo[N_WHEELS * N_GEO], g->Dyw, sizeof g->Dyw);
    return 0;
}

/* The eigenvalue test (vehicle_fmi/stepper.py, growing_mode_problem) of any n x n matrix A: 1
 * with the message if dx/dt = A x has a mode that grows. */
static int growing_mode_test(int n, const double *A, char *error, size_t size)
{
    double largest = max_real_eigenvalue(n, A);
    if (largest <= 1e-9) return 0;
    snprintf(error, size,
        "unstable set-up: the eigenvalue test finds a growing mode of the equations of motion"
        " (an eigenvalue with real part %.4g 1/s > 0), e.g. the body pitching over on a"
        " wheelbase too short for its CoG height; check the stiffnesses, masses, inertias and"
        " geometry",
        largest);
    return 1;
}

/* The eigenvalue test of the model: 1 with the message if it has a mode that grows. */
static int growing_mode_problem(const LinearModel *v, char *error, size_t size)
{
    return growing_mode_test(N, v->A, error, size);
}

/* The rest state on a level road (A x + c = 0), its outputs and the lift-off margin. 0, or -1:
 * A is singular. */
static int linear_rest(LinearModel *v, const ModelBlocks *m)
{
    for (int i = 0; i < N; i++) v->x_rest[i] = -v->c[i];
    if (solve(N, v->A, v->x_rest, 1) != 0) return -1;
    for (int i = 0; i < N_Y; i++) {
        double value = i < N_WHEELS ? m->fz0[i] : m->y0[i - N_WHEELS];
        for (int j = 0; j < N; j++) value += v->H[i * N + j] * v->x_rest[j];
        v->out_rest[i] = value;
    }
    double smallest = v->out_rest[0];
    for (int i = 1; i < N_WHEELS; i++) smallest = fmin(smallest, v->out_rest[i]);
    v->margin_n = LIFTOFF_MARGIN * smallest;
    return 0;
}

/* d: the deviation of the rest state on constant road heights under every wheel (and a steady
 * geometry w at every station, or NULL). */
static void linear_static_deviation(const LinearModel *v, const double *road, const double *w, double *d)
{
    for (int i = 0; i < N; i++) {
        d[i] = -v->c[i];
        for (int j = 0; j < N_WHEELS; j++) d[i] -= v->B[i * N_WHEELS + j] * road[j];
        if (w != NULL)
            for (int j = 0; j < N_GEO; j++) d[i] -= v->B_geo[i * N_GEO + j] * w[j];
    }
    solve(N, v->A, d, 1);
    for (int i = 0; i < N; i++) d[i] -= v->x_rest[i];
}

/* The wheel forces as if a tyre could pull. */
static void linear_wheel_forces(const LinearModel *v, const double *d, const double *road, const double *w,
    double *out)
{
    for (int i = 0; i < N_WHEELS; i++) {
        double value = v->out_rest[i];
        for (int j = 0; j < N; j++) value += v->H[i * N + j] * d[j];
        for (int j = 0; j < N_WHEELS; j++) value += v->D[i * N_WHEELS + j] * road[j];
        if (w != NULL)
            for (int j = 0; j < N_GEO; j++) value += v->D_geo[i * N_GEO + j] * w[j];
        out[i] = value;
    }
}

/* outputs = H d + D road (+ D_geo w) + rest, tyre forces clipped at 0 N */
static void linear_outputs(const LinearModel *v, const double *d, const double *road, const double *w, double *out)
{
    for (int i = 0; i < N_Y; i++) {
        double value = v->out_rest[i];
        for (int j = 0; j < N; j++) value += v->H[i * N + j] * d[j];
        for (int j = 0; j < N_WHEELS; j++) value += v->D[i * N_WHEELS + j] * road[j];
        if (w != NULL)
            for (int j = 0; j < N_GEO; j++) value += v->D_geo[i * N_GEO + j] * w[j];
        out[i] = value;
    }
    for (int i = 0; i < N_WHEELS; i++)
        if (out[i] < 0.0) out[i] = 0.0;
}

static double lowest_wheel_force(const double *values)
{
    double lowest = values[0];
    for (int i = 1; i < N_WHEELS; i++) lowest = fmin(lowest, values[i]);
    return lowest;
}

/* ----- exact discretisation ------------------------------------------------------------------ */

static double round10(double x) { return nearbyint(x * 1e10) / 1e10; }

/* (Phi, Gamma) for a constant input held for duration: exp(A t), int exp(A s) ds B; NULL out of
 * memory. The pointer is good until the next call. */
static const Gammas *linear_gammas(const LinearModel *v, GammaCache *cache, double duration)
{
    for (int k = 0; k < cache->count; k++)
        if (cache->items[k].duration == duration) return &cache->items[k];
    enum { M = N + N_WHEELS };
    double *augmented = calloc(2 * M * M, sizeof(double)), *e = augmented + M * M;
    if (augmented == NULL) return NULL;
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) augmented[i * M + j] = v->A[i * N + j] * duration;
        for (int j = 0; j < N_WHEELS; j++) augmented[i * M + N + j] = v->B[i * N_WHEELS + j] * duration;
    }
    if (expm(M, augmented, e) != 0) {
        free(augmented);
        return NULL;
    }
    Gammas *g = &cache->items[cache->next];
    cache->next = (cache->next + 1) % N_GAMMAS;
    if (cache->count < N_GAMMAS) cache->count++;
    g->duration = duration;
    for (int i = 0; i < N; i++) {
        memcpy(&g->phi[i * N], &e[i * M], N * sizeof(double));
        memcpy(&g->gamma[i * N_WHEELS], &e[i * M + N], N_WHEELS * sizeof(double));
    }
    free(augmented);
    return g;
}

/* The one matrix of the usual step (vehicle_fmi/multi_stepper.py, _fast_matrix; stepper.py's for
 * one delayed axle): [d_new, outputs] = G [d, u_1 (2), per delayed axle: u_a (2), u_b (2), 1],
 * delayed axle a holding u_a on [0, splits[a]) and u_b on [splits[a], step]. Writes the state
 * rows 0..N-1 and the output rows out_row.. of G, whose rows are N + 3 + 4 n_delayed long; 0,
 * or -1 out of memory. */
static int linear_fast_matrix(const LinearModel *v, GammaCache *cache, double step, const double *splits,
    int n_delayed, double *G, int out_row)
{
    int width = N + 3 + 4 * n_delayed;
    const Gammas *whole = linear_gammas(v, cache, step);
    if (whole == NULL) return -1;
    for (int i = 0; i < N; i++) { /* the whole step's, before the tails push it out */
        double *row = &G[i * width];
        memset(row, 0, width * sizeof(double));
        memcpy(row, &whole->phi[i * N], N * sizeof(double));
        for (int a = 0; a <= n_delayed; a++)
            for (int j = 0; j < 2; j++) row[N + (a ? 4 * a - 2 : 0) + j] = whole->gamma[i * N_WHEELS + 2 * a + j];
    }
    for (int a = 1; a <= n_delayed; a++) {
        const Gammas *tail = linear_gammas(v, cache, step - splits[a - 1]);
        if (tail == NULL) return -1;
        for (int i = 0; i < N; i++)
            for (int j = 0; j < 2; j++) {
                double rear_tail = tail->gamma[i * N_WHEELS + 2 * a + j];
                G[i * width + N + 4 * a - 2 + j] = G[i * width + N + 4 * a - 2 + j] - rear_tail;
                G[i * width + N + 4 * a + j] = rear_tail;
            }
    }
    for (int i = 0; i < N_Y; i++) {
        double *row = &G[(out_row + i) * width];
        for (int j = 0; j < width; j++) {
            double value = 0.0;
            for (int k = 0; k < N; k++) value += v->H[i * N + k] * G[k * width + j];
            row[j] = value;
        }
        row[N] += v->D[i * N_WHEELS];
        row[N + 1] += v->D[i * N_WHEELS + 1];
        for (int a = 1; a <= n_delayed; a++) {
            row[N + 4 * a] += v->D[i * N_WHEELS + 2 * a];
            row[N + 4 * a + 1] += v->D[i * N_WHEELS + 2 * a + 1];
        }
        row[width - 1] += v->out_rest[i];
    }
    return 0;
}

/* Whether the usual step's outputs stand (vehicle_fmi/stepper.py): every wheel force above the
 * lift-off margin, the tyre forces within MAX_TYRE_FORCE_N, everything finite. */
static int linear_fast_accepted(const LinearModel *v, const double *values, double *lowest)
{
    *lowest = lowest_wheel_force(values);
    double sum = 0.0, highest = 0.0;
    for (int i = 0; i < N_Y; i++) sum += values[i];
    for (int k = 0; k < N_TYRE_FORCES; k++) highest = fmax(highest, fabs(values[TYRE_FORCE_SLOTS[k]]));
    return *lowest > v->margin_n && highest <= MAX_TYRE_FORCE_N && isfinite(sum);
}

/* ----- lift-off ------------------------------------------------------------------------------ */

static void linear_rate(const LinearModel *v, const double *d, const double *road, const double *w, double *out)
{
    double pull[N_WHEELS];
    linear_wheel_forces(v, d, road, w, pull);
    for (int i = 0; i < N_WHEELS; i++) pull[i] = pull[i] < 0.0 ? pull[i] : 0.0; /* what a real tyre cannot give */
    for (int i = 0; i < N; i++) {
        double value = 0.0;
        for (int j = 0; j < N; j++) value += v->A[i * N + j] * d[j];
        for (int j = 0; j < N_WHEELS; j++) value += v->B[i * N_WHEELS + j] * road[j] - v->E[i * N_WHEELS + j] * pull[j];
        if (w != NULL)
            for (int j = 0; j < N_GEO; j++) value += v->B_geo[i * N_GEO + j] * w[j];
        out[i] = value;
    }
}

/* RK4 sub-steps of at most LIFTOFF_SUBSTEP_S over one piece of constant road heights (and
 * geometry w, or NULL), a tyre that would pull carrying 0 N; airborne grows by the sub-steps
 * that begin with a wheel off. */
static void linear_substeps(const LinearModel *v, double *d, const double *road, const double *w, double duration,
    double *airborne)
{
    double k1[N], k2[N], k3[N], k4[N], tmp[N], fz[N_WHEELS];
    int n = (int)ceil(duration / LIFTOFF_SUBSTEP_S - 1e-9);
    if (n < 1) n = 1;
    double h = duration / n;
    for (int s = 0; s < n; s++) {
        linear_wheel_forces(v, d, road, w, fz);
        double lowest = INFINITY;
        for (int i = 0; i < N_WHEELS; i++) lowest = fmin(lowest, fz[i]);
        if (lowest < 0.0) *airborne += h;
        linear_rate(v, d, road, w, k1);
        for (int i = 0; i < N; i++) tmp[i] = d[i] + 0.5 * h * k1[i];
        linear_rate(v, tmp, road, w, k2);
        for (int i = 0; i < N; i++) tmp[i] = d[i] + 0.5 * h * k2[i];
        linear_rate(v, tmp, road, w, k3);
        for (int i = 0; i < N; i++) tmp[i] = d[i] + h * k3[i];
        linear_rate(v, tmp, road, w, k4);
        for (int i = 0; i < N; i++) d[i] = d[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/* "road heights left L m, right R m)", the end of every discarded step's message. */
static const char *road_heights(char *buffer, size_t size, double left, double right)
{
    char l[64], r[64];
    snprintf(buffer, size, "road heights left %s m, right %s m)", repr(l, sizeof l, left),
        repr(r, sizeof r, right));
    return buffer;
}

/* The initial road in words for a refusal: its heights, and its curve if it has one
 * (vehicle_fmi/stepper.py, initial_road_words). */
static const char *initial_road_words(char *out, size_t size, double left, double right, double curvature,
    double speed_m_s)
{
    char l[64], r[64];
    int n = snprintf(out, size, "the initial road (%s, %s) m", repr(l, sizeof l, left), repr(r, sizeof r, right));
    if (curvature != 0.0 && n >= 0 && (size_t)n < size)
        snprintf(out + n, size - (size_t)n,
            " in a curve of curvature %g 1/m (a lateral acceleration of %.3g m/s2 at %.3g m/s: slower, or"
            " a wider curve)",
            curvature, speed_m_s * speed_m_s * curvature, speed_m_s);
    return out;
}

/* Why the result of a lift-off step to end_s is refused (vehicle_fmi/stepper.py): not finite, or
 * a tyre force beyond any tyre's. 0, or -1 with why filled. */
static int linear_result_problem(const double *d, const double *values, double end_s, double left,
    double right, char *why, size_t size)
{
    int finite = 1;
    for (int i = 0; i < N; i++) finite &= isfinite(d[i]) != 0;
    for (int i = 0; i < N_Y; i++) finite &= isfinite(values[i]) != 0;
    char e[64], heights[192];
    if (!finite) {
        snprintf(why, size, "the state is not finite after the step to t = %s s (%s",
            repr(e, sizeof e, end_s), road_heights(heights, sizeof heights, left, right));
        return -1;
    }
    for (int k = 0; k < N_TYRE_FORCES; k++) {
        int slot = TYRE_FORCE_SLOTS[k];
        if (fabs(values[slot]) > MAX_TYRE_FORCE_N) {
            snprintf(why, size,
                "%s = %.4g N after the step to t = %s s is beyond +-%g N, more than any tyre can"
                " carry: the step diverged (%s",
                OUTPUT_NAMES[slot], values[slot], repr(e, sizeof e, end_s), MAX_TYRE_FORCE_N,
                road_heights(heights, sizeof heights, left, right));
            return -1;
        }
    }
    return 0;
}

/* The step-length limit (vehicle_fmi/stepper.py, MAX_STEP_S): 0, or -1 with why filled. */
static int step_too_long(double step_s, char *why, size_t size)
{
    if (!(step_s > MAX_STEP_S)) return 0;
    char h[64];
    snprintf(why, size, "a communication step of %s s is longer than the %g s this FMU takes at"
        " once; take shorter steps", repr(h, sizeof h, step_s), MAX_STEP_S);
    return -1;
}

/* ----- road geometry (vehicle_fmi/road_geometry.py, GeometryDrive) --------------------------- */

/* The geometry w = (crossfall change, curvature) under the first axle, read by every other
 * station (the delayed axles, the multi-axle vehicles' CoGs) through a delay line of its own
 * (its left, right are the crossfall change and the curvature). The model is linear in w, so an
 * exact step is the heights' step plus, by superposition, the geometry's own contribution: the
 * integral of exp(A s) B_geo over each constant piece. Nothing of it runs until the first nonzero
 * geometry arrives, so a road without geometry costs and changes nothing. */
#define N_GEO_DELAYED (N_STATIONS - 1)
#define GEO_OPERAND (2 + 4 * N_GEO_DELAYED) /* [w_1 (2), per delayed station: w_a (2), w_b (2)] */
#define N_GEO_GAMMAS (N_STATIONS + 4)        /* a fast matrix takes N_STATIONS of them */

typedef struct {
    double duration;
    double gamma[N * N_GEO]; /* int_0^duration exp(A s) ds B_geo */
} GeoGamma;

/* The exponentials and the fast matrix, allocated when the first geometry arrives: an instance
 * on a road without geometry neither holds nor touches them. */
typedef struct {
    GeoGamma gammas[N_GEO_GAMMAS];
    int n_gammas, next_gamma;
    double key[1 + N_GEO_DELAYED]; /* (step, splits) of G, rounded to 0.1 ns; NAN: none */
    double G[(N + N_Y) * GEO_OPERAND], operand[GEO_OPERAND];
} GeoWork;

typedef struct {
    int active; /* any geometry other than zero seen since the start */
    double delays_s[N_GEO_DELAYED];
    DelayLine lines[N_GEO_DELAYED];
    int counts[N_GEO_DELAYED]; /* each delayed station's pieces in the last step */
    double front[2];           /* the first station's geometry in the last step */
    GeoWork *work;
} GeometryDrive;

static void geometry_release(GeometryDrive *g)
{
    for (int s = 0; s < N_GEO_DELAYED; s++) delay_free(&g->lines[s]);
    free(g->work);
}

/* Active from now on, with every delayed station's line holding (crossfall change, curvature)
 * from -infinity, and the exponentials computed anew. 0, or -1 out of memory. */
static int geometry_activate(GeometryDrive *g, double crossfall_change, double curvature)
{
    if (g->work == NULL && (g->work = malloc(sizeof *g->work)) == NULL) return -1;
    g->work->n_gammas = g->work->next_gamma = 0;
    g->work->key[0] = NAN;
    for (int s = 0; s < N_GEO_DELAYED; s++)
        if (delay_start(&g->lines[s], g->delays_s[s], crossfall_change, curvature) != 0) return -1;
    g->active = 1;
    return 0;
}

/* At rest on the initial geometry (GeometryDrive.start): active unless it is zero, then every
 * station sees it and w is filled with it. 1 active, 0 not, -1 out of memory. */
static int geometry_start(GeometryDrive *g, const double *delays_s, double crossfall_change, double curvature,
    double *w)
{
    memcpy(g->delays_s, delays_s, sizeof g->delays_s);
    g->active = 0;
    if (crossfall_change == 0.0 && curvature == 0.0) return 0;
    if (geometry_activate(g, crossfall_change, curvature) != 0) return -1;
    for (int s = 0; s < N_STATIONS; s++) {
        w[2 * s] = crossfall_change;
        w[2 * s + 1] = curvature;
    }
    return 1;
}

/* Record the first station's geometry from time_s on and cut every delayed station's window of
 * the step into its pieces (GeometryDrive.advance). 0 while the geometry has been zero
 * throughout (nothing to add), 1 active, -1 out of memory. */
static int geometry_advance(GeometryDrive *g, double time_s, double step_s, double crossfall_change, double curvature)
{
    if (!g->active) {
        if (crossfall_change == 0.0 && curvature == 0.0) return 0;
        /* everything before was zero, which is what a new line holds from -infinity */
        if (geometry_activate(g, 0.0, 0.0) != 0) return -1;
    }
    g->front[0] = crossfall_change;
    g->front[1] = curvature;
    for (int s = 0; s < N_GEO_DELAYED; s++) {
        g->counts[s] = delay_advance(&g->lines[s], time_s, step_s, crossfall_change, curvature);
        if (g->counts[s] < 0) return -1;
    }
    return 1;
}

/* w: the geometry of every station over the sub-interval of the last step ending at end_s. */
static void geometry_values_at(const GeometryDrive *g, double end_s, double *w)
{
    w[0] = g->front[0];
    w[1] = g->front[1];
    for (int s = 0; s < N_GEO_DELAYED; s++) {
        const Piece *pieces = g->lines[s].pieces;
        int k = 0;
        while (pieces[k].end < end_s) k++; /* the first piece ending at or after end_s */
        w[2 * s + 2] = pieces[k].left;
        w[2 * s + 3] = pieces[k].right;
    }
}

/* Gamma_geo for a geometry held for duration; NULL out of memory. Good until the next call. */
static const GeoGamma *geometry_gamma(const LinearModel *v, GeoWork *g, double duration)
{
    for (int k = 0; k < g->n_gammas; k++)
        if (g->gammas[k].duration == duration) return &g->gammas[k];
    enum { M = N + N_GEO };
    double *augmented = calloc(2 * M * M, sizeof(double)), *e = augmented + M * M;
    if (augmented == NULL) return NULL;
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) augmented[i * M + j] = v->A[i * N + j] * duration;
        for (int j = 0; j < N_GEO; j++) augmented[i * M + N + j] = v->B_geo[i * N_GEO + j] * duration;
    }
    if (expm(M, augmented, e) != 0) {
        free(augmented);
        return NULL;
    }
    GeoGamma *gamma = &g->gammas[g->next_gamma];
    g->next_gamma = (g->next_gamma + 1) % N_GEO_GAMMAS;
    if (g->n_gammas < N_GEO_GAMMAS) g->n_gammas++;
    gamma->duration = duration;
    for (int i = 0; i < N; i++) memcpy(&gamma->gamma[i * N_GEO], &e[i * M + N], N_GEO * sizeof(double));
    free(augmented);
    return gamma;
}

/* G with [state change, output change] = G [w_1, (w_a, w_b) of each delayed station], station s
 * holding w_a on [0, split_s) and w_b on [split_s, step] (GeometryDrive._fast_matrix); the
 * outputs see w_1 and each w_b. key: (step, splits), rounded. 0, or -1 out of memory. */
static int geometry_fast_matrix(const LinearModel *v, GeoWork *g, const double *key)
{
    const GeoGamma *whole = geometry_gamma(v, g, key[0]);
    if (whole == NULL) return -1;
    for (int i = 0; i < N; i++) { /* the whole step's, before the tails push it out */
        double *row = &g->G[i * GEO_OPERAND];
        row[0] = whole->gamma[i * N_GEO];
        row[1] = whole->gamma[i * N_GEO + 1];
        for (int s = 1; s <= N_GEO_DELAYED; s++)
            for (int j = 0; j < 2; j++) row[4 * s - 2 + j] = whole->gamma[i * N_GEO + 2 * s + j];
    }
    for (int s = 1; s <= N_GEO_DELAYED; s++) {
        const GeoGamma *tail = geometry_gamma(v, g, key[0] - key[s]);
        if (tail == NULL) return -1;
        for (int i = 0; i < N; i++)
            for (int j = 0; j < 2; j++) {
                double *row = &g->G[i * GEO_OPERAND], t = tail->gamma[i * N_GEO + 2 * s + j];
                row[4 * s - 2 + j] = row[4 * s - 2 + j] - t;
                row[4 * s + j] = t;
            }
    }
    for (int i = 0; i < N_Y; i++) {
        double *row = &g->G[(N + i) * GEO_OPERAND];
        for (int j = 0; j < GEO_OPERAND; j++) {
            double value = 0.0;
            for (int k = 0; k < N; k++) value += v->H[i * N + k] * g->G[k * GEO_OPERAND + j];
            row[j] = value;
        }
        row[0] += v->D_geo[i * N_GEO];
        row[1] += v->D_geo[i * N_GEO + 1];
        for (int s = 1; s <= N_GEO_DELAYED; s++) {
            row[4 * s] += v->D_geo[i * N_GEO + 2 * s];
            row[4 * s + 1] += v->D_geo[i * N_GEO + 2 * s + 1];
        }
    }
    return 0;
}

/* added = [state change (N), output change (N_Y)] that the geometry adds over an exact step of
 * step_s (GeometryDrive.step_contribution). 0; 1 where a delayed station's geometry switches
 * more than once in the step (the caller then integrates it piecewise); -1 out of memory. */
static int geometry_contribution(const LinearModel *v, GeometryDrive *g, double step_s, double *added)
{
    GeoWork *work = g->work;
    double key[1 + N_GEO_DELAYED], *operand = work->operand;
    for (int s = 0; s < N_GEO_DELAYED; s++)
        if (g->counts[s] > 2) return 1;
    key[0] = round10(step_s);
    operand[0] = g->front[0];
    operand[1] = g->front[1];
    for (int s = 0; s < N_GEO_DELAYED; s++) {
        const Piece *pieces = g->lines[s].pieces;
        int n = g->counts[s];
        double *slot = &operand[2 + 4 * s];
        slot[0] = n == 2 ? pieces[0].left : 0.0;
        slot[1] = n == 2 ? pieces[0].right : 0.0;
        slot[2] = pieces[n - 1].left;
        slot[3] = pieces[n - 1].right;
        key[1 + s] = round10(n == 2 ? pieces[0].end : 0.0); /* 0.1 ns: the same matrix again */
    }
    int same = 1;
    for (int k = 0; k <= N_GEO_DELAYED; k++) same &= key[k] == work->key[k];
    if (!same) {
        work->key[0] = NAN; /* until G is whole */
        if (geometry_fast_matrix(v, work, key) != 0) return -1;
        memcpy(work->key, key, sizeof key);
    }
    for (int i = 0; i < N + N_Y; i++) {
        double value = 0.0;
        const double *row = &work->G[i * GEO_OPERAND];
        for (int j = 0; j < GEO_OPERAND; j++) value += row[j] * operand[j];
        added[i] = value;
    }
    return 0;
}

/* The switch points of a lift-off step (stepper.py, multi_stepper.py): the ends of the pieces
 * given, the delayed stations' too when the geometry is active, and step_s, sorted and
 * distinct, into *ends (grown as needed). Their number, or -1 out of memory. */
static int ascending(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int switch_points(const DelayLine *lines, const int *counts, int n_lines, const GeometryDrive *g,
    double step_s, double **ends, size_t *capacity)
{
    size_t n = 1;
    for (int a = 0; a < n_lines; a++) n += (size_t)counts[a];
    if (g != NULL)
        for (int s = 0; s < N_GEO_DELAYED; s++) n += (size_t)g->counts[s];
    if (n > *capacity) {
        double *grown = realloc(*ends, n * sizeof(double));
        if (grown == NULL) return -1;
        *ends = grown;
        *capacity = n;
    }
    double *e = *ends;
    size_t k = 0;
    for (int a = 0; a < n_lines; a++)
        for (int i = 0; i < counts[a]; i++) e[k++] = lines[a].pieces[i].end;
    if (g != NULL)
        for (int s = 0; s < N_GEO_DELAYED; s++)
            for (int i = 0; i < g->counts[s]; i++) e[k++] = g->lines[s].pieces[i].end;
    e[k++] = step_s;
    qsort(e, k, sizeof(double), ascending);
    size_t unique = 0;
    for (size_t i = 0; i < k; i++)
        if (unique == 0 || e[i] != e[unique - 1]) e[unique++] = e[i];
    return (int)unique;
}

#endif
