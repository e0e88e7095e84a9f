/*
 * Truck9DoFNative: the Truck9DoF FMU without Python, for any FMI 2.0 host.
 *
 * The physics is not written here: truck9dof_model.h is generated from
 * fmu_src/truck9dof_lib/equations.py (fmu_src/native/generate.py) and gives the mass matrix,
 * the force, output and relaxation Jacobians, the parameter table and the value references.
 * This file is the same FMI face and the same stepping as the Python FMU
 * (fmu_src/vehicle_fmi/slave.py and stepper.py): parameter checks with the same messages,
 * static loads in initialisation mode, exact stepping by the matrix exponential with the
 * wheelbase delay cut into its constant pieces, RK4 sub-steps with unilateral tyres near
 * lift-off, and the same statuses for bad input (docs/fmi.md).
 */

#include "fmi2_common.h"
#include "linalg.h"
#include "truck9dof_model.h"

#define N N_STATES
#define N_Y (4 + N_DIAGNOSTICS)  /* tyre forces and diagnostics */
#define OPERAND (N + 7)          /* [d, u_front(2), u_rear_a(2), u_rear_b(2), 1] */
#define LENGTH (OPERAND + N_Y)   /* the operand's successor, then the outputs */
#define N_GAMMAS 8

typedef struct {
    double end, left, right; /* offset from the step's start where the piece ends [s] */
} Piece;

typedef struct {
    double *start, *left, *right;
    size_t count, capacity, cursor;
    double delay_s;
    Piece *pieces; /* the pieces of the last step */
    size_t pieces_capacity;
} DelayLine;

typedef struct {
    double duration;
    double phi[N * N], gamma[N * 4];
} Gammas;

typedef struct {
    FmuBase base; /* first: the shared functions take any instance as an FmuBase */
    double p[N_PARAMETERS];
    double road_left, road_right;
    int prepared; /* the model below matches p and the initial road */
    /* the model, deviation coordinates about the rest state on a level road */
    double A[N * N], B[N * 4], c[N], E[N * 4];
    double H[N_Y * N], D[N_Y * 4], out_rest[N_Y], x_rest[N];
    double margin_n, delay_s;
    /* state */
    double buffers[2][LENGTH];
    int current;
    double outputs[N_OUTPUTS];
    double min_force, liftoff_s;
    DelayLine delay;
    /* the fast matrix of the last (step, split), and recent exponentials */
    double G[LENGTH * OPERAND];
    double last_step, last_split;
    Gammas gammas[N_GAMMAS];
    int n_gammas, next_gamma;
} Truck;

/* ----- the delay line (vehicle_fmi/road_delay.py) --------------------------------------------- */

static int delay_reserve(DelayLine *d, size_t count)
{
    if (count <= d->capacity) return 0;
    size_t capacity = d->capacity ? 2 * d->capacity : 1024;
    while (capacity < count) capacity *= 2;
    double *s = realloc(d->start, capacity * sizeof(double));
    if (s) d->start = s;
    double *l = realloc(d->left, capacity * sizeof(double));
    if (l) d->left = l;
    double *r = realloc(d->right, capacity * sizeof(double));
    if (r) d->right = r;
    if (!s || !l || !r) return -1;
    d->capacity = capacity;
    return 0;
}

static int delay_start(DelayLine *d, double delay_s, double left, double right)
{
    d->delay_s = delay_s;
    d->count = 0;
    d->cursor = 0;
    if (delay_reserve(d, 1) != 0) return -1;
    d->start[0] = -INFINITY;
    d->left[0] = left;
    d->right[0] = right;
    d->count = 1;
    return 0;
}

static int add_piece(DelayLine *d, size_t n, Piece piece)
{
    if (n >= d->pieces_capacity) {
        size_t capacity = d->pieces_capacity ? 2 * d->pieces_capacity : 16;
        Piece *grown = realloc(d->pieces, capacity * sizeof(Piece));
        if (grown == NULL) return -1;
        d->pieces = grown;
        d->pieces_capacity = capacity;
    }
    d->pieces[n] = piece;
    return 0;
}

