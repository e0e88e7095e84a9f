/*
 * The FMI face of a native vehicle: vehicle_fmi/slave.py's VehicleSlave in C, with its statuses
 * and its words (docs/fmi.md), for truck9dof_native.c and multiaxle_native.c. Road heights under
 * the first axle in, and the road geometry there (road_crossfall, road_curvature), fixed
 * parameters, outputs computed at the end of a step (the static loads before initialisation
 * ends), and the info messages of logEvents (the static wheel loads, lift-off, landing).
 *
 * One face for both standards: version-neutral functions (vehicle_instantiate, vehicle_set_real,
 * vehicle_get_real, vehicle_do_step: the checks, statuses and words, the calling function's name
 * in the messages) under two thin faces, FMI 2.0's and, when FMU_FMI3 is defined (build.py's
 * FMI 3.0 build), FMI 3.0's.
 *
 * The including file includes fmi2_common.h and its generated header (N_PARAMETERS,
 * PARAMETER_TABLE, PARAMETER_RANGE, N_OUTPUTS, OUTPUT_NAMES, VR_ROAD_LEFT, VR_ROAD_RIGHT,
 * VR_ROAD_CROSSFALL, VR_ROAD_CURVATURE, VR_FIRST_PARAMETER, VR_FIRST_OUTPUT, CROSSFALL,
 * MAX_ROAD_HEIGHT_M, GEOMETRY_MAX_ABS_CROSSFALL, MAX_ABS_CURVATURE_1_M), defines VEHICLE, its
 * instance type, which begins with `FmuBase base` and has the members
 *
 *     double p[N_PARAMETERS], road_left, road_right, road_crossfall, road_curvature,
 *         outputs[N_OUTPUTS], model_p[N_PARAMETERS], initial_road_crossfall; int prepared;
 *
 * and before including this file declares
 *
 *     static int vehicle_step(VEHICLE *v, double time_s, double step_s, double left, double right,
 *         double crossfall_change, double curvature, char *why, size_t size);
 *         0; -1 the step discarded, why filled; -2 out of memory
 *     static void vehicle_release(VEHICLE *v);   frees what the instance holds besides itself
 *
 * and model_prepare (fmi2_common.h), which may use range_problems, initial_road_problem and
 * initial_geometry (which fills model_p, the parameters the model is built for).
 */
#ifndef NATIVE_VEHICLE_FACE_H
#define NATIVE_VEHICLE_FACE_H

/* ----- parameter checks (vehicle_fmi/parameters.py, range_problems) -------------------------- */

/* Append one problem to a "; "-separated list. */
static void append_problem(char *out, size_t size, const char *problem)
{
    if (out[0]) strncat(out, "; ", size - strlen(out) - 1);
    strncat(out, problem, size - strlen(out) - 1);
}

/* Non-finite values, non-positive ones where > 0 is required, a variant's code that is none,
 * negative ones where >= 0 is, and values beyond their kind's range: one message per parameter at fault, naming it. 1 if any. */
static int range_problems(const double *p, char *out, size_t size)
{
    out[0] = '\0';
    char value[64];
    for (int k = 0; k < N_PARAMETERS; k++) {
        const ParameterInfo *spec = &PARAMETER_TABLE[k];
        const ParameterRange *range = &PARAMETER_RANGE[k];
        double v = p[k];
        char problem[256] = "";
        if (!isfinite(v))
            snprintf(problem, sizeof problem, "parameter '%s' must be finite, got %s", spec->name,
                repr(value, sizeof value, v));
        else if (spec->must_be_positive && v <= 0.0)
            snprintf(problem, sizeof problem, "parameter '%s' must be > 0 %s, got %s", spec->name,
                spec->unit, repr(value, sizeof value, v));
        else if (spec->n_choices && !(v == floor(v) && v >= 0.0 && v < spec->n_choices))
            snprintf(problem, sizeof problem, "parameter '%s' = %s is not one of %s", spec->name,
                repr(value, sizeof value, v), spec->choices);
        else if (spec->non_negative && v < 0.0)
            snprintf(problem, sizeof problem, "parameter '%s' must be >= 0 %s, got %s", spec->name,
                spec->unit, repr(value, sizeof value, v));
        else if (range->kind && !(range->low <= v && v <= range->high))
            snprintf(problem, sizeof problem,
                "parameter '%s' = %s %s is outside %g to %g %s, the range the model admits for %s",
                spec->name, repr(value, sizeof value, v), spec->unit, range->low, range->high, spec->unit,
                range->kind);
        if (problem[0]) append_problem(out, size, problem);
    }
    return out[0] != '\0';
}

