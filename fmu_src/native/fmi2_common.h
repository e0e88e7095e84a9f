/*
 * What the native FMUs share: the FMI face every instance has (logging under the declared
 * categories, the state machine of fmi2_states.h, the life cycle, the status functions, and the
 * answers to the calls a model does not support), and number formatting. An instance struct
 * begins with an FmuBase, so that these functions can take any instance. A model defines
 * model_prepare (check the set-up and compute the initial outputs; called on leaving
 * initialisation mode), model_defaults (the state of a fresh instance; called by fmi2Reset) and
 * model_initialised (its info message once initialisation has ended: vehicle_face.h for every
 * vehicle) and model_warning (1, with the message, when the set-up taken at the end of
 * initialisation deserves a warning: the road's stop time past its end; 0 for every vehicle).
 * model_guid.h, which build.py generates into the FMU's sources/ beside this file, defines
 * MODEL_GUID, the GUID fmi2Instantiate checks: the sources compile with no definitions
 * from outside.
 *
 * Two faces share everything here. By default this is the FMI 2.0 face; a file that defines
 * FMU_FMI3 before including the model's C (build.py writes it for the FMI 3.0 build,
 * build/fmi3/) gets the FMI 3.0 face of fmi3_common.h instead, on the same version-neutral
 * functions (fmu_*: statuses FMU_OK .. FMU_FATAL, the numbers of both standards' statuses).
 */
#ifndef NATIVE_FMI2_COMMON_H
#define NATIVE_FMI2_COMMON_H

/* strdup, strtok_r are POSIX: with this the sources build as strict C11 too (-std=c11). It
 * takes effect where this file is the first include, as in the vehicles' C. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef FMU_FMI3
#include "fmi3Functions.h"
#include "fmi2TypesPlatform.h" /* fmi2Component, the type of the models' hooks below */
typedef fmi3LogMessageCallback FmuHostLogger;
#define FMU_STATE_NAMES FMI3_STATE_NAMES
#else
#include "fmi2Functions.h"
typedef fmi2CallbackLogger FmuHostLogger;
#define FMU_STATE_NAMES FMI2_STATE_NAMES
#endif

#include "model_guid.h"

#include "fmi2_states.h"
#include "fmi2_log_categories.h"

/* The statuses of both standards (fmi2Status and fmi3Status have these numbers). */
typedef enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_ERROR, FMU_FATAL } FmuStatus;

/* A value reference: fmi2ValueReference and fmi3ValueReference are both an unsigned int. */
typedef unsigned int FmuRef;

typedef struct {
    FmuHostLogger logger; /* the host's, NULL: no messages */
    void *environment;    /* handed back to the logger */
    char *name;
    int logging_on;
    unsigned categories; /* bit k: LOG_CATEGORIES[k] enabled */
    Phase phase;
    double start_time, last_successful_time;
    int stop_time_defined; /* the experiment's stop time (SetupExperiment; FMI 3.0: Enter...) */
    double stop_time;
    /* vehicles (vehicle_face.h): the place of liftoff_time in the outputs (-1: none), and
     * whether it grew in the last step */
    int liftoff_output, lifted;
} FmuBase;

static int model_prepare(fmi2Component c, char *error, size_t size);
static void model_defaults(fmi2Component c);
static void model_initialised(fmi2Component c);
static int model_warning(fmi2Component c, char *message, size_t size);

#include "live_instances.h"

/* What a face's instantiate call hands on: the call's name, the instance name, the GUID or
 * instantiation token asked for, the resources folder as a file system path (NULL if none),
 * whether co-simulation was asked for, loggingOn, and the host's logger. */
typedef struct {
    const char *call, *name, *token, *resources;
    int co_simulation, logging_on;
    FmuHostLogger logger;
    void *environment;
} FmuSetup;

/* ----- logging ------------------------------------------------------------------------------- */

/* The log categories every FMU declares and the category of each status: fmi2_log_categories.h
 * (LOG_CATEGORIES, log_category), shared with the Python bridge. */
#define ALL_LOG_CATEGORIES log_all_categories(N_LOG_CATEGORIES)

static void fmu_base_init(FmuBase *b, const FmuSetup *s)
{
    b->logger = s->logger;
    b->environment = s->environment;
    b->name = strdup(s->name ? s->name : "");
    b->logging_on = s->logging_on;
    b->categories = ALL_LOG_CATEGORIES;
}

