/*
 * A small FMI 2.0 and FMI 3.0 co-simulation host for Windows: it loads an FMU's win64 DLL
 * (FMI 3.0: x86_64-windows) with LoadLibrary/GetProcAddress, runs the cases of one input file
 * and prints what the FMU gives as CSV on stdout. Compiled with MinGW (x86_64-w64-mingw32-gcc)
 * and run under wine by tests/test_wine_host.py, which runs the same cases through fmpy on the
 * FMUs' linux64 (x86_64-linux) binaries.
 * One process runs every case: wine starts once.
 *
 * Usage: fmi_win_host CASES_FILE
 *
 * The cases file holds one directive a line, tokens separated by single spaces. Numbers are the
 * 16 hex digits of an IEEE-754 double's bits, so that no C runtime's number parsing enters:
 *   case LABEL           start a case (the directives below belong to it)
 *   fmi VERSION          2 (the default) or 3: the FMI version of the DLL's functions
 *   dll PATH             the DLL, a Windows path (the rest of the line)
 *   guid GUID            FMI 3.0: the instantiationToken
 *   resources URI        fmuResourceLocation (the rest of the line); FMI 3.0: resourcePath, a
 *                        Windows path ending in a backslash
 *   instance NAME
 *   step BITS            communication step [s]
 *   steps N              number of steps
 *   set VR BITS          fmi2SetReal (fmi3SetFloat64) in initialisation mode, in the order given
 *   at K VR BITS         fmi2SetReal (fmi3SetFloat64) before the step from K * step
 *                        (0 <= K < N), in step order
 *   output VR NAME       a Real read at t = 0 and after every step
 *   run                  run the case
 *
 * Output per case (each line comma-separated; a message comes last and may hold commas):
 *   case,LABEL
 *   time,NAME,...        the header, then one row at t = 0 and one after each step (%.17g)
 *   log,STATUS,CATEGORY,MESSAGE   each message the FMU logs, formatted, newlines as \n
 *   status,CALL,K,STATUS the first call that returned neither OK nor Warning (K: the
 *                        step it was in, 0 before stepping; STATUS -1: a NULL instance, a
 *                        library or function that did not load), or status,done,N,0
 *   end,LABEL
 * Every call's status is checked; after a failure the host terminates (when initialised),
 * frees the instance and the library, and goes on with the next case. FMI 3.0 makes the FMI 2.0
 * calls by their FMI 3.0 names: fmi3InstantiateCoSimulation (no event mode, no early return, no
 * intermediate update), fmi3EnterInitializationMode with the start time (no SetupExperiment),
 * fmi3SetFloat64/fmi3GetFloat64 for fmi2SetReal/fmi2GetReal, and fmi3DoStep, whose event,
 * terminate, early-return and last-time answers are not printed. The exit code is 0 when
 * the cases file was read, whatever the FMUs answered, 2 when it was not.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <windows.h>

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

/* The value references are read once and passed to either version's functions. */
_Static_assert(sizeof(fmi2ValueReference) == sizeof(fmi3ValueReference), "value references");

typedef struct {
    unsigned k;
    fmi2ValueReference vr;
    double value;
} Event;

typedef struct {
    char label[256], dll[4096], guid[256], resources[4096], instance[256];
    int fmi;
    double step;
    unsigned steps;
    size_t n_set, n_at, n_out;
    fmi2ValueReference *set_vr, *out_vr;
    double *set_value;
    Event *at;
    char **out_name;
} Case;

static void print_log(int status, const char *category, const char *text)
{
    printf("log,%d,%s,", status, category ? category : "");
    for (const char *p = text; *p; p++) {
        if (*p == '\n') fputs("\\n", stdout);
        else if (*p != '\r') putchar(*p);
    }
    putchar('\n');
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
    fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)instance;
    char text[8192];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    print_log((int)status, category, text);
}

/* The FMI 3.0 logger: the message comes formatted. */
static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    print_log((int)status, category, message ? message : "");
}

static void *host_calloc(size_t n, size_t size) { return calloc(n, size); }
static void host_free(void *p) { free(p); }

static void *grow(void *p, size_t count, size_t size)
{
    void *q = realloc(p, (count + 1) * size);
    if (q == NULL) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    return q;
}

static double bits(const char *hex)
{
    uint64_t u = strtoull(hex, NULL, 16);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}

static void clear(Case *c)
{
    for (size_t i = 0; i < c->n_out; i++) free(c->out_name[i]);
    free(c->set_vr);
    free(c->set_value);
    free(c->at);
    free(c->out_vr);
    free(c->out_name);
    memset(c, 0, sizeof *c);
}

static void print_row(double t, const double *values, size_t n)
{
    printf("%.17g", t);
    for (size_t i = 0; i < n; i++) printf(",%.17g", values[i]);
    putchar('\n');
}