/* The small-angle model's crossfall limit, as both Python models word it. */
static void crossfall_problem(double crossfall, char *out, size_t size)
{
    char value[64], limit[64];
    snprintf(out, size,
        "parameter 'crossfall' = %s is beyond +-%s (15 %%), outside the small-angle model's range",
        repr(value, sizeof value, crossfall), repr(limit, sizeof limit, MAX_ABS_CROSSFALL));
}

/* The initial road heights must be road heights (VehicleSlave._ensure_prepared). 1 with
 * "ValueError: ..." in error if not. */
static int initial_road_problem(double left, double right, char *error, size_t size)
{
    const char *names[2] = {"road_left", "road_right"};
    double heights[2] = {left, right};
    for (int i = 0; i < 2; i++)
        if (!(fabs(heights[i]) <= MAX_ROAD_HEIGHT_M)) {
            char h[64];
            snprintf(error, size,
                "ValueError: initial %s = %s m is not a road height (finite, within +-%g m)",
                names[i], repr(h, sizeof h, heights[i]), MAX_ROAD_HEIGHT_M);
            return 1;
        }
    return 0;
}

/* Why the road geometry inputs cannot be taken (vehicle_fmi/slave.py, geometry_problem): 1 with
 * the words in out, 0 if they can. */
static int geometry_problem(double parameter, double crossfall, double curvature, int initial, char *out,
    size_t size)
{
    char a[64], b[64], limit[64];
    /* at initialisation a road_crossfall of 0 leaves the parameter alone to the model's own check,
     * which names it; in a step the sum is checked whatever the input */
    if (!(initial && crossfall == 0.0)
        && !(isfinite(crossfall) && fabs(parameter + crossfall) <= GEOMETRY_MAX_ABS_CROSSFALL)) {
        snprintf(out, size,
            "road_crossfall = %s with the parameter crossfall = %s is not a crossfall the model takes"
            " (finite, their sum within +-%s)",
            repr(a, sizeof a, crossfall), repr(b, sizeof b, parameter),
            repr(limit, sizeof limit, GEOMETRY_MAX_ABS_CROSSFALL));
        return 1;
    }
    if (!(isfinite(curvature) && fabs(curvature) <= MAX_ABS_CURVATURE_1_M)) {
        snprintf(out, size,
            "road_curvature = %s 1/m is not a path curvature the model takes (finite, within +-%s"
            " 1/m: radius 10 m or more)",
            repr(a, sizeof a, curvature), repr(limit, sizeof limit, MAX_ABS_CURVATURE_1_M));
        return 1;
    }
    return 0;
}

/* The initial road geometry checked (1 with "ValueError: initial ..." in error if refused), and
 * the set-up the model is built for: the parameters with the initial road_crossfall added to
 * 'crossfall', the operating point the model is exact at and linear about
 * (VehicleSlave._ensure_prepared); steps then hand the model the crossfall beyond it. */
static int initial_geometry(VEHICLE *v, char *error, size_t size)
{
    char problem[512];
    if (geometry_problem(v->p[CROSSFALL], v->road_crossfall, v->road_curvature, 1, problem, sizeof problem)) {
        snprintf(error, size, "ValueError: initial %s", problem);
        return 1;
    }
    memcpy(v->model_p, v->p, sizeof v->model_p);
    v->model_p[CROSSFALL] += v->road_crossfall;
    v->initial_road_crossfall = v->road_crossfall;
    return 0;
}