/* Record (left, right) from time_s on; cut the delayed window of the step into d->pieces and
 * return their number (-1: out of memory). */
static int delay_advance(DelayLine *d, double time_s, double step_s, double left, double right)
{
    if (time_s <= d->start[d->count - 1]) {
        while (d->count > 1 && d->start[d->count - 1] >= time_s) d->count--;
        if (d->cursor > d->count - 1) d->cursor = d->count - 1;
    }
    if (delay_reserve(d, d->count + 1) != 0) return -1;
    d->start[d->count] = time_s;
    d->left[d->count] = left;
    d->right[d->count] = right;
    d->count++;
    double start = time_s - d->delay_s, end = start + step_s;
    size_t last = d->count - 1, cursor = d->cursor;
    while (cursor < last && d->start[cursor + 1] <= start) cursor++;
    d->cursor = cursor;
    double tolerance = SWITCH_SNAP * step_s; /* vehicle_fmi/road_delay.py */
    int n = 0;
    size_t k = cursor;
    while (k < last && d->start[k + 1] < end - tolerance) {
        double boundary = d->start[k + 1] - start;
        if (boundary > tolerance) {
            if (add_piece(d, n, (Piece){boundary, d->left[k], d->right[k]}) != 0) return -1;
            n++;
        }
        k++;
    }
    if (add_piece(d, n, (Piece){step_s, d->left[k], d->right[k]}) != 0) return -1;
    n++;
    if (cursor > 4096) { /* forget what the delayed window has passed */
        size_t keep = d->count - cursor;
        memmove(d->start, d->start + cursor, keep * sizeof(double));
        memmove(d->left, d->left + cursor, keep * sizeof(double));
        memmove(d->right, d->right + cursor, keep * sizeof(double));
        d->count = keep;
        d->cursor = 0;
    }
    return n;
}

/* ----- the model (generated blocks -> first-order matrices) ---------------------------------- */

static int parameter_problems(const Truck *t, char *out, size_t size)
{
    out[0] = '\0';
    char value[64];
    for (int k = 0; k < N_PARAMETERS; k++) {
        const ParameterInfo *spec = &PARAMETER_TABLE[k];
        const ParameterRange *range = &PARAMETER_RANGE[k];
        double v = t->p[k];
        char problem[256] = "";
        if (!isfinite(v))
            snprintf(problem, sizeof problem, "parameter '%s' must be finite, got %s", spec->name,
                repr(value, sizeof value, v));
        else if (spec->must_be_positive && v <= 0.0)
            snprintf(problem, sizeof problem, "parameter '%s' must be > 0 %s, got %s", spec->name,
                spec->unit, repr(value, sizeof value, v));
        else if (spec->non_negative && v < 0.0)
            snprintf(problem, sizeof problem, "parameter '%s' must be >= 0 %s, got %s", spec->name,
                spec->unit, repr(value, sizeof value, v));
        else if (range->kind && !(range->low <= v && v <= range->high))
            snprintf(problem, sizeof problem,
                "parameter '%s' = %s %s is outside %g to %g %s, the range the model admits for %s",
                spec->name, repr(value, sizeof value, v), spec->unit, range->low, range->high, spec->unit,
                range->kind);
        if (problem[0]) {
            if (out[0]) strncat(out, "; ", size - strlen(out) - 1);
            strncat(out, problem, size - strlen(out) - 1);
        }
    }
    if (!out[0] && fabs(t->p[CROSSFALL]) > MAX_ABS_CROSSFALL)
        snprintf(out, size,
            "parameter 'crossfall' = %s is beyond +-%s (15 %%), outside the small-angle model's range",
            repr(value, sizeof value, t->p[CROSSFALL]), repr(value + 32, 32, MAX_ABS_CROSSFALL));
    return out[0] != '\0';
}