/* 1 when an info message (logEvents) would be sent: logging on and logEvents enabled. */
static int fmu_logs_events(const FmuBase *b)
{
    return b->logger != NULL
        && log_category_enabled(b->logging_on, b->categories, LOG_CATEGORIES, N_LOG_CATEGORIES, log_category(FMU_OK));
}

/* The face's: hand one message to the host's logger. */
static void fmu_send(const FmuBase *b, FmuStatus status, const char *category, const char *text);

/* Send one message under its status's category: warnings and worse always (a master must
 * learn why a call failed), info messages (FMU_OK) with logging on and logEvents enabled. */
static void fmu_log(const FmuBase *b, FmuStatus status, const char *format, ...)
{
    if (b->logger == NULL || (status == FMU_OK && !fmu_logs_events(b))) return;
    char text[4096];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    status = (FmuStatus)log_status((int)status);
    fmu_send(b, status, log_category((int)status), text);
}

/* SetDebugLogging: the list read by log_categories_parse (fmi2_log_categories.h: no categories
 * is all of them; a list enables only its names); a list refused (FMU_ERROR, logged) leaves the
 * setting as it was. */
static FmuStatus fmu_set_debug_logging(FmuBase *b, const char *call, int on, size_t n, const char *const names[])
{
    char message[2048];
    unsigned wanted;
    if (log_categories_parse(call, LOG_CATEGORIES, N_LOG_CATEGORIES, n, names, &wanted, message, sizeof message)) {
        fmu_log(b, FMU_ERROR, "%s", message);
        return FMU_ERROR;
    }
    b->logging_on = on;
    b->categories = wanted;
    return FMU_OK;
}

/* 0 when the call is allowed in the instance's state (fmi2_states.h); else the CallOrderError
 * logged, 1. */
static int fmu_out_of_state(const FmuBase *b, StateCall call, const char *name)
{
    char message[256];
    if (!call_refused(call, b->phase, name, FMU_STATE_NAMES, message, sizeof message)) return 0;
    fmu_log(b, FMU_ERROR, "%s", message);
    return 1;
}

#ifdef FMU_FMI3
#define FMU_TOKEN_WORD "instantiation token"
#else
#define FMU_TOKEN_WORD "GUID"
#endif

/* What every native instantiation refuses, logged: model exchange (and scheduled execution),
 * and a GUID (instantiation token) other than the expected one (MODEL_GUID, or what a data FMU's
 * resources name). 1 when refused. */
static int fmu_instantiate_refused(const FmuBase *b, const FmuSetup *s, const char *expected)
{
    if (!s->co_simulation) {
        fmu_log(b, FMU_ERROR, "%s: this FMU supports co-simulation only", s->call);
        return 1;
    }
    if (s->token != NULL && strcmp(s->token, expected) != 0) {
        fmu_log(b, FMU_ERROR, "%s: " FMU_TOKEN_WORD " %s does not match this FMU's %s", s->call, s->token, expected);
        return 1;
    }
    return 0;
}

/* A double as Python's repr writes it: the shortest digits that read back the same, in fixed
 * notation for exponents -4..15 ("1.0", "0.0001", "100000.0"), else as "1e+16", "1e-05". */
static const char *repr(char *buffer, size_t size, double value)
{
    if (isnan(value)) return strncpy(buffer, "nan", size);
    if (isinf(value)) return strncpy(buffer, value > 0 ? "inf" : "-inf", size);
    int digits = 1;
    for (; digits < 17; digits++) {
        snprintf(buffer, size, "%.*e", digits - 1, value);
        if (strtod(buffer, NULL) == value) break;
    }
    snprintf(buffer, size, "%.*e", digits - 1, value);
    int exponent = atoi(strchr(buffer, 'e') + 1);
    if (exponent < -4 || exponent >= 16) return buffer;
    int decimals = digits - 1 - exponent;
    snprintf(buffer, size, "%.*f", decimals > 0 ? decimals : 0, value);
    if (!strchr(buffer, '.')) strncat(buffer, ".0", size - strlen(buffer) - 1);
    return buffer;
}

/* FMI 3.0's independent variable, time: its value reference comes with the FMI 3.0 build
 * (FMU_TIME_VR, in the C file build.py writes for it; fmi3_description.py), FMI 2.0 has none.
 * 1 (and the instance's time in *value) when vr is it. */
static int fmu_time_value(const FmuBase *b, FmuRef vr, double *value)
{
#ifdef FMU_TIME_VR
    if (vr == FMU_TIME_VR) {
        *value = b->last_successful_time; /* the start time until a step has been made */
        return 1;
    }
#endif
    (void)b, (void)vr, (void)value;
    return 0;
}

