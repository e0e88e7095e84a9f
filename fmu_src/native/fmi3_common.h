/*
 * The FMI 3.0 face of what every native FMU shares (fmi2_common.h includes it in place of the
 * FMI 2.0 face when FMU_FMI3 is defined): logging, the life cycle on the same state machine
 * (fmi2_states.h, with FMI 3.0's call names and state words), and the answers to every FMI 3.0
 * function a co-simulation FMU without events, clocks, FMU state or derivatives does not
 * support. The model's face (vehicle_face.h, road_profile.c) adds fmi3InstantiateCoSimulation,
 * fmi3FreeInstance, fmi3GetFloat64, fmi3SetFloat64 and fmi3DoStep (and the road's String
 * functions) on the version-neutral functions both faces call.
 *
 * Every function of fmi3Functions.h is exported: importers such as fmpy load them all.
 */
#ifndef NATIVE_FMI3_COMMON_H
#define NATIVE_FMI3_COMMON_H

/* The FMI 3.0 logger takes the message as it is (no printf format) and no instance name. */
static void fmu_send(const FmuBase *b, FmuStatus status, const char *category, const char *text)
{
    b->logger(b->environment, (fmi3Status)status, category, text);
}

/* The set-up of an fmi3Instantiate* call. */
static FmuSetup fmi3_setup(const char *call, fmi3String instanceName, fmi3String instantiationToken,
    const char *resources, fmi3Boolean loggingOn, fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger)
{
    FmuSetup s = {.call = call, .name = instanceName, .token = instantiationToken, .resources = resources,
        .co_simulation = 1, .logging_on = loggingOn, .logger = logger, .environment = environment};
    return s;
}

/* Every variable is a scalar: a getter or setter has one value per value reference. 1 (logged)
 * if not. */
static int fmi3_not_scalar(const FmuBase *b, const char *call, size_t nvr, size_t n_values)
{
    if (n_values == nvr) return 0;
    fmu_log(b, FMU_ERROR, "%s: %zu values for %zu value references: every variable of this FMU is a scalar", call,
        n_values, nvr);
    return 1;
}

/* What fmi3DoStep reports besides its status: no event, no request to terminate, no early
 * return, and the time of the last step that succeeded. */
static void fmi3_step_results(const FmuBase *b, fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
    fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = b->last_successful_time;
}

/* An instantiation this FMU refuses before it has an instance: logged through the caller's
 * logger. */
static fmi3Instance fmi3_refuse_interface(const char *call, fmi3String instanceName, fmi3InstanceEnvironment environment,
    fmi3LogMessageCallback logger)
{
    FmuBase b = {.logger = logger, .environment = environment, .name = (char *)instanceName};
    fmu_log(&b, FMU_ERROR, "%s: this FMU supports co-simulation only", call);
    return NULL;
}

/* Every entry point's first check: the instance is live (live_instances.h), else fmi3Error
 * without touching it. */