static const char *const WHEELS[4] = {"front left", "front right", "rear left", "rear right"};

static int check_stands(const Truck *t, const double *tyre_forces, const char *what, char *out, size_t size)
{
    int lowest = 0;
    for (int i = 1; i < 4; i++)
        if (tyre_forces[i] < tyre_forces[lowest]) lowest = i;
    if (tyre_forces[lowest] > 0.0) return 0;
    char e[64], cf[64];
    double weight = (t->p[M_S] + t->p[M_UF] + t->p[M_UR]) * t->p[GRAVITY];
    snprintf(out, size,
        "%s cannot stand: its static equilibrium puts the %s tyre at %.4g N (<= 0 N) against a"
        " weight of %.4g N; check 'eccentricity' (= %s m), 'crossfall' (= %s), 'h_s', 'track_f'"
        " and 'track_r'",
        what, WHEELS[lowest], tyre_forces[lowest], weight, repr(e, sizeof e, t->p[ECCENTRICITY]),
        repr(cf, sizeof cf, t->p[CROSSFALL]));
    return 1;
}

/* Build the model for the parameters: A, B, c, E, the output map and the rest state. */
static int build_model(Truck *t, char *error, size_t size)
{
    if (parameter_problems(t, error, size)) return -1;
    ModelBlocks blocks;
    ModelBlocks *m = &blocks;
    model_blocks(t->p, m);
    double roll_stiffness = m->roll[0], overturning = m->roll[1];
    memset(t->A, 0, sizeof t->A);
    memset(t->B, 0, sizeof t->B);
    memset(t->c, 0, sizeof t->c);
    memset(t->E, 0, sizeof t->E);
    /* positions: K x; velocities: M^-1 (Fx x + Fu u + Fe e + f0); relaxation: Rx x + r0 */
    for (int i = 0; i < N_POS; i++) memcpy(&t->A[i * N], &m->K[i * N], N * sizeof(double));
    double rhs[N_VEL * (N + 4 + 4 + 1)];
    int width = N + 4 + 4 + 1;
    for (int i = 0; i < N_VEL; i++) {
        memcpy(&rhs[i * width], &m->Fx[i * N], N * sizeof(double));
        memcpy(&rhs[i * width + N], &m->Fu[i * 4], 4 * sizeof(double));
        memcpy(&rhs[i * width + N + 4], &m->Fe[i * 4], 4 * sizeof(double));
        rhs[i * width + N + 8] = m->f0[i];
    }
    if (solve(N_VEL, m->M, rhs, width) != 0) {
        snprintf(error, size, "the mass matrix is singular: check the masses and inertias");
        return -1;
    }
    for (int i = 0; i < N_VEL; i++) {
        int row = N_POS + i;
        memcpy(&t->A[row * N], &rhs[i * width], N * sizeof(double));
        memcpy(&t->B[row * 4], &rhs[i * width + N], 4 * sizeof(double));
        memcpy(&t->E[row * 4], &rhs[i * width + N + 4], 4 * sizeof(double));
        t->c[row] = rhs[i * width + N + 8];
    }
    for (int i = 0; i < N_REL; i++) {
        int row = N_POS + N_VEL + i;
        memcpy(&t->A[row * N], &m->Rx[i * N], N * sizeof(double));
        t->c[row] = m->r0[i];
    }
    if (overturning >= roll_stiffness) {
        snprintf(error, size,
            "roll-unstable set-up: gravity's overturning stiffness m_s*g*(h_s - h_rc) = %.4g N"
            " m/rad exceeds the roll stiffness %.4g N m/rad of springs (k_f, k_r,"
            " spring_track_f/r), anti-roll bars (k_arb_f/r) and tyres (k_t_f/r, track_f/r);"
            " lower h_s or stiffen the suspension",
            overturning, roll_stiffness);
        return -1;
    }
    double largest = max_real_eigenvalue(N, t->A);
    if (!(largest <= 1e-9)) { /* vehicle_fmi/stepper.py, growing_mode_problem */
        snprintf(error, size,
            "unstable set-up: the eigenvalue test finds a growing mode of the equations of motion"
            " (an eigenvalue with real part %.4g 1/s > 0), e.g. the body pitching over on a"
            " wheelbase too short for its CoG height; check the stiffnesses, masses, inertias and"
            " geometry",
            largest);
        return -1;
    }
    /* outputs [Fz, diagnostics] = H x + D u + (fz0, y0) */
    for (int i = 0; i < 4; i++) {
        memcpy(&t->H[i * N], &m->Cz[i * N], N * sizeof(double));
        memcpy(&t->D[i * 4], &m->Dz[i * 4], 4 * sizeof(double));
    }
    for (int i = 0; i < N_DIAGNOSTICS; i++) {
        memcpy(&t->H[(4 + i) * N], &m->Cy[i * N], N * sizeof(double));
        memcpy(&t->D[(4 + i) * 4], &m->Dy[i * 4], 4 * sizeof(double));
    }
    /* rest state on a level road: A x + c = 0 */
    for (int i = 0; i < N; i++) t->x_rest[i] = -t->c[i];
    if (solve(N, t->A, t->x_rest, 1) != 0) {
        snprintf(error, size, "unstable set-up: the model has no rest state");
        return -1;
    }
    for (int i = 0; i < N_Y; i++) {
        double value = i < 4 ? m->fz0[i] : m->y0[i - 4];
        for (int j = 0; j < N; j++) value += t->H[i * N + j] * t->x_rest[j];
        t->out_rest[i] = value;
    }
    if (check_stands(t, t->out_rest, "the set-up", error, size)) return -1;
    double smallest = fmin(fmin(t->out_rest[0], t->out_rest[1]), fmin(t->out_rest[2], t->out_rest[3]));
    t->margin_n = LIFTOFF_MARGIN * smallest;
    t->delay_s = (t->p[WHEELBASE_A] + t->p[WHEELBASE_B]) / t->p[SPEED];
    return 0;
}