/* ----- the FMI face, for both standards ---------------------------------------------------- */

static void model_defaults(fmi2Component c)
{
    VEHICLE *v = c;
    for (int k = 0; k < N_PARAMETERS; k++) v->p[k] = PARAMETER_TABLE[k].start;
    v->road_left = v->road_right = v->road_crossfall = v->road_curvature = 0.0;
    v->base.phase = INSTANTIATED;
    v->prepared = 0;
    memset(v->outputs, 0, sizeof v->outputs);
}

/* The place of the output `name` in outputs, or -1. */
static int output_named(const char *name)
{
    for (int k = 0; k < N_OUTPUTS; k++)
        if (strcmp(OUTPUT_NAMES[k], name) == 0) return k;
    return -1;
}

/* Once initialisation has ended (with logEvents on): the static wheel loads, every tyre-force
 * output (Fz_*) in the order of modelDescription.xml. */
static void model_initialised(fmi2Component c)
{
    VEHICLE *v = c;
    char text[2048] = "static wheel loads: ", value[64];
    const char *separator = "";
    for (int k = 0; k < N_OUTPUTS; k++)
        if (strncmp(OUTPUT_NAMES[k], "Fz_", 3) == 0) {
            size_t used = strlen(text);
            snprintf(text + used, sizeof text - used, "%s%s = %s N", separator, OUTPUT_NAMES[k],
                repr(value, sizeof value, v->outputs[k]));
            separator = ", ";
        }
    fmu_log(&v->base, FMU_OK, "%s", text);
}

/* No vehicle warns at the end of initialisation: a set-up it cannot run is refused (fmi2Error),
 * and it takes any stop time, steps being limited by nothing but their inputs. */
static int model_warning(fmi2Component c, char *message, size_t size)
{
    (void)c, (void)message, (void)size;
    return 0;
}

static VEHICLE *vehicle_instantiate(const FmuSetup *s)
{
    VEHICLE *v = calloc(1, sizeof *v);
    if (v == NULL) return NULL;
    fmu_base_init(&v->base, s);
    v->base.liftoff_output = output_named("liftoff_time");
    if (!fmu_instantiate_refused(&v->base, s, MODEL_GUID) && live_add(v) == 0) {
        model_defaults(v);
        return v;
    }
    free(v->base.name);
    free(v);
    return NULL;
}

/* `call`: the face's FreeInstance, named in the line of a free of no live instance. */
static void vehicle_free(VEHICLE *v, const char *call)
{
    if (v == NULL || !live_remove(v, call)) return;
    vehicle_release(v);
    free(v->base.name);
    free(v);
}

static int is_parameter(FmuRef vr) { return vr >= VR_FIRST_PARAMETER && vr < VR_FIRST_PARAMETER + N_PARAMETERS; }
static int is_output(FmuRef vr) { return vr >= VR_FIRST_OUTPUT && vr < VR_FIRST_OUTPUT + N_OUTPUTS; }
static int is_input(FmuRef vr)
{
    return vr == VR_ROAD_LEFT || vr == VR_ROAD_RIGHT || vr == VR_ROAD_CROSSFALL || vr == VR_ROAD_CURVATURE;
}