#define BASE3(c) FmuBase *base = (FmuBase *)(c); if (!live_check(base, __func__)) return fmi3Error

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn, size_t nCategories, const fmi3String categories[])
{
    BASE3(c);
    return (fmi3Status)fmu_set_debug_logging(base, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    return fmi3_refuse_interface("fmi3InstantiateModelExchange", instanceName, instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate, fmi3LockPreemptionCallback lockPreemption,
    fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    return fmi3_refuse_interface("fmi3InstantiateScheduledExecution", instanceName, instanceEnvironment, logMessage);
}

/* ----- the life cycle ------------------------------------------------------------------------ */

/* FMI 3.0 has no SetupExperiment: the experiment comes with this call. */
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
    fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    (void)toleranceDefined, (void)tolerance;
    BASE3(c);
    FmuStatus status = fmu_enter_initialization(base, "fmi3EnterInitializationMode");
    if (status == FMU_OK) fmu_experiment(base, startTime, stopTimeDefined, stopTime);
    return (fmi3Status)status;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    BASE3(c);
    return (fmi3Status)fmu_exit_initialization(base, "fmi3ExitInitializationMode");
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    BASE3(c);
    return (fmi3Status)fmu_terminate(base, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    BASE3(c);
    return (fmi3Status)fmu_reset(base);
}

/* ----- getters and setters of types the model has none of ----------------------------------- */

#define FMI3_NO_GETTER(kind, type)                                                                            \
    fmi3Status fmi3Get##kind(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, type values[], size_t n) \
    {                                                                                                         \
        (void)vr, (void)values, (void)n;                                                                      \
        BASE3(c);                                                                                             \
        return (fmi3Status)fmu_other_type(base, CALL_GET, "fmi3Get" #kind, nvr);                              \
    }
#define FMI3_NO_SETTER(kind, type)                                                                            \
    fmi3Status fmi3Set##kind(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const type values[],   \
        size_t n)                                                                                             \
    {                                                                                                         \
        (void)vr, (void)values, (void)n;                                                                      \
        BASE3(c);                                                                                             \
        return (fmi3Status)fmu_other_type(base, CALL_SET, "fmi3Set" #kind, nvr);                              \
    }
#define FMI3_NO_VARIABLES(kind, type) FMI3_NO_GETTER(kind, type) FMI3_NO_SETTER(kind, type)

FMI3_NO_VARIABLES(Float32, fmi3Float32)
FMI3_NO_VARIABLES(Int8, fmi3Int8)
FMI3_NO_VARIABLES(UInt8, fmi3UInt8)
FMI3_NO_VARIABLES(Int16, fmi3Int16)
FMI3_NO_VARIABLES(UInt16, fmi3UInt16)
FMI3_NO_VARIABLES(Int32, fmi3Int32)
FMI3_NO_VARIABLES(UInt32, fmi3UInt32)
FMI3_NO_VARIABLES(Int64, fmi3Int64)
FMI3_NO_VARIABLES(UInt64, fmi3UInt64)
FMI3_NO_VARIABLES(Boolean, fmi3Boolean)
#ifndef FMU_HAS_STRINGS /* a model with String variables writes its own */
FMI3_NO_VARIABLES(String, fmi3String)
#endif

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
    fmi3Binary values[], size_t n)
{
    (void)vr, (void)valueSizes, (void)values, (void)n;
    BASE3(c);
    return (fmi3Status)fmu_other_type(base, CALL_GET, "fmi3GetBinary", nvr);
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
    const fmi3Binary values[], size_t n)
{
    (void)vr, (void)valueSizes, (void)values, (void)n;
    BASE3(c);
    return (fmi3Status)fmu_other_type(base, CALL_SET, "fmi3SetBinary", nvr);
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[])
{
    (void)vr, (void)values;
    BASE3(c);
    return (fmi3Status)fmu_other_type(base, CALL_GET, "fmi3GetClock", nvr);
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[])
{
    (void)vr, (void)values;
    BASE3(c);
    return (fmi3Status)fmu_other_type(base, CALL_SET, "fmi3SetClock", nvr);
}

/* ----- what no FMU of the project declares (modelDescription.xml) ---------------------------- */

#define UNSUPPORTED3(c, what) \
    BASE3(c);                 \
    return (fmi3Status)fmu_unsupported(base, what)

fmi3Status fmi3EnterEventMode(fmi3Instance c) { UNSUPPORTED3(c, "fmi3EnterEventMode (no event mode)"); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { UNSUPPORTED3(c, "fmi3EnterStepMode (no event mode)"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { UNSUPPORTED3(c, "fmi3EnterConfigurationMode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { UNSUPPORTED3(c, "fmi3ExitConfigurationMode"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { UNSUPPORTED3(c, "fmi3EvaluateDiscreteStates"); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { UNSUPPORTED3(c, "fmi3EnterContinuousTimeMode"); }

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference valueReference, size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    UNSUPPORTED3(c, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elementIndicesOfDependent[],
    fmi3ValueReference independents[], size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
    size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents;
    (void)dependencyKinds, (void)nDependencies;
    UNSUPPORTED3(c, "fmi3GetVariableDependencies");
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    (void)FMUState;
    UNSUPPORTED3(c, "fmi3GetFMUState");
}
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState FMUState)
{
    (void)FMUState;
    UNSUPPORTED3(c, "fmi3SetFMUState");
}
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *FMUState)
{
    (void)FMUState;
    UNSUPPORTED3(c, "fmi3FreeFMUState");
}
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState FMUState, size_t *size)
{
    (void)FMUState, (void)size;
    UNSUPPORTED3(c, "fmi3SerializedFMUStateSize");
}
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState FMUState, fmi3Byte serializedState[], size_t size)
{
    (void)FMUState, (void)serializedState, (void)size;
    UNSUPPORTED3(c, "fmi3SerializeFMUState");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size, fmi3FMUState *FMUState)
{
    (void)serializedState, (void)size, (void)FMUState;
    UNSUPPORTED3(c, "fmi3DeserializeFMUState");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    UNSUPPORTED3(c, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    UNSUPPORTED3(c, "fmi3GetAdjointDerivative");
}
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 intervals[],
    fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    UNSUPPORTED3(c, "fmi3GetIntervalDecimal (no clocks)");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
    fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    UNSUPPORTED3(c, "fmi3GetIntervalFraction (no clocks)");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED3(c, "fmi3GetShiftDecimal (no clocks)");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3UInt64 counters[],
    fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED3(c, "fmi3GetShiftFraction (no clocks)");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
    const fmi3Float64 intervals[])
{
    (void)vr, (void)nvr, (void)intervals;
    UNSUPPORTED3(c, "fmi3SetIntervalDecimal (no clocks)");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
    const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED3(c, "fmi3SetIntervalFraction (no clocks)");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    UNSUPPORTED3(c, "fmi3SetShiftDecimal (no clocks)");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
    const fmi3UInt64 counters[], const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    UNSUPPORTED3(c, "fmi3SetShiftFraction (no clocks)");
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *discreteStatesNeedUpdate,
    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    UNSUPPORTED3(c, "fmi3UpdateDiscreteStates");
}

/* model exchange */
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
    fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    UNSUPPORTED3(c, "fmi3CompletedIntegratorStep (co-simulation only)");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    UNSUPPORTED3(c, "fmi3SetTime (co-simulation only)");
}
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED3(c, "fmi3SetContinuousStates (co-simulation only)");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 derivatives[], size_t nContinuousStates)
{
    (void)derivatives, (void)nContinuousStates;
    UNSUPPORTED3(c, "fmi3GetContinuousStateDerivatives (co-simulation only)");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 eventIndicators[], size_t nEventIndicators)
{
    (void)eventIndicators, (void)nEventIndicators;
    UNSUPPORTED3(c, "fmi3GetEventIndicators (co-simulation only)");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 continuousStates[], size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    UNSUPPORTED3(c, "fmi3GetContinuousStates (co-simulation only)");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 nominals[], size_t nContinuousStates)
{
    (void)nominals, (void)nContinuousStates;
    UNSUPPORTED3(c, "fmi3GetNominalsOfContinuousStates (co-simulation only)");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    UNSUPPORTED3(c, "fmi3GetNumberOfEventIndicators (co-simulation only)");
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    UNSUPPORTED3(c, "fmi3GetNumberOfContinuousStates (co-simulation only)");
}

/* co-simulation */
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 orders[],
    fmi3Float64 values[], size_t nValues)
{
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    UNSUPPORTED3(c, "fmi3GetOutputDerivatives");
}

/* scheduled execution */
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clockReference, fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    UNSUPPORTED3(c, "fmi3ActivateModelPartition (co-simulation only)");
}

#endif