#define LOAD_AS(v, name)                                                                       \
    fmi##v##name##TYPE *name = (fmi##v##name##TYPE *)(void (*)(void))GetProcAddress(lib, "fmi" #v #name); \
    if (name == NULL) {                                                                         \
        printf("status,GetProcAddress fmi" #v #name ",0,-1\n");                                \
        FreeLibrary(lib);                                                                       \
        return;                                                                                 \
    }
#define LOAD(name) LOAD_AS(2, name)
#define LOAD3(name) LOAD_AS(3, name)

/* Stop the case at the first failing call: remember it, and skip to the clean-up. */
#define CALL(call, name, k)                                                                    \
    do {                                                                                        \
        int s_ = (int)(call); /* OK 0 and Warning 1 in both versions */                          \
        if (s_ != fmi2OK && s_ != fmi2Warning) {                                                \
            printf("status,%s,%u,%d\n", name, (unsigned)(k), (int)s_);                          \
            failed = 1;                                                                         \
            goto finish;                                                                        \
        }                                                                                       \
    } while (0)

static void run_fmi2(const Case *c, HMODULE lib)
{
    LOAD(Instantiate)
    LOAD(FreeInstance)
    LOAD(SetupExperiment)
    LOAD(EnterInitializationMode)
    LOAD(ExitInitializationMode)
    LOAD(Terminate)
    LOAD(SetReal)
    LOAD(GetReal)
    LOAD(DoStep)
    fmi2CallbackFunctions callbacks = {logger, host_calloc, host_free, NULL, NULL};
    fmi2Component fmu = Instantiate(c->instance, fmi2CoSimulation, c->guid, c->resources, &callbacks,
        fmi2False, fmi2True);
    if (fmu == NULL) {
        printf("status,fmi2Instantiate,0,-1\n");
        FreeLibrary(lib);
        return;
    }
    double *values = calloc(c->n_out ? c->n_out : 1, sizeof *values);
    int initialised = 0, failed = 0;
    unsigned k = 0;
    size_t next = 0;
    CALL(SetupExperiment(fmu, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment", 0);
    CALL(EnterInitializationMode(fmu), "fmi2EnterInitializationMode", 0);
    for (size_t i = 0; i < c->n_set; i++) CALL(SetReal(fmu, &c->set_vr[i], 1, &c->set_value[i]), "fmi2SetReal", 0);
    CALL(ExitInitializationMode(fmu), "fmi2ExitInitializationMode", 0);
    initialised = 1;
    CALL(GetReal(fmu, c->out_vr, c->n_out, values), "fmi2GetReal", 0);
    print_row(0.0, values, c->n_out);
    for (k = 0; k < c->steps; k++) {
        for (; next < c->n_at && c->at[next].k == k; next++)
            CALL(SetReal(fmu, &c->at[next].vr, 1, &c->at[next].value), "fmi2SetReal", k);
        double t = k * c->step;
        CALL(DoStep(fmu, t, c->step, fmi2True), "fmi2DoStep", k);
        CALL(GetReal(fmu, c->out_vr, c->n_out, values), "fmi2GetReal", k + 1);
        print_row((k + 1) * c->step, values, c->n_out);
    }
finish:
    if (initialised) {
        fmi2Status s = Terminate(fmu);
        if (!failed && s != fmi2OK && s != fmi2Warning) {
            printf("status,fmi2Terminate,%u,%d\n", k, (int)s);
            failed = 1;
        }
    }
    FreeInstance(fmu);
    FreeLibrary(lib);
    free(values);
    if (!failed) printf("status,done,%u,0\n", c->steps);
}

static void run_fmi3(const Case *c, HMODULE lib)
{
    LOAD3(InstantiateCoSimulation)
    LOAD3(FreeInstance)
    LOAD3(EnterInitializationMode)
    LOAD3(ExitInitializationMode)
    LOAD3(Terminate)
    LOAD3(SetFloat64)
    LOAD3(GetFloat64)
    LOAD3(DoStep)
    fmi3Instance fmu = InstantiateCoSimulation(c->instance, c->guid, c->resources, fmi3False, fmi3True, fmi3False,
        fmi3False, NULL, 0, NULL, logger3, NULL);
    if (fmu == NULL) {
        printf("status,fmi3InstantiateCoSimulation,0,-1\n");
        FreeLibrary(lib);
        return;
    }
    const fmi3ValueReference *set_vr = c->set_vr, *out_vr = c->out_vr;
    double *values = calloc(c->n_out ? c->n_out : 1, sizeof *values);
    int initialised = 0, failed = 0;
    unsigned k = 0;
    size_t next = 0;
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    CALL(EnterInitializationMode(fmu, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode", 0);
    for (size_t i = 0; i < c->n_set; i++)
        CALL(SetFloat64(fmu, &set_vr[i], 1, &c->set_value[i], 1), "fmi3SetFloat64", 0);
    CALL(ExitInitializationMode(fmu), "fmi3ExitInitializationMode", 0);
    initialised = 1;
    CALL(GetFloat64(fmu, out_vr, c->n_out, values, c->n_out), "fmi3GetFloat64", 0);
    print_row(0.0, values, c->n_out);
    for (k = 0; k < c->steps; k++) {
        for (; next < c->n_at && c->at[next].k == k; next++)
            CALL(SetFloat64(fmu, &c->at[next].vr, 1, &c->at[next].value, 1), "fmi3SetFloat64", k);
        double t = k * c->step;
        CALL(DoStep(fmu, t, c->step, fmi3True, &event, &terminate, &early, &last), "fmi3DoStep", k);
        CALL(GetFloat64(fmu, out_vr, c->n_out, values, c->n_out), "fmi3GetFloat64", k + 1);
        print_row((k + 1) * c->step, values, c->n_out);
    }
finish:
    if (initialised) {
        fmi3Status s = Terminate(fmu);
        if (!failed && s != fmi3OK && s != fmi3Warning) {
            printf("status,fmi3Terminate,%u,%d\n", k, (int)s);
            failed = 1;
        }
    }
    FreeInstance(fmu);
    FreeLibrary(lib);
    free(values);
    if (!failed) printf("status,done,%u,0\n", c->steps);
}

static void run_case(const Case *c)
{
    printf("case,%s\ntime", c->label);
    for (size_t i = 0; i < c->n_out; i++) printf(",%s", c->out_name[i]);
    putchar('\n');
    if (c->fmi != 2 && c->fmi != 3) {
        printf("status,fmi %d,0,-1\n", c->fmi);
        return;
    }
    HMODULE lib = LoadLibraryA(c->dll);
    if (lib == NULL) {
        printf("status,LoadLibrary %lu,0,-1\n", (unsigned long)GetLastError());
        return;
    }
    if (c->fmi == 3) run_fmi3(c, lib);
    else run_fmi2(c, lib);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: %s CASES_FILE\n", argv[0]);
        return 2;
    }
    FILE *in = fopen(argv[1], "r");
    if (in == NULL) {
        fprintf(stderr, "cannot open %s\n", argv[1]);
        return 2;
    }
    static char stdout_buffer[1 << 16];
    setvbuf(stdout, stdout_buffer, _IOFBF, sizeof stdout_buffer);
    Case c;
    memset(&c, 0, sizeof c);
    char line[8192];
    unsigned number = 0;
    while (fgets(line, sizeof line, in)) {
        number++;
        line[strcspn(line, "\r\n")] = '\0';
        if (line[0] == '\0') continue;
        char *rest = strchr(line, ' ');
        if (rest) *rest++ = '\0';
        else rest = line + strlen(line);
        char a[64], b[64], d[64];
        if (strcmp(line, "case") == 0) {
            clear(&c);
            c.fmi = 2;
            snprintf(c.label, sizeof c.label, "%s", rest);
        } else if (strcmp(line, "fmi") == 0) {
            c.fmi = (int)strtol(rest, NULL, 10);
        } else if (strcmp(line, "dll") == 0) {
            snprintf(c.dll, sizeof c.dll, "%s", rest);
        } else if (strcmp(line, "guid") == 0) {
            snprintf(c.guid, sizeof c.guid, "%s", rest);
        } else if (strcmp(line, "resources") == 0) {
            snprintf(c.resources, sizeof c.resources, "%s", rest);
        } else if (strcmp(line, "instance") == 0) {
            snprintf(c.instance, sizeof c.instance, "%s", rest);
        } else if (strcmp(line, "step") == 0) {
            c.step = bits(rest);
        } else if (strcmp(line, "steps") == 0) {
            c.steps = (unsigned)strtoul(rest, NULL, 10);
        } else if (strcmp(line, "set") == 0 && sscanf(rest, "%63s %63s", a, b) == 2) {
            c.set_vr = grow(c.set_vr, c.n_set, sizeof *c.set_vr);
            c.set_value = grow(c.set_value, c.n_set, sizeof *c.set_value);
            c.set_vr[c.n_set] = (fmi2ValueReference)strtoul(a, NULL, 10);
            c.set_value[c.n_set++] = bits(b);
        } else if (strcmp(line, "at") == 0 && sscanf(rest, "%63s %63s %63s", a, b, d) == 3) {
            c.at = grow(c.at, c.n_at, sizeof *c.at);
            c.at[c.n_at].k = (unsigned)strtoul(a, NULL, 10);
            if (c.n_at > 0 && c.at[c.n_at].k < c.at[c.n_at - 1].k) {
                fprintf(stderr, "%s:%u: 'at' out of step order\n", argv[1], number);
                return 2;
            }
            c.at[c.n_at].vr = (fmi2ValueReference)strtoul(b, NULL, 10);
            c.at[c.n_at++].value = bits(d);
        } else if (strcmp(line, "output") == 0 && sscanf(rest, "%63s %63s", a, b) == 2) {
            c.out_vr = grow(c.out_vr, c.n_out, sizeof *c.out_vr);
            c.out_name = grow(c.out_name, c.n_out, sizeof *c.out_name);
            c.out_vr[c.n_out] = (fmi2ValueReference)strtoul(a, NULL, 10);
            c.out_name[c.n_out++] = strdup(b);
        } else if (strcmp(line, "run") == 0) {
            run_case(&c);
            printf("end,%s\n", c.label);
            fflush(stdout);
        } else {
            fprintf(stderr, "%s:%u: cannot read '%s'\n", argv[1], number, line);
            return 2;
        }
    }
    clear(&c);
    fclose(in);
    return 0;
}