/* Set inputs and parameters; `call` names the face's function in messages. */
static FmuStatus vehicle_set_real(VEHICLE *v, const char *call, const FmuRef vr[], size_t nvr, const double value[])
{
    if (fmu_null_arrays(&v->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&v->base, CALL_SET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (is_output(vr[i])) {
            fmu_log(&v->base, FMU_ERROR, "%s: ValueError: '%s' is an output and cannot be set", call,
                OUTPUT_NAMES[vr[i] - VR_FIRST_OUTPUT]);
            return FMU_ERROR;
        }
        if (fmu_sets_time(&v->base, call, vr[i])) return FMU_ERROR;
        if (!is_input(vr[i]) && !is_parameter(vr[i])) {
            fmu_log(&v->base, FMU_ERROR, "%s: KeyError: 'no variable with value reference %u'", call, vr[i]);
            return FMU_ERROR;
        }
        if (v->base.phase == STEPPING && is_parameter(vr[i])) {
            fmu_log(&v->base, FMU_ERROR,
                "%s: FixedParameterError: parameter '%s' is fixed and cannot be changed"
                " after initialisation; the instance goes on with its old value",
                call, PARAMETER_TABLE[vr[i] - VR_FIRST_PARAMETER].name);
            return FMU_ERROR;
        }
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_ROAD_LEFT) v->road_left = value[i];
        else if (vr[i] == VR_ROAD_RIGHT) v->road_right = value[i];
        else if (vr[i] == VR_ROAD_CROSSFALL) v->road_crossfall = value[i];
        else if (vr[i] == VR_ROAD_CURVATURE) v->road_curvature = value[i];
        else v->p[vr[i] - VR_FIRST_PARAMETER] = value[i];
    }
    if (v->base.phase != STEPPING) v->prepared = 0;
    return FMU_OK;
}