/* outputs = H d + D road + rest, tyre forces clipped at 0 N */
static void outputs_of(const Truck *t, const double *d, const double *road, double *out)
{
    for (int i = 0; i < N_Y; i++) {
        double value = t->out_rest[i];
        for (int j = 0; j < N; j++) value += t->H[i * N + j] * d[j];
        for (int j = 0; j < 4; j++) value += t->D[i * 4 + j] * road[j];
        out[i] = value;
    }
    for (int i = 0; i < 4; i++)
        if (out[i] < 0.0) out[i] = 0.0;
}

static void publish(Truck *t, const double *values)
{
    memcpy(t->outputs, values, N_Y * sizeof(double));
    t->outputs[N_Y] = t->liftoff_s;
    t->min_force = fmin(fmin(values[0], values[1]), fmin(values[2], values[3]));
}

/* At rest on the initial road heights under all four wheels. */
static int start(Truck *t, char *error, size_t size)
{
    double road[4] = {t->road_left, t->road_right, t->road_left, t->road_right};
    double rhs[N];
    for (int i = 0; i < N; i++) {
        rhs[i] = -t->c[i];
        for (int j = 0; j < 4; j++) rhs[i] -= t->B[i * 4 + j] * road[j];
    }
    solve(N, t->A, rhs, 1);
    memset(t->buffers, 0, sizeof t->buffers);
    t->current = 0;
    double *z = t->buffers[0];
    for (int i = 0; i < N; i++) z[i] = rhs[i] - t->x_rest[i];
    z[OPERAND - 1] = 1.0;
    if (delay_start(&t->delay, t->delay_s, t->road_left, t->road_right) != 0) {
        snprintf(error, size, "out of memory");
        return -1;
    }
    t->last_step = t->last_split = NAN;
    t->n_gammas = t->next_gamma = 0;
    t->liftoff_s = 0.0;
    double unclipped[N_Y];
    for (int i = 0; i < 4; i++) {
        double value = t->out_rest[i];
        for (int j = 0; j < N; j++) value += t->H[i * N + j] * z[j];
        for (int j = 0; j < 4; j++) value += t->D[i * 4 + j] * road[j];
        unclipped[i] = value;
    }
    char what[160], l[64], r[64];
    snprintf(what, sizeof what, "the initial road (%s, %s) m", repr(l, sizeof l, t->road_left),
        repr(r, sizeof r, t->road_right));
    if (check_stands(t, unclipped, what, error, size)) return -1;
    double values[N_Y];
    outputs_of(t, z, road, values);
    publish(t, values);
    return 0;
}

