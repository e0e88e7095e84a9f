/*
 * The log categories of every FMU of the project, in one place for every C face: the category
 * each status's messages go under, and the reading of fmi2SetDebugLogging's (fmi3SetDebugLogging's)
 * category list. Plain C with no FMI header, included by the native FMUs' face (fmi2_common.h,
 * for FMI 2.0 and 3.0) and by the Python bridge (fmu_src/bridge/fmi2_python_bridge.c), so that
 * the two cannot differ (docs/fmi.md, "The state machine and the log").
 *
 * The names are those every modelDescription.xml declares, in this order: fmu_src/vehicle_fmi/
 * fmi_xml.py (the vehicles) and harness/toolchain/road_fmu.py (the road) write them, and
 * tests/test_fmi_conformance.py holds this table to every built FMU's <LogCategories>. The native
 * FMUs declare exactly these; the bridge checks a list against the names its slave declares
 * (its log_categories), which are these too.
 */
#ifndef FMI2_LOG_CATEGORIES_H
#define FMI2_LOG_CATEGORIES_H

#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* The category of each status, by its number (fmi2Status and fmi3Status: OK, Warning, Discard,
 * Error, Fatal): info messages (OK) under logEvents, the others under logStatus<status>. */
#define N_LOG_CATEGORIES 5
static const char *const LOG_CATEGORIES[N_LOG_CATEGORIES] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"};

/* The status numbers the table is indexed by. */
enum { LOG_OK, LOG_WARNING, LOG_DISCARD, LOG_ERROR, LOG_FATAL };

/* The most categories a list can enable: one bit each in an unsigned. The functions are inline,
 * so that a file may use some of them without a warning for the others. */
#define MAX_LOG_CATEGORIES 32

/* The status a message is sent with: its own, or Error for a number that is no status a message
 * has (negative, fmi2Pending, beyond): a message of unknown status says something went wrong,
 * and it is not fatal, since no failure of the project's FMUs leaves an instance unusable. */
static inline int log_status(int status)
{
    return status >= LOG_OK && status <= LOG_FATAL ? status : LOG_ERROR;
}

/* The category a message of `status` goes under (LOG_CATEGORIES, through log_status). */
static inline const char *log_category(int status)
{
    return LOG_CATEGORIES[log_status(status)];
}

/* The bits of all n_declared categories. */
static inline unsigned log_all_categories(size_t n_declared)
{
    return n_declared >= MAX_LOG_CATEGORIES ? ~0u : (1u << n_declared) - 1u;
}

/* 1 when a debug (info) message under `category` is sent: logging on and the category one of the
 * declared ones (declared[0 .. n_declared)) whose bit is in `enabled`. */
static inline int log_category_enabled(int logging_on, unsigned enabled, const char *const declared[], size_t n_declared,
    const char *category)
{
    if (!logging_on) return 0;
    for (size_t k = 0; k < n_declared && k < MAX_LOG_CATEGORIES; k++)
        if (declared[k] != NULL && strcmp(declared[k], category) == 0) return (enabled >> k) & 1u;
    return 0;
}

/* "; this FMU declares a, b, c" into out. */
static inline void log_declared_list(const char *const declared[], size_t n_declared, char *out, size_t size)
{
    snprintf(out, size, "; this FMU declares ");
    for (size_t k = 0; k < n_declared; k++) {
        size_t used = strlen(out);
        snprintf(out + used, size - used, "%s%s", k ? ", " : "", declared[k] ? declared[k] : "");
    }
}

/*
 * Read the category list of a SetDebugLogging call (`call` names it in the message): the FMU
 * declares declared[0 .. n_declared), and bit k of *enabled stands for declared[k]. FMI 2.0
 * (2.1.5): with nCategories = 0, loggingOn applies to every category; with nCategories > 0,
 * `categories` is a vector of nCategories names the FMU defines, and only those are enabled.
 *
 *   n = 0 (categories ignored, NULL or not)      every category: 0
 *   n > 0 and categories NULL                    -1: no vector of n names, an invalid argument
 *   a NULL name                                  -1: no name
 *   a name the FMU does not declare, "" included -1: "unknown log category '<name>'"
 *   a name given twice                           0: enabled once, as asked
 *
 * 0 with *enabled set; -1 with the message in message (and *enabled untouched: a refused list
 * takes none of its names, the caller's setting stays as it was).
 */
static inline int log_categories_parse(const char *call, const char *const declared[], size_t n_declared, size_t n,
    const char *const names[], unsigned *enabled, char *message, size_t size)
{
    char known[1024];
    if (n_declared > MAX_LOG_CATEGORIES) n_declared = MAX_LOG_CATEGORIES;
    if (n == 0) {
        *enabled = log_all_categories(n_declared);
        return 0;
    }
    log_declared_list(declared, n_declared, known, sizeof known);
    if (names == NULL) {
        snprintf(message, size,
            "%s: nCategories = %zu but categories is NULL, no list of names (nCategories = 0 sets every"
            " category)%s",
            call, n, known);
        return -1;
    }
    unsigned wanted = 0u;
    for (size_t i = 0; i < n; i++) {
        if (names[i] == NULL) {
            snprintf(message, size, "%s: categories[%zu] is NULL, not the name of a log category%s", call, i, known);
            return -1;
        }
        size_t k = 0;
        while (k < n_declared && !(declared[k] != NULL && strcmp(names[i], declared[k]) == 0)) k++;
        if (k == n_declared) {
            snprintf(message, size, "%s: unknown log category '%s'%s", call, names[i], known);
            return -1;
        }
        wanted |= 1u << k;
    }
    *enabled = wanted;
    return 0;
}

#endif
