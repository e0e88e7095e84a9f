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
 * are allowed in every state. DoStep is also refused at a time that is not the instance's own
 * (step_time_taken, below).
 */
#ifndef FMI2_STATES_H
#define FMI2_STATES_H

#include <math.h>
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

/* ----- the time of a step --------------------------------------------------------------------
 * DoStep's currentCommunicationPoint is "the current communication point of the master (tc_i)"
 * (FMI 2.0, 4.2.2), "of the importer (t_i). At the first call of fmi3DoStep, currentCommunicationPoint
 * must be equal to the argument startTime of fmi3EnterInitializationMode" (FMI 3.0, fmi3DoStep).
 * Both note that it is formally not needed, "present in order to handle a potential mismatch
 * between the importer's and the FMU's time representations and/or computations" (FMI 3.0; FMI
 * 2.0's note asks it to be consistent with the state former fmi2DoStep calls left). These
 * FMUs have no FMU state to set, so the one consistent point is their own time: the start time
 * (SetupExperiment, FMI 3.0's EnterInitializationMode; 0 after Reset), then the end of their
 * last step, tc_i + hc_i as the master passed them. A point that is no number, or another time
 * (doStep(5.0) after a step to 0.002 s), is refused (Error, logged, nothing changed) before
 * any arithmetic: it would put NaN into the time, or play the road from somewhere else.
 *
 * Masters reach tc_i their own way (t += h, start + k * h, libcosim's integer nanoseconds), a
 * few ulps apart: a point within a relative 1e-9 of the FMU's time (1e-9 s below 1 s) is the
 * same point: 1e-7 s at t = 100 s, a hundred-thousandth of a 10 ms step. t += h drifts by at
 * most half an ulp (1.1e-16 relative) a step, so 1e6 steps stay inside it nine times over. */
#define STEP_TIME_TOLERANCE 1e-9

/* 1 when a step may start at `time`, the FMU's own time being `own`. */
static int step_time_taken(double time, double own)
{
    double scale = fabs(own) > 1.0 ? fabs(own) : 1.0;
    return isfinite(time) && fabs(time - own) <= STEP_TIME_TOLERANCE * scale;
}

/* The words of a refused step time: `call`, the two times as the face writes numbers (Python's
 * repr), in message. */
static void step_time_words(const char *call, double time, const char *time_text, const char *own_text,
    char *message, size_t size)
{
    if (!isfinite(time))
        snprintf(message, size, "%s: ValueError: current communication point must be a finite number, got %s", call,
            time_text);
    else
        snprintf(message, size,
            "%s: ValueError: current communication point %s s is not this FMU's time, %s s (its start time,"
            " or the end of its last step); the step is refused, nothing changed",
            call, time_text, own_text);
}

#endif