/* Build the model and put the truck at rest, unless that is done for the current set-up. An error
 * is "<Python exception type>: <message>", as the pythonfmu truck reports it. */
static int model_prepare(fmi2Component c, char *error, size_t size)
{
    Truck *t = c;
    if (t->base.phase == STEPPING || t->prepared) return 0;
    const char *names[2] = {"road_left", "road_right"};
    double heights[2] = {t->road_left, t->road_right};
    for (int i = 0; i < 2; i++)
        if (!(fabs(heights[i]) <= MAX_ROAD_HEIGHT_M)) {
            char h[64];
            snprintf(error, size,
                "ValueError: initial %s = %s m is not a road height (finite, within +-%g m)",
                names[i], repr(h, sizeof h, heights[i]), MAX_ROAD_HEIGHT_M);
            return -1;
        }
    const char *kind = "ParameterError: ";
    strcpy(error, kind);
    size_t used = strlen(kind);
    if (build_model(t, error + used, size - used) != 0 || start(t, error + used, size - used) != 0)
        return -1;
    t->prepared = 1;
    return 0;
}

/* ----- exact discretisation (vehicle_fmi/stepper.py) ----------------------------------------- */

static double round10(double x) { return nearbyint(x * 1e10) / 1e10; }

static const Gammas *gammas(Truck *t, double duration)
{
    for (int k = 0; k < t->n_gammas; k++)
        if (t->gammas[k].duration == duration) return &t->gammas[k];
    enum { M = N + 4 };
    double augmented[M * M], e[M * M];
    memset(augmented, 0, sizeof augmented);
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) augmented[i * M + j] = t->A[i * N + j] * duration;
        for (int j = 0; j < 4; j++) augmented[i * M + N + j] = t->B[i * 4 + j] * duration;
    }
    if (expm(M, augmented, e) != 0) return NULL;
    Gammas *g = &t->gammas[t->next_gamma];
    t->next_gamma = (t->next_gamma + 1) % N_GAMMAS;
    if (t->n_gammas < N_GAMMAS) t->n_gammas++;
    g->duration = duration;
    for (int i = 0; i < N; i++) {
        memcpy(&g->phi[i * N], &e[i * M], N * sizeof(double));
        memcpy(&g->gamma[i * 4], &e[i * M + N], 4 * sizeof(double));
    }
    return g;
}