/* A setter's refusal of time, logged: 1 if vr is it. */
static int fmu_sets_time(const FmuBase *b, const char *call, FmuRef vr)
{
    double ignored;
    if (!fmu_time_value(b, vr, &ignored)) return 0;
    fmu_log(b, FMU_ERROR, "%s: ValueError: 'time' is the independent variable and cannot be set", call);
    return 1;
}

/* A getter's or setter's arrays: with values to pass (nvr > 0), a NULL array of value
 * references or values is refused, logged, before anything is read or written. 1 if so. */
static int fmu_null_arrays(const FmuBase *b, const char *call, size_t nvr, const void *vr, const void *values)
{
    if (nvr == 0 || (vr != NULL && values != NULL)) return 0;
    fmu_log(b, FMU_ERROR, "%s: ValueError: the array of %s is NULL, with nvr = %zu", call,
        vr == NULL ? "value references" : "values", nvr);
    return 1;
}

/* DoStep's refusal of a current communication point that is not the instance's time
 * (fmi2_states.h, step_time_taken), logged: 1 if refused. */
static int fmu_step_time_refused(const FmuBase *b, const char *call, double time)
{
    if (step_time_taken(time, b->last_successful_time)) return 0;
    char message[512], given[64], own[64];
    step_time_words(call, time, repr(given, sizeof given, time), repr(own, sizeof own, b->last_successful_time),
        message, sizeof message);
    fmu_log(b, FMU_ERROR, "%s", message);
    return 1;
}

/* ----- the life cycle, for both faces -------------------------------------------------------- */

static FmuStatus fmu_enter_initialization(FmuBase *b, const char *call)
{
    if (fmu_out_of_state(b, CALL_ENTER_INITIALIZATION_MODE, call)) return FMU_ERROR;
    b->phase = INITIALISATION;
    return FMU_OK;
}

/* Prepare the model (an error logged, the instance staying in initialisation mode), then step
 * mode, the model's info message and its warning if it has one (FMU_WARNING: the set-up is
 * taken, the instance is in step mode all the same). */
static FmuStatus fmu_exit_initialization(fmi2Component c, const char *call)
{
    FmuBase *b = c;
    if (fmu_out_of_state(b, CALL_EXIT_INITIALIZATION_MODE, call)) return FMU_ERROR;
    char error[2048];
    if (model_prepare(c, error, sizeof error) != 0) {
        fmu_log(b, FMU_ERROR, "%s: %s", call, error);
        return FMU_ERROR;
    }
    b->phase = STEPPING;
    if (fmu_logs_events(b)) model_initialised(c);
    if (model_warning(c, error, sizeof error)) {
        fmu_log(b, FMU_WARNING, "%s: %s", call, error);
        return FMU_WARNING;
    }
    return FMU_OK;
}

static FmuStatus fmu_terminate(FmuBase *b, const char *call)
{
    if (fmu_out_of_state(b, CALL_TERMINATE, call)) return FMU_ERROR;
    b->phase = TERMINATED;
    return FMU_OK;
}

/* The experiment of a fresh instance: from t = 0, no stop time. */
static void fmu_no_experiment(FmuBase *b)
{
    b->start_time = b->last_successful_time = 0.0;
    b->stop_time_defined = 0;
    b->stop_time = 0.0;
}

/* The experiment of SetupExperiment (FMI 3.0: EnterInitializationMode). */
static void fmu_experiment(FmuBase *b, double start_time, int stop_time_defined, double stop_time)
{
    b->start_time = b->last_successful_time = start_time;
    b->stop_time_defined = stop_time_defined;
    b->stop_time = stop_time_defined ? stop_time : 0.0;
}

/* A fresh instance (model_defaults puts it in "instantiated"), from any state: nothing of the
 * old run is left (its time, its experiment, its lift-off), only the logging setting. */
static FmuStatus fmu_reset(fmi2Component c)
{
    FmuBase *b = c;
    model_defaults(c);
    b->phase = INSTANTIATED;
    b->lifted = 0;
    fmu_no_experiment(b);
    return FMU_OK;
}

/* A getter or setter of a type the model has no variable of: the state checked first, then
 * refused if it names any variable. */
static FmuStatus fmu_other_type(FmuBase *b, StateCall call, const char *what, size_t nvr)
{
    if (fmu_out_of_state(b, call, what)) return FMU_ERROR;
    if (nvr == 0) return FMU_OK;
    fmu_log(b, FMU_ERROR, "%s: this FMU has no variable of that type (see its modelDescription.xml)", what);
    return FMU_ERROR;
}

