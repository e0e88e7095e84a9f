/*
 * What the native FMUs share: the FMI face every instance has (logging, the life cycle, the
 * status functions, and the answers to the calls a model does not support), and number
 * formatting. An instance struct begins with an FmuBase, so that these functions can take any
 * fmi2Component. A model defines model_prepare (check the set-up and compute the initial
 * outputs; called on leaving initialisation mode) and model_defaults (the state of a fresh
 * instance; called by fmi2Reset). model_guid.h, which build.py generates into the FMU's sources/
 * beside this file, defines MODEL_GUID, the GUID fmi2Instantiate checks: the sources compile with
 * no definitions from outside.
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

#include "fmi2Functions.h"

#include "model_guid.h"

typedef enum { INSTANTIATED, INITIALISATION, STEPPING } Phase;

typedef struct {
    fmi2CallbackFunctions callbacks;
    char *name;
    int logging_on;
    Phase phase;
    double start_time, last_successful_time;
} FmuBase;

static int model_prepare(fmi2Component c, char *error, size_t size);
static void model_defaults(fmi2Component c);

#include "live_instances.h"

static void fmu_base_init(FmuBase *b, fmi2String name, const fmi2CallbackFunctions *f, fmi2Boolean on)
{
    if (f != NULL) b->callbacks = *f;
    b->name = strdup(name ? name : "");
    b->logging_on = on == fmi2True;
}

/* Send one message: warnings and worse always, others with logging on. '%' is doubled: the
 * host's logger takes a printf format. */
static void fmu_log(const FmuBase *b, fmi2Status status, const char *format, ...)
{
    if (b->callbacks.logger == NULL || (status < fmi2Warning && !b->logging_on)) return;
    char text[2048], escaped[4096];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    size_t o = 0;
    for (size_t i = 0; text[i] && o + 2 < sizeof escaped; i++) {
        escaped[o++] = text[i];
        if (text[i] == '%') escaped[o++] = '%';
    }
    escaped[o] = '\0';
    const char *category = status >= fmi2Error ? "logStatusError"
        : status == fmi2Warning               ? "logStatusWarning"
                                               : "logAll";
    b->callbacks.logger(b->callbacks.componentEnvironment, b->name, status, category, escaped);
}

/* What every native fmi2Instantiate refuses, logged: model exchange, and a GUID other than the
 * expected one (MODEL_GUID, or what a data FMU's resources name). 1 when refused. */
static int fmu_instantiate_refused(const FmuBase *b, fmi2Type type, fmi2String guid, const char *expected)
{
    if (type != fmi2CoSimulation) {
        fmu_log(b, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        return 1;
    }
    if (guid != NULL && strcmp(guid, expected) != 0) {
        fmu_log(b, fmi2Error, "fmi2Instantiate: GUID %s does not match this FMU's %s", guid, expected);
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

#define BASE(c) FmuBase *base = (FmuBase *)(c); if (base == NULL) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n, const fmi2String categories[])
{
    (void)n, (void)categories;
    BASE(c);
    base->logging_on = loggingOn == fmi2True;
    return fmi2OK;
}

/* ----- the life cycle ------------------------------------------------------------------------ */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
    fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    BASE(c);
    base->start_time = base->last_successful_time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    BASE(c);
    base->phase = INITIALISATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    BASE(c);
    char error[2048];
    if (model_prepare(c, error, sizeof error) != 0) {
        fmu_log(base, fmi2Error, "fmi2ExitInitializationMode: %s", error);
        return fmi2Error;
    }
    base->phase = STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    BASE(c);
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    BASE(c);
    model_defaults(c);
    return fmi2OK;
}

/* ----- the rest of the FMI 2.0 co-simulation API -------------------------------------------- */

static fmi2Status not_for_this_model(fmi2Component c, const char *what)
{
    BASE(c);
    fmu_log(base, fmi2Error, "%s: this FMU has no variable of that type (see its modelDescription.xml)", what);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2GetInteger") : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2GetBoolean") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2SetInteger") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2SetBoolean") : fmi2OK;
}
#ifndef FMU_HAS_STRINGS /* a model with String variables writes its own */
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2GetString") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    (void)vr, (void)value;
    return nvr ? not_for_this_model(c, "fmi2SetString") : fmi2OK;
}
#endif

fmi2Status fmi2CancelStep(fmi2Component c) { return not_for_this_model(c, "fmi2CancelStep (steps are synchronous)"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    BASE(c);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    *value = base->last_successful_time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    (void)c;
    if (s != fmi2Terminated) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

static fmi2Status unsupported(fmi2Component c, const char *what)
{
    BASE(c);
    fmu_log(base, fmi2Error, "%s is not supported by this FMU (see its modelDescription.xml)", what);
    return fmi2Error;
}

#include "fmi2_unsupported.h"

#endif