/* G: [d_new, 0 (6), 1, outputs] = G [d, u_f, u_rear_a, u_rear_b, 1]. */
static int fast_matrix(Truck *t, double step_s, double split_s)
{
    double key_step = round10(step_s), key_split = round10(split_s);
    const Gammas *whole = gammas(t, key_step);
    if (whole == NULL) return -1;
    double phi[N * N], front[N * 2], rear[N * 2];
    memcpy(phi, whole->phi, sizeof phi);
    for (int i = 0; i < N; i++) {
        front[i * 2] = whole->gamma[i * 4];
        front[i * 2 + 1] = whole->gamma[i * 4 + 1];
        rear[i * 2] = whole->gamma[i * 4 + 2];
        rear[i * 2 + 1] = whole->gamma[i * 4 + 3];
    }
    const Gammas *tail = gammas(t, key_step - key_split);
    if (tail == NULL) return -1;
    double state[N * OPERAND];
    memset(state, 0, sizeof state);
    for (int i = 0; i < N; i++) {
        for (int j = 0; j < N; j++) state[i * OPERAND + j] = phi[i * N + j];
        for (int j = 0; j < 2; j++) {
            double rear_tail = tail->gamma[i * 4 + 2 + j];
            state[i * OPERAND + N + j] = front[i * 2 + j];
            state[i * OPERAND + N + 2 + j] = rear[i * 2 + j] - rear_tail;
            state[i * OPERAND + N + 4 + j] = rear_tail;
        }
    }
    memset(t->G, 0, sizeof t->G);
    memcpy(t->G, state, sizeof state);
    t->G[(OPERAND - 1) * OPERAND + OPERAND - 1] = 1.0; /* carry the 1 */
    for (int i = 0; i < N_Y; i++) {
        double *row = &t->G[(OPERAND + i) * OPERAND];
        for (int j = 0; j < OPERAND; j++) {
            double value = 0.0;
            for (int k = 0; k < N; k++) value += t->H[i * N + k] * state[k * OPERAND + j];
            row[j] = value;
        }
        row[N] += t->D[i * 4];
        row[N + 1] += t->D[i * 4 + 1];
        row[N + 4] += t->D[i * 4 + 2];
        row[N + 5] += t->D[i * 4 + 3];
        row[OPERAND - 1] += t->out_rest[i];
    }
    t->last_step = step_s;
    t->last_split = split_s;
    return 0;
}