static FmuStatus vehicle_get_real(VEHICLE *v, const char *call, const FmuRef vr[], size_t nvr, double value[])
{
    if (fmu_null_arrays(&v->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&v->base, CALL_GET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (is_output(vr[i])) {
            char error[2048];
            if (model_prepare(v, error, sizeof error) != 0) {
                fmu_log(&v->base, FMU_ERROR, "%s: %s", call, error);
                return FMU_ERROR;
            }
            value[i] = v->outputs[vr[i] - VR_FIRST_OUTPUT];
        } else if (is_parameter(vr[i])) {
            value[i] = v->p[vr[i] - VR_FIRST_PARAMETER];
        } else if (vr[i] == VR_ROAD_LEFT) {
            value[i] = v->road_left;
        } else if (vr[i] == VR_ROAD_RIGHT) {
            value[i] = v->road_right;
        } else if (vr[i] == VR_ROAD_CROSSFALL) {
            value[i] = v->road_crossfall;
        } else if (vr[i] == VR_ROAD_CURVATURE) {
            value[i] = v->road_curvature;
        } else if (!fmu_time_value(&v->base, vr[i], &value[i])) {
            fmu_log(&v->base, FMU_ERROR, "%s: KeyError: 'no variable with value reference %u'", call, vr[i]);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

/* After a step: the info messages of lift-off (liftoff_time grew in this step and not in the
 * one before) and landing (it grew in the one before and not in this one). */
static void liftoff_events(VEHICLE *v, double time, double h, double liftoff_before)
{
    int grew = v->outputs[v->base.liftoff_output] > liftoff_before;
    char a[64], b[64];
    if (grew && !v->base.lifted)
        fmu_log(&v->base, FMU_OK, "lift-off: a wheel left the road in the step from t = %s s to %s s",
            repr(a, sizeof a, time), repr(b, sizeof b, time + h));
    else if (!grew && v->base.lifted)
        fmu_log(&v->base, FMU_OK, "landing: every wheel is on the road again by t = %s s",
            repr(b, sizeof b, time + h));
    v->base.lifted = grew;
}

static FmuStatus vehicle_do_step(VEHICLE *v, const char *call, double time, double h)
{
    char a[64], b[64], s[64];
    if (fmu_out_of_state(&v->base, CALL_DO_STEP, call)) return FMU_ERROR;
    if (fmu_step_time_refused(&v->base, call, time)) return FMU_ERROR;
    if (!(isfinite(h) && h > 0.0)) { /* FMI requires > 0: an invalid argument, not a step */
        fmu_log(&v->base, FMU_ERROR, "%s: ValueError: communication step must be a finite number > 0 s, got %s",
            call, repr(s, sizeof s, h));
        return FMU_ERROR;
    }
    if (!(fabs(v->road_left) <= MAX_ROAD_HEIGHT_M && fabs(v->road_right) <= MAX_ROAD_HEIGHT_M)) {
        fmu_log(&v->base, FMU_DISCARD,
            "road input at t = %s s is not a road height (road_left = %s, road_right = %s; finite"
            " and within +-%g m); step discarded, outputs hold their last values",
            repr(s, sizeof s, time), repr(a, sizeof a, v->road_left), repr(b, sizeof b, v->road_right),
            MAX_ROAD_HEIGHT_M);
        return FMU_DISCARD;
    }
    char why[512];
    if (geometry_problem(v->p[CROSSFALL], v->road_crossfall, v->road_curvature, 0, why, sizeof why)) {
        fmu_log(&v->base, FMU_DISCARD, "at t = %s s: %s; step discarded, outputs hold their last values",
            repr(s, sizeof s, time), why);
        return FMU_DISCARD;
    }
    int liftoff = v->base.liftoff_output;
    double liftoff_before = liftoff >= 0 ? v->outputs[liftoff] : 0.0;
    int status = vehicle_step(v, time, h, v->road_left, v->road_right, v->road_crossfall - v->initial_road_crossfall,
        v->road_curvature, why, sizeof why);
    if (status == -2) {
        fmu_log(&v->base, FMU_ERROR, "%s: out of memory", call);
        return FMU_ERROR;
    }
    if (status != 0) {
        fmu_log(&v->base, FMU_DISCARD, "%s; step discarded, outputs hold their last values", why);
        return FMU_DISCARD;
    }
    v->base.last_successful_time = time + h;
    if (liftoff >= 0) liftoff_events(v, time, h, liftoff_before);
    return FMU_OK;
}

/* Every entry point's first check: the instance is live (live_instances.h). */
#define THE_VEHICLE(c, failed) VEHICLE *v = (VEHICLE *)(c); if (!live_check(v, __func__)) return failed

#ifdef FMU_FMI3

/* ----- the FMI 3.0 face ---------------------------------------------------------------------- */

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)resourcePath, (void)visible, (void)eventModeUsed, (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    FmuSetup s = fmi3_setup("fmi3InstantiateCoSimulation", instanceName, instantiationToken, NULL, loggingOn,
        instanceEnvironment, logMessage);
    return vehicle_instantiate(&s);
}

void fmi3FreeInstance(fmi3Instance c) { vehicle_free(c, __func__); }

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 value[],
    size_t nValues)
{
    THE_VEHICLE(c, fmi3Error);
    if (fmi3_not_scalar(&v->base, "fmi3SetFloat64", nvr, nValues)) return fmi3Error;
    return (fmi3Status)vehicle_set_real(v, "fmi3SetFloat64", vr, nvr, value);
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 value[],
    size_t nValues)
{
    THE_VEHICLE(c, fmi3Error);
    if (fmi3_not_scalar(&v->base, "fmi3GetFloat64", nvr, nValues)) return fmi3Error;
    return (fmi3Status)vehicle_get_real(v, "fmi3GetFloat64", vr, nvr, value);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
    fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    THE_VEHICLE(c, fmi3Error);
    FmuStatus status = vehicle_do_step(v, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    fmi3_step_results(&v->base, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime);
    return (fmi3Status)status;
}

#else

/* ----- the FMI 2.0 face ---------------------------------------------------------------------- */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions, fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation, (void)visible;
    FmuSetup s = fmi2_setup(instanceName, fmuType, fmuGUID, NULL, functions, loggingOn);
    return vehicle_instantiate(&s);
}

void fmi2FreeInstance(fmi2Component c) { vehicle_free(c, __func__); }

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    THE_VEHICLE(c, fmi2Error);
    return (fmi2Status)vehicle_set_real(v, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    THE_VEHICLE(c, fmi2Error);
    return (fmi2Status)vehicle_get_real(v, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
    fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    THE_VEHICLE(c, fmi2Error);
    return (fmi2Status)vehicle_do_step(v, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

#endif /* FMU_FMI3 */

#endif
