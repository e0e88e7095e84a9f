/*
 * The state machine of every FMU of the project, in one table: the states an instance passes
 * through, their words, and the states each call is allowed in (FMI 2.0 co-simulation, the masks
 * of the standard as the Reference-FMUs keep them; the FMI 3.0 builds keep the same machine under
 * FMI 3.0's names). Plain C with no FMI header, so that any C face includes it: the native FMUs'
 * (fmi2_common.h, fmi3_common.h) and the Python bridge's (fmu_src/bridge/fmi2_python_bridge.c).
 *
 *     instantiated --EnterInitializationMode--> initialization mode --ExitInitializationMode-->
 *     step complete --Terminate--> terminated;  Reset: instantiated, from any state
 *
 * A call out of state returns fmi2Error (fmi3Error), leaves the state as it was and logs
 * "<call>: CallOrderError: <call> is not allowed in the state '<state>'". Calls not listed here
 * (Reset, FreeInstance, SetDebugLogging, GetTypesPlatform, GetVersion, the status inquiries)
 * are allowed in every state.
 */
#ifndef FMI2_STATES_H
#define FMI2_STATES_H

#include <stddef.h>
#include <stdio.h>

typedef enum { INSTANTIATED, INITIALISATION, STEPPING, TERMINATED } Phase;

/* The calls whose state is checked. Every getter and setter (Real, Integer, Boolean, String;
 * FMI 3.0: every type) is a CALL_GET or CALL_SET. FMI 3.0 has no SetupExperiment: its
 * EnterInitializationMode takes the experiment. */
typedef enum {
    CALL_SETUP_EXPERIMENT,
    CALL_ENTER_INITIALIZATION_MODE,
    CALL_EXIT_INITIALIZATION_MODE,
    CALL_DO_STEP,
    CALL_TERMINATE,
    CALL_SET,
    CALL_GET,
} StateCall;

#define IN_STATE(phase) (1u << (phase))

/* The states each call is allowed in. Getters are not allowed in "instantiated" (nothing is
 * computed yet) but are after fmi2Terminate, to read the final values. */
static const unsigned ALLOWED_STATES[] = {
    [CALL_SETUP_EXPERIMENT] = IN_STATE(INSTANTIATED),
    [CALL_ENTER_INITIALIZATION_MODE] = IN_STATE(INSTANTIATED),
    [CALL_EXIT_INITIALIZATION_MODE] = IN_STATE(INITIALISATION),
    [CALL_DO_STEP] = IN_STATE(STEPPING),
    [CALL_TERMINATE] = IN_STATE(STEPPING),
    [CALL_SET] = IN_STATE(INSTANTIATED) | IN_STATE(INITIALISATION) | IN_STATE(STEPPING),
    [CALL_GET] = IN_STATE(INITIALISATION) | IN_STATE(STEPPING) | IN_STATE(TERMINATED),
};

/* The states' words in the CallOrderError message: FMI 2.0's and FMI 3.0's names of them. */
static const char *const FMI2_STATE_NAMES[] = {"instantiated", "initialization mode", "step complete", "terminated"};
static const char *const FMI3_STATE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated"};

/* 0 when `call` (named `name`, e.g. "fmi2DoStep") is allowed in `phase`; else 1, with the
 * CallOrderError message in message. */
static int call_refused(StateCall call, Phase phase, const char *name, const char *const names[], char *message,
    size_t size)
{
    if (ALLOWED_STATES[call] & IN_STATE(phase)) return 0;
    snprintf(message, size, "%s: CallOrderError: %s is not allowed in the state '%s'", name, name, names[phase]);
    return 1;
}

#endif