static void rate(const Truck *t, const double *d, const double *road, double *out)
{
    double pull[4];
    for (int i = 0; i < 4; i++) {
        double fz = t->out_rest[i];
        for (int j = 0; j < N; j++) fz += t->H[i * N + j] * d[j];
        for (int j = 0; j < 4; j++) fz += t->D[i * 4 + j] * road[j];
        pull[i] = fz < 0.0 ? fz : 0.0; /* what a real tyre cannot give */
    }
    for (int i = 0; i < N; i++) {
        double value = 0.0;
        for (int j = 0; j < N; j++) value += t->A[i * N + j] * d[j];
        for (int j = 0; j < 4; j++) value += t->B[i * 4 + j] * road[j] - t->E[i * 4 + j] * pull[j];
        out[i] = value;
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

/* RK4 over each constant-input piece, with unilateral tyre contact. 0, or -1 with why filled
 * when the result is not finite or a tyre force is beyond any tyre's (vehicle_fmi/stepper.py). */
static int step_with_liftoff(Truck *t, double end_s, double left, double right, const Piece *pieces,
    int n_pieces, char *why, size_t size)
{
    double d[N], k1[N], k2[N], k3[N], k4[N], tmp[N], road[4] = {0};
    memcpy(d, t->buffers[t->current], sizeof d);
    double begin = 0.0, airborne = 0.0;
    for (int p = 0; p < n_pieces; p++) {
        road[0] = left;
        road[1] = right;
        road[2] = pieces[p].left;
        road[3] = pieces[p].right;
        double duration = pieces[p].end - begin;
        int n = (int)ceil(duration / LIFTOFF_SUBSTEP_S - 1e-9);
        if (n < 1) n = 1;
        double h = duration / n;
        for (int s = 0; s < n; s++) {
            double lowest = INFINITY;
            for (int i = 0; i < 4; i++) {
                double fz = t->out_rest[i];
                for (int j = 0; j < N; j++) fz += t->H[i * N + j] * d[j];
                for (int j = 0; j < 4; j++) fz += t->D[i * 4 + j] * road[j];
                lowest = fmin(lowest, fz);
            }
            if (lowest < 0.0) airborne += h;
            rate(t, d, road, k1);
            for (int i = 0; i < N; i++) tmp[i] = d[i] + 0.5 * h * k1[i];
            rate(t, tmp, road, k2);
            for (int i = 0; i < N; i++) tmp[i] = d[i] + 0.5 * h * k2[i];
            rate(t, tmp, road, k3);
            for (int i = 0; i < N; i++) tmp[i] = d[i] + h * k3[i];
            rate(t, tmp, road, k4);
            for (int i = 0; i < N; i++) d[i] = d[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        begin = pieces[p].end;
    }
    double values[N_Y];
    outputs_of(t, d, road, values);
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
    memcpy(t->buffers[t->current], d, sizeof d);
    t->liftoff_s += airborne;
    publish(t, values);
    return 0;
}

/* Advance from time_s by step_s with the front heights held. 0; -1, the step discarded, with
 * why filled; -2 out of memory. */
static int step(Truck *t, double time_s, double step_s, double left, double right, char *why, size_t size)
{
    if (step_s > MAX_STEP_S) {
        char h[64];
        snprintf(why, size, "a communication step of %s s is longer than the %g s this FMU takes at"
            " once; take shorter steps", repr(h, sizeof h, step_s), MAX_STEP_S);
        return -1;
    }
    int n = delay_advance(&t->delay, time_s, step_s, left, right);
    if (n < 0) return -2;
    const Piece *pieces = t->delay.pieces;
    if (n <= 2 && t->min_force > t->margin_n) {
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
        const double *values = next + OPERAND;
        double lowest = fmin(fmin(values[0], values[1]), fmin(values[2], values[3]));
        double sum = 0.0, highest = 0.0;
        for (int i = 0; i < N_Y; i++) sum += values[i];
        for (int k = 0; k < N_TYRE_FORCES; k++) highest = fmax(highest, fabs(values[TYRE_FORCE_SLOTS[k]]));
        if (lowest > t->margin_n && highest <= MAX_TYRE_FORCE_N && isfinite(sum)) {
            t->current = 1 - t->current;
            memcpy(t->outputs, values, N_Y * sizeof(double));
            t->outputs[N_Y] = t->liftoff_s;
            t->min_force = lowest;
            return 0;
        }
    }
    return step_with_liftoff(t, time_s + step_s, left, right, pieces, n, why, size);
}

/* ----- FMI 2.0 ------------------------------------------------------------------------------ */

static void model_defaults(fmi2Component c)
{
    Truck *t = c;
    for (int k = 0; k < N_PARAMETERS; k++) t->p[k] = PARAMETER_TABLE[k].start;
    t->road_left = t->road_right = 0.0;
    t->base.phase = INSTANTIATED;
    t->prepared = 0;
    memset(t->outputs, 0, sizeof t->outputs);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions, fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation, (void)visible;
    Truck *t = calloc(1, sizeof *t);
    if (t == NULL) return NULL;
    fmu_base_init(&t->base, instanceName, functions, loggingOn);
    if (!fmu_instantiate_refused(&t->base, fmuType, fmuGUID) && live_add(t) == 0) {
        model_defaults(t);
        return t;
    }
    free(t->base.name);
    free(t);
    return NULL;
}

void fmi2FreeInstance(fmi2Component c)
{
    Truck *t = c;
    if (t == NULL || !live_remove(t)) return;
    free(t->delay.start);
    free(t->delay.left);
    free(t->delay.right);
    free(t->delay.pieces);
    free(t->base.name);
    free(t);
}

#define TRUCK(c) Truck *t = (Truck *)(c); if (t == NULL) return fmi2Error

static int is_parameter(fmi2ValueReference vr) { return vr >= VR_FIRST_PARAMETER && vr < VR_FIRST_PARAMETER + N_PARAMETERS; }
static int is_output(fmi2ValueReference vr) { return vr >= VR_FIRST_OUTPUT && vr < VR_FIRST_OUTPUT + N_OUTPUTS; }
static int is_input(fmi2ValueReference vr) { return vr == VR_ROAD_LEFT || vr == VR_ROAD_RIGHT; }

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    TRUCK(c);
    for (size_t i = 0; i < nvr; i++) {
        if (is_output(vr[i])) {
            fmu_log(&t->base, fmi2Error, "fmi2SetReal: ValueError: '%s' is an output and cannot be set",
                OUTPUT_NAMES[vr[i] - VR_FIRST_OUTPUT]);
            return fmi2Error;
        }
        if (!is_input(vr[i]) && !is_parameter(vr[i])) {
            fmu_log(&t->base, fmi2Error, "fmi2SetReal: KeyError: 'no variable with value reference %u'", vr[i]);
            return fmi2Error;
        }
        if (t->base.phase == STEPPING && is_parameter(vr[i])) {
            fmu_log(&t->base, fmi2Error,
                "fmi2SetReal: FixedParameterError: parameter '%s' is fixed and cannot be changed"
                " after initialisation; the instance goes on with its old value",
                PARAMETER_TABLE[vr[i] - VR_FIRST_PARAMETER].name);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_ROAD_LEFT) t->road_left = value[i];
        else if (vr[i] == VR_ROAD_RIGHT) t->road_right = value[i];
        else t->p[vr[i] - VR_FIRST_PARAMETER] = value[i];
    }
    if (t->base.phase != STEPPING) t->prepared = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    TRUCK(c);
    for (size_t i = 0; i < nvr; i++) {
        if (is_output(vr[i])) {
            char error[2048];
            if (model_prepare(t, error, sizeof error) != 0) {
                fmu_log(&t->base, fmi2Error, "fmi2GetReal: %s", error);
                return fmi2Error;
            }
            value[i] = t->outputs[vr[i] - VR_FIRST_OUTPUT];
        } else if (is_parameter(vr[i])) {
            value[i] = t->p[vr[i] - VR_FIRST_PARAMETER];
        } else if (vr[i] == VR_ROAD_LEFT) {
            value[i] = t->road_left;
        } else if (vr[i] == VR_ROAD_RIGHT) {
            value[i] = t->road_right;
        } else {
            fmu_log(&t->base, fmi2Error, "fmi2GetReal: KeyError: 'no variable with value reference %u'", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
    fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    TRUCK(c);
    double time = currentCommunicationPoint, h = communicationStepSize;
    char a[64], b[64], s[64];
    if (t->base.phase != STEPPING) {
        fmu_log(&t->base, fmi2Error, "fmi2DoStep: CallOrderError: fmi2DoStep before fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (!(isfinite(h) && h > 0.0)) { /* FMI 2.0 requires > 0: an invalid argument, not a step */
        fmu_log(&t->base, fmi2Error, "fmi2DoStep: ValueError: communication step must be a finite number > 0 s, got %s",
            repr(s, sizeof s, h));
        return fmi2Error;
    }
    if (!(fabs(t->road_left) <= MAX_ROAD_HEIGHT_M && fabs(t->road_right) <= MAX_ROAD_HEIGHT_M)) {
        fmu_log(&t->base, fmi2Error,
            "road input at t = %s s is not a road height (road_left = %s, road_right = %s; finite"
            " and within +-%g m); step discarded, outputs hold their last values",
            repr(s, sizeof s, time), repr(a, sizeof a, t->road_left), repr(b, sizeof b, t->road_right),
            MAX_ROAD_HEIGHT_M);
        return fmi2Discard;
    }
    char why[512];
    int status = step(t, time, h, t->road_left, t->road_right, why, sizeof why);
    if (status == -2) {
        fmu_log(&t->base, fmi2Error, "fmi2DoStep: out of memory");
        return fmi2Error;
    }
    if (status != 0) {
        fmu_log(&t->base, fmi2Error, "%s; step discarded, outputs hold their last values", why);
        return fmi2Discard;
    }
    t->base.last_successful_time = time + h;
    return fmi2OK;
}