static FmuStatus fmu_unsupported(FmuBase *b, const char *what)
{
    fmu_log(b, FMU_ERROR, "%s is not supported by this FMU (see its modelDescription.xml)", what);
    return FMU_ERROR;
}

#ifdef FMU_FMI3
#include "fmi3_common.h"
#else

/* ----- the FMI 2.0 face ---------------------------------------------------------------------- */

/* '%' is doubled: the FMI 2.0 host's logger takes a printf format. */
static void fmu_send(const FmuBase *b, FmuStatus status, const char *category, const char *text)
{
    char escaped[8192];
    size_t o = 0;
    for (size_t i = 0; text[i] && o + 2 < sizeof escaped; i++) {
        escaped[o++] = text[i];
        if (text[i] == '%') escaped[o++] = '%';
    }
    escaped[o] = '\0';
    b->logger(b->environment, b->name, (fmi2Status)status, category, escaped);
}

/* The set-up of an fmi2Instantiate call. */
static FmuSetup fmi2_setup(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    const char *resources, const fmi2CallbackFunctions *functions, fmi2Boolean loggingOn)
{
    FmuSetup s = {.call = "fmi2Instantiate", .name = instanceName, .token = fmuGUID, .resources = resources,
        .co_simulation = fmuType == fmi2CoSimulation, .logging_on = loggingOn == fmi2True};
    if (functions != NULL) {
        s.logger = functions->logger;
        s.environment = functions->componentEnvironment;
    }
    return s;
}

/* Every entry point's first check: the instance is live (live_instances.h), else fmi2Error
 * without touching it. */
#define BASE(c) FmuBase *base = (FmuBase *)(c); if (!live_check(base, __func__)) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    BASE(c);
    return (fmi2Status)fmu_set_debug_logging(base, "fmi2SetDebugLogging", loggingOn == fmi2True, n, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
    fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined, (void)tolerance;
    BASE(c);
    if (fmu_out_of_state(base, CALL_SETUP_EXPERIMENT, "fmi2SetupExperiment")) return fmi2Error;
    fmu_experiment(base, startTime, stopTimeDefined == fmi2True, stopTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BASE(c);
    return (fmi2Status)fmu_enter_initialization(base, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BASE(c);
    return (fmi2Status)fmu_exit_initialization(base, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BASE(c);
    return (fmi2Status)fmu_terminate(base, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BASE(c);
    return (fmi2Status)fmu_reset(base);
}

/* ----- the rest of the FMI 2.0 co-simulation API -------------------------------------------- */

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_GET, "fmi2GetInteger", nvr);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_GET, "fmi2GetBoolean", nvr);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_SET, "fmi2SetInteger", nvr);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_SET, "fmi2SetBoolean", nvr);
}
#ifndef FMU_HAS_STRINGS /* a model with String variables writes its own */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_GET, "fmi2GetString", nvr);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr, (void)value;
    BASE(c);
    return (fmi2Status)fmu_other_type(base, CALL_SET, "fmi2SetString", nvr);
}
#endif

fmi2Status fmi2CancelStep(fmi2Component c)
{
    BASE(c);
    return (fmi2Status)fmu_unsupported(base, "fmi2CancelStep (steps are synchronous)");
}

/* A status inquiry's answer pointer: NULL is refused, logged. 1 if so. */
static int fmu_null_status(const FmuBase *b, const char *call, const void *value)
{
    if (value != NULL) return 0;
    fmu_log(b, FMU_ERROR, "%s: ValueError: the value pointer is NULL", call);
    return 1;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s, (void)value;
    BASE(c);
    (void)base;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BASE(c);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    if (fmu_null_status(base, __func__, value)) return fmi2Error;
    *value = base->last_successful_time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    BASE(c);
    (void)base;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    BASE(c);
    if (s != fmi2Terminated) return fmi2Discard;
    if (fmu_null_status(base, __func__, value)) return fmi2Error;
    *value = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s, (void)value;
    BASE(c);
    (void)base;
    return fmi2Discard;
}

static fmi2Status unsupported(fmi2Component c, const char *what)
{
    FmuBase *base = c;
    if (!live_check(base, what)) return fmi2Error;
    return (fmi2Status)fmu_unsupported(base, what);
}

#include "fmi2_unsupported.h"

#endif /* FMU_FMI3 */

#endif
