/*
 * The FMI 2.0 co-simulation C face of the project's Python FMUs.
 *
 * build.py puts this library into every FMU in place of pythonfmu 0.7's prebuilt binary. It
 * calls the same Python methods of the same pythonfmu Fmi2Slave subclass (set_real, do_step,
 * exit_initialization_mode, ...), but with the status semantics FMI 2.0 defines, which the
 * prebuilt binary does not have (docs/fmi.md):
 *
 *  - A Python exception in any call returns fmi2Error and logs "<Type>: <message>"; the
 *    instance stays intact and usable (pythonfmu returns fmi2Fatal, logs "unknown error" and
 *    releases the Python objects, which fmi2FreeInstance then releases again).
 *  - do_step returning False is fmi2Discard; True is fmi2OK.
 *  - fmi2Instantiate logs the Python error (e.g. ModuleNotFoundError) before returning NULL.
 *  - The FMI 2.0 state machine is enforced (fmu_src/native/fmi2_states.h, the native FMUs'
 *    table): a call out of state is fmi2Error with a CallOrderError naming the call and state.
 *  - Each message goes under the category of its status (logEvents for fmi2OK, then
 *    logStatusWarning, ...Discard, ...Error, ...Fatal); fmi2SetDebugLogging enables only the
 *    categories it lists and refuses one the slave does not declare (its log_categories): the
 *    table and the reading of the list are the native FMUs' (fmu_src/native/fmi2_log_categories.h).
 *  - No global C++ objects: pythonfmu's global shared_ptr is released twice at process exit
 *    (its static destructor, then its library destructor), the "corrupted double-linked list"
 *    abort seen at exit. Nothing here runs at unload.
 *  - No per-instance leaks: the slave module is imported once, not re-executed per instance.
 *
 * resources/slavemodule.txt names the module to import, resources/slaveclass.txt the class in it
 * (build.py gives every build's modules names of their own; see there).
 *
 * The library uses the stable Python ABI (3.10+) and links no libpython: it runs inside the
 * host's interpreter. A host without Python must preload libpython3.x.so; the interpreter is
 * then started on first use and never finalised (the process exit reclaims it).
 */

#define Py_LIMITED_API 0x030A0000
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_log_categories.h"
#include "fmi2_states.h"
#include "uri.h"

typedef struct {
    PyObject *slave;      /* the Fmi2Slave instance */
    PyObject *slave_type; /* its class, called again by fmi2Reset */
    PyObject *arguments;  /* keyword arguments of the class call */
    fmi2CallbackFunctions callbacks;
    char *instance_name;
    int logging_on;
    char **declared; /* the log categories the slave declares (its log_categories) */
    size_t n_declared;
    unsigned enabled; /* bit k: declared[k] enabled (fmi2_log_categories.h) */
    double last_successful_time;
    Phase phase;
    PyObject *strings; /* keeps fmi2GetString results alive until the next call */
} Instance;

#include "live_instances.h"

/* ----- logging ------------------------------------------------------------------------------ */

/* Send one message under its status's category (fmi2_log_categories.h: a number that is no
 * status of a message is sent as fmi2Error). Warnings and worse always reach the host (they say
 * why a call failed); others only with debug logging on and their category enabled. '%' is
 * doubled: the logger takes a printf format. */
static void emit(const Instance *in, fmi2Status status, const char *text)
{
    status = (fmi2Status)log_status((int)status);
    const char *category = log_category((int)status);
    if (in->callbacks.logger == NULL) return;
    if (status < fmi2Warning
        && !log_category_enabled(in->logging_on, in->enabled, (const char *const *)in->declared, in->n_declared,
            category))
        return;
    size_t n = strlen(text), extra = 0;
    for (size_t i = 0; i < n; i++) extra += text[i] == '%';
    char *format = malloc(n + extra + 1);
    if (format == NULL) return;
    char *out = format;
    for (size_t i = 0; i < n; i++) {
        *out++ = text[i];
        if (text[i] == '%') *out++ = '%';
    }
    *out = '\0';
    in->callbacks.logger(in->callbacks.componentEnvironment, in->instance_name, status, category, format);
    free(format);
}

static void emitf(const Instance *in, fmi2Status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = vsnprintf(NULL, 0, format, args);
    va_end(args);
    char *text = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (text == NULL) return;
    va_start(args, format);
    vsnprintf(text, (size_t)n + 1, format, args);
    va_end(args);
    emit(in, status, text);
    free(text);
}

/* Deliver and clear the slave's log queue (pythonfmu's LogMsg objects). GIL held. */
static void flush_log(const Instance *in)
{
    if (in->slave == NULL) return;
    PyObject *queue = PyObject_GetAttrString(in->slave, "log_queue");
    if (queue == NULL) {
        PyErr_Clear();
        return;
    }
    Py_ssize_t n = PyList_Check(queue) ? PyList_Size(queue) : 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *message = PyList_GetItem(queue, i); /* borrowed */
        PyObject *status = PyObject_GetAttrString(message, "status");
        PyObject *text = PyObject_GetAttrString(message, "msg");
        PyObject *text_str = text ? PyObject_Str(text) : NULL;
        long status_value = status ? PyLong_AsLong(status) : fmi2OK;
        const char *text_c = text_str ? PyUnicode_AsUTF8AndSize(text_str, NULL) : NULL;
        PyErr_Clear();
        if (text_c != NULL) emit(in, (fmi2Status)status_value, text_c);
        Py_XDECREF(status);
        Py_XDECREF(text);
        Py_XDECREF(text_str);
    }
    if (n > 0) PyList_SetSlice(queue, 0, n, NULL);
    Py_DECREF(queue);
    PyErr_Clear();
}

/* The pending Python exception as "<Type>: <message>" (malloc'd); the exception is cleared. */
static char *take_exception(void)
{
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyErr_NormalizeException(&type, &value, &traceback);
    PyObject *name = type ? PyObject_GetAttrString(type, "__name__") : NULL;
    PyObject *text = value ? PyObject_Str(value) : NULL;
    const char *name_c = name ? PyUnicode_AsUTF8AndSize(name, NULL) : NULL;
    const char *text_c = text ? PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    PyErr_Clear();
    if (name_c == NULL) name_c = "exception";
    if (text_c == NULL) text_c = "";
    char *out = malloc(strlen(name_c) + strlen(text_c) + 3);
    if (out != NULL) sprintf(out, "%s: %s", name_c, text_c);
    Py_XDECREF(name);
    Py_XDECREF(text);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
    return out;
}

/* A failed Python call: the slave's queued messages, then "<what>: <Type>: <message>". */
static fmi2Status fail(Instance *in, const char *what)
{
    char *text = take_exception();
    flush_log(in);
    emitf(in, fmi2Error, "%s: %s", what, text ? text : "exception");
    free(text);
    return fmi2Error;
}

/* Status of a finished Python call; the result reference is consumed. GIL held. */
static fmi2Status finish(Instance *in, const char *what, PyObject *result)
{
    if (result == NULL) return fail(in, what);
    Py_DECREF(result);
    flush_log(in);
    return fmi2OK;
}

/* ----- interpreter -------------------------------------------------------------------------- */

static pthread_mutex_t interpreter_lock = PTHREAD_MUTEX_INITIALIZER;

/* A Python host has an interpreter already; a preloaded libpython gets one here. */
static void ensure_interpreter(void)
{
    pthread_mutex_lock(&interpreter_lock);
    if (!Py_IsInitialized()) {
        Py_InitializeEx(0);
        PyEval_SaveThread(); /* release the GIL: every call below takes it with PyGILState */
    }
    pthread_mutex_unlock(&interpreter_lock);
}

/* ----- helpers ------------------------------------------------------------------------------ */


/* First line of resources/<name>, or NULL. */
static char *read_line(const char *directory, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", directory, name);
    FILE *file = fopen(path, "r");
    if (file == NULL) return NULL;
    char line[512];
    char *got = fgets(line, sizeof line, file);
    fclose(file);
    if (got == NULL) return NULL;
    line[strcspn(line, "\r\n")] = '\0';
    return strdup(line);
}

/* The guid attribute of ../modelDescription.xml, or NULL. */
static char *model_guid(const char *resources)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/../modelDescription.xml", resources);
    FILE *file = fopen(path, "r");
    if (file == NULL) return NULL;
    char head[4096];
    size_t n = fread(head, 1, sizeof head - 1, file);
    fclose(file);
    head[n] = '\0';
    char *start = strstr(head, " guid=\"");
    if (start == NULL) return NULL;
    start += 7;
    char *end = strchr(start, '"');
    if (end == NULL) return NULL;
    return strndup(start, (size_t)(end - start));
}

/* Put the resources folder first on sys.path, once. GIL held. */
static int add_to_path(const char *resources)
{
    PyObject *path = PySys_GetObject("path"); /* borrowed */
    PyObject *entry = PyUnicode_FromString(resources);
    if (path == NULL || entry == NULL) {
        Py_XDECREF(entry);
        return -1;
    }
    int present = PySequence_Contains(path, entry);
    int status = present ? 0 : PyList_Insert(path, 0, entry);
    Py_DECREF(entry);
    return present < 0 ? -1 : status;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    if (list == NULL) return NULL;
    for (size_t i = 0; i < nvr; i++) {
        PyList_SetItem(list, (Py_ssize_t)i, PyLong_FromUnsignedLong(vr[i]));
    }
    return list;
}

/* Drop the instance's Python objects. GIL held. */
static void release_python(Instance *in)
{
    Py_CLEAR(in->strings);
    Py_CLEAR(in->slave);
    Py_CLEAR(in->slave_type);
    Py_CLEAR(in->arguments);
}

static void free_declared(Instance *in)
{
    for (size_t i = 0; i < in->n_declared; i++) free(in->declared[i]);
    free(in->declared);
    in->declared = NULL;
    in->n_declared = 0;
}

/* The log categories the slave declares (its log_categories, modelDescription.xml's
 * LogCategories), at most MAX_LOG_CATEGORIES, in declared. GIL held. */
static void read_declared(Instance *in)
{
    free_declared(in);
    PyObject *categories = PyObject_GetAttrString(in->slave, "log_categories");
    PyObject *names = categories ? PyMapping_Keys(categories) : NULL;
    Py_ssize_t n = names != NULL ? PyList_Size(names) : 0;
    if (n > MAX_LOG_CATEGORIES) n = MAX_LOG_CATEGORIES;
    in->declared = n > 0 ? calloc((size_t)n, sizeof(char *)) : NULL;
    for (Py_ssize_t i = 0; in->declared != NULL && i < n; i++) {
        const char *name = PyUnicode_AsUTF8AndSize(PyList_GetItem(names, i), NULL);
        in->declared[in->n_declared] = strdup(name ? name : "");
        if (in->declared[in->n_declared] != NULL) in->n_declared++;
    }
    Py_XDECREF(names);
    Py_XDECREF(categories);
    PyErr_Clear();
}

static void free_instance(Instance *in)
{
    free(in->instance_name);
    free_declared(in);
    free(in);
}

/* Every entry point's first check: the instance is live (live_instances.h), else fmi2Error
 * without touching it; `call` names the entry point in the line on stderr. */
#define LIVE(c, call) Instance *in = (Instance *)(c); if (!live_check(in, call)) return fmi2Error
#define INSTANCE(c) LIVE(c, __func__)

/* A getter's or setter's arrays: with values to pass, a NULL array is refused, logged, in the
 * natives' words (fmi2_common.h, fmu_null_arrays). 1 if so. */
static int null_arrays(const Instance *in, const char *call, size_t nvr, const void *vr, const void *values)
{
    if (nvr == 0 || (vr != NULL && values != NULL)) return 0;
    emitf(in, fmi2Error, "%s: ValueError: the array of %s is NULL, with nvr = %zu", call,
        vr == NULL ? "value references" : "values", nvr);
    return 1;
}

/* A status inquiry's answer pointer: NULL is refused, logged (fmi2_common.h, fmu_null_status). */
static int null_status(const Instance *in, const char *call, const void *value)
{
    if (value != NULL) return 0;
    emitf(in, fmi2Error, "%s: ValueError: the value pointer is NULL", call);
    return 1;
}

/* Refuse a call the instance's state does not allow (fmi2_states.h), logged: 1 when refused. */
static int out_of_state(const Instance *in, StateCall call, const char *name)
{
    char message[256];
    if (!call_refused(call, in->phase, name, FMI2_STATE_NAMES, message, sizeof message)) return 0;
    emit(in, fmi2Error, message);
    return 1;
}
#define CHECK_STATE(call, name) if (out_of_state(in, call, name)) return fmi2Error
/* Run the statements with the GIL held (any thread may call an FMI function). */
#define WITH_GIL(...) do { PyGILState_STATE gil_ = PyGILState_Ensure(); __VA_ARGS__; PyGILState_Release(gil_); } while (0)

/* ----- FMI 2.0 common functions ------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions, fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    Instance *in = calloc(1, sizeof *in);
    if (in == NULL) return NULL;
    if (functions != NULL) in->callbacks = *functions;
    in->instance_name = strdup(instanceName ? instanceName : "");
    in->logging_on = loggingOn == fmi2True;
    in->last_successful_time = 0.0;
    in->phase = INSTANTIATED;
    if (fmuType != fmi2CoSimulation) {
        emitf(in, fmi2Error, "fmi2Instantiate: this FMU supports co-simulation only");
        free_instance(in);
        return NULL;
    }
    if (fmuResourceLocation == NULL) {
        emitf(in, fmi2Error, "fmi2Instantiate: no resource location given");
        free_instance(in);
        return NULL;
    }
    char *resources = resource_path(fmuResourceLocation);
    char *module_name = resources ? read_line(resources, "slavemodule.txt") : NULL;
    char *class_name = resources ? read_line(resources, "slaveclass.txt") : NULL;
    if (class_name == NULL && module_name != NULL) class_name = strdup(module_name);
    char *guid = resources ? model_guid(resources) : NULL;
    int ok = 1;
    if (module_name == NULL) {
        emitf(in, fmi2Error, "fmi2Instantiate: no slavemodule.txt in %s", fmuResourceLocation);
        ok = 0;
    } else if (guid != NULL && fmuGUID != NULL && strcmp(guid, fmuGUID) != 0) {
        emitf(in, fmi2Error, "fmi2Instantiate: GUID %s does not match this FMU's %s", fmuGUID, guid);
        ok = 0;
    }
    if (ok) {
        ensure_interpreter();
        WITH_GIL({
            PyObject *module = NULL, *type = NULL;
            if (add_to_path(resources) != 0 || (module = PyImport_ImportModule(module_name)) == NULL
                || (type = PyObject_GetAttrString(module, class_name)) == NULL) {
                fail(in, "fmi2Instantiate");
                ok = 0;
            } else {
                in->slave_type = type;
                in->arguments = Py_BuildValue("{s:s,s:s,s:O}", "instance_name", in->instance_name,
                    "resources", resources, "visible", visible ? Py_True : Py_False);
                PyObject *empty = PyTuple_New(0);
                in->slave = in->arguments ? PyObject_Call(type, empty, in->arguments) : NULL;
                Py_XDECREF(empty);
                if (in->slave == NULL) {
                    fail(in, "fmi2Instantiate");
                    ok = 0;
                } else {
                    read_declared(in);
                    in->enabled = log_all_categories(in->n_declared); /* loggingOn: every category */
                    flush_log(in);
                }
            }
            Py_XDECREF(module);
            if (!ok) release_python(in);
        });
    }
    free(resources);
    free(module_name);
    free(class_name);
    free(guid);
    if (ok && live_add(in) != 0) {
        emitf(in, fmi2Error, "fmi2Instantiate: out of memory");
        WITH_GIL(release_python(in));
        ok = 0;
    }
    if (!ok) {
        free_instance(in);
        return NULL;
    }
    return in;
}

void fmi2FreeInstance(fmi2Component c)
{
    Instance *in = (Instance *)c;
    if (in == NULL || !live_remove(in, "fmi2FreeInstance")) return;
    WITH_GIL({
        flush_log(in);
        release_python(in);
    });
    free_instance(in);
}

/* The list read by log_categories_parse (fmi2_log_categories.h), against the categories the slave
 * declares; a list refused (fmi2Error, logged) leaves the setting as it was. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
    const fmi2String categories[])
{
    INSTANCE(c);
    char message[2048];
    unsigned wanted;
    if (log_categories_parse("fmi2SetDebugLogging", (const char *const *)in->declared, in->n_declared, nCategories,
            categories, &wanted, message, sizeof message)) {
        emit(in, fmi2Error, message);
        return fmi2Error;
    }
    in->logging_on = loggingOn == fmi2True;
    in->enabled = wanted;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
    fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    INSTANCE(c);
    CHECK_STATE(CALL_SETUP_EXPERIMENT, "fmi2SetupExperiment");
    fmi2Status status;
    in->last_successful_time = startTime;
    WITH_GIL({
        PyObject *stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : (Py_INCREF(Py_None), Py_None);
        PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : (Py_INCREF(Py_None), Py_None);
        PyObject *start = PyFloat_FromDouble(startTime);
        PyObject *result = PyObject_CallMethod(in->slave, "setup_experiment", "(OOO)", start, stop, tol);
        Py_XDECREF(start);
        Py_XDECREF(stop);
        Py_XDECREF(tol);
        status = finish(in, "fmi2SetupExperiment", result);
    });
    return status;
}

/* A life-cycle call: slave.<method>() if the state allows `call`, then the state `next`. */
static fmi2Status change_state(fmi2Component c, StateCall call, const char *method, const char *what, Phase next)
{
    LIVE(c, what);
    CHECK_STATE(call, what);
    fmi2Status status;
    WITH_GIL(status = finish(in, what, PyObject_CallMethod(in->slave, method, NULL)));
    if (status <= fmi2Warning) in->phase = next;
    return status;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return change_state(c, CALL_ENTER_INITIALIZATION_MODE, "enter_initialization_mode",
        "fmi2EnterInitializationMode", INITIALISATION);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return change_state(c, CALL_EXIT_INITIALIZATION_MODE, "exit_initialization_mode", "fmi2ExitInitializationMode",
        STEPPING);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    return change_state(c, CALL_TERMINATE, "terminate", "fmi2Terminate", TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c);
    fmi2Status status = fmi2OK;
    WITH_GIL({
        flush_log(in);
        PyObject *empty = PyTuple_New(0);
        PyObject *fresh = empty ? PyObject_Call(in->slave_type, empty, in->arguments) : NULL;
        Py_XDECREF(empty);
        if (fresh == NULL) {
            status = fail(in, "fmi2Reset");
        } else {
            PyObject *old = in->slave;
            in->slave = fresh;
            in->phase = INSTANTIATED;
            in->last_successful_time = 0.0; /* nothing of the old run is left: no step made yet */
            Py_XDECREF(old);
            read_declared(in); /* the debug-logging setting is kept */
            flush_log(in);
        }
    });
    return status;
}

/* ----- getters and setters ------------------------------------------------------------------ */

typedef enum { REAL, INTEGER, BOOLEAN, STRING } Kind;

static const char *const GETTERS[] = {"get_real", "get_integer", "get_boolean", "get_string"};
static const char *const SETTERS[] = {"set_real", "set_integer", "set_boolean", "set_string"};
static const char *const GET_NAMES[] = {"fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString"};
static const char *const SET_NAMES[] = {"fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"};

/* Call slave.get_<kind>(vrs); on success store the values through the callback. */
static fmi2Status get_values(Instance *in, Kind kind, const fmi2ValueReference vr[], size_t nvr, void *out)
{
    if (null_arrays(in, GET_NAMES[kind], nvr, vr, out)) return fmi2Error;
    CHECK_STATE(CALL_GET, GET_NAMES[kind]);
    if (nvr == 0) return fmi2OK;
    fmi2Status status = fmi2OK;
    WITH_GIL({
        PyObject *vrs = vr_list(vr, nvr);
        PyObject *values = vrs ? PyObject_CallMethod(in->slave, GETTERS[kind], "(O)", vrs) : NULL;
        Py_XDECREF(vrs);
        if (values != NULL && (!PyList_Check(values) || PyList_Size(values) != (Py_ssize_t)nvr)) {
            Py_DECREF(values);
            values = NULL;
            PyErr_SetString(PyExc_TypeError, "the slave returned the wrong number of values");
        }
        if (values != NULL && kind == STRING) {
            Py_XDECREF(in->strings);
            in->strings = PyList_New(0);
        }
        for (size_t i = 0; values != NULL && i < nvr; i++) {
            PyObject *item = PyList_GetItem(values, (Py_ssize_t)i);
            switch (kind) {
            case REAL: ((fmi2Real *)out)[i] = PyFloat_AsDouble(item); break;
            case INTEGER: ((fmi2Integer *)out)[i] = (fmi2Integer)PyLong_AsLong(item); break;
            case BOOLEAN: ((fmi2Boolean *)out)[i] = PyObject_IsTrue(item) ? fmi2True : fmi2False; break;
            case STRING: {
                PyObject *text = PyObject_Str(item);
                if (text != NULL) {
                    PyList_Append(in->strings, text);
                    ((fmi2String *)out)[i] = PyUnicode_AsUTF8AndSize(text, NULL);
                    Py_DECREF(text);
                }
                break;
            }
            }
            if (PyErr_Occurred()) {
                Py_CLEAR(values);
            }
        }
        if (values == NULL) {
            status = fail(in, GET_NAMES[kind]);
        } else {
            status = finish(in, GET_NAMES[kind], values);
        }
    });
    return status;
}

static fmi2Status set_values(Instance *in, Kind kind, const fmi2ValueReference vr[], size_t nvr, const void *values)
{
    if (null_arrays(in, SET_NAMES[kind], nvr, vr, values)) return fmi2Error;
    CHECK_STATE(CALL_SET, SET_NAMES[kind]);
    if (nvr == 0) return fmi2OK;
    fmi2Status status;
    WITH_GIL({
        PyObject *vrs = vr_list(vr, nvr);
        PyObject *list = PyList_New((Py_ssize_t)nvr);
        for (size_t i = 0; list != NULL && i < nvr; i++) {
            PyObject *item = NULL;
            switch (kind) {
            case REAL: item = PyFloat_FromDouble(((const fmi2Real *)values)[i]); break;
            case INTEGER: item = PyLong_FromLong(((const fmi2Integer *)values)[i]); break;
            case BOOLEAN: item = PyBool_FromLong(((const fmi2Boolean *)values)[i]); break;
            case STRING: {
                const char *text = ((const fmi2String *)values)[i];
                item = PyUnicode_FromString(text ? text : "");
                break;
            }
            }
            PyList_SetItem(list, (Py_ssize_t)i, item);
        }
        PyObject *result = (vrs && list) ? PyObject_CallMethod(in->slave, SETTERS[kind], "(OO)", vrs, list) : NULL;
        Py_XDECREF(vrs);
        Py_XDECREF(list);
        status = finish(in, SET_NAMES[kind], result);
    });
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    INSTANCE(c);
    return get_values(in, REAL, vr, nvr, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    INSTANCE(c);
    return get_values(in, INTEGER, vr, nvr, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    INSTANCE(c);
    return get_values(in, BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    INSTANCE(c);
    return get_values(in, STRING, vr, nvr, (void *)value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    INSTANCE(c);
    return set_values(in, REAL, vr, nvr, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    INSTANCE(c);
    return set_values(in, INTEGER, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    INSTANCE(c);
    return set_values(in, BOOLEAN, vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    INSTANCE(c);
    return set_values(in, STRING, vr, nvr, value);
}

/* ----- co-simulation ------------------------------------------------------------------------ */

/* x as Python's repr writes it, the natives' words for numbers (fmi2_common.h, repr). GIL held. */
static const char *python_repr(double x, char *buffer, size_t size)
{
    PyObject *number = PyFloat_FromDouble(x);
    PyObject *text = number ? PyObject_Repr(number) : NULL;
    const char *chars = text ? PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    snprintf(buffer, size, "%s", chars ? chars : "?");
    Py_XDECREF(text);
    Py_XDECREF(number);
    PyErr_Clear();
    return buffer;
}

/* The refusal of a current communication point that is not the instance's time (fmi2_states.h,
 * step_time_taken), logged in the natives' words. GIL held. */
static void refuse_step_time(const Instance *in, const char *call, double time)
{
    char message[512], given[64], own[64];
    step_time_words(call, time, python_repr(time, given, sizeof given),
        python_repr(in->last_successful_time, own, sizeof own), message, sizeof message);
    emit(in, fmi2Error, message);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
    fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE(c);
    CHECK_STATE(CALL_DO_STEP, "fmi2DoStep");
    if (!step_time_taken(currentCommunicationPoint, in->last_successful_time)) {
        WITH_GIL(refuse_step_time(in, "fmi2DoStep", currentCommunicationPoint));
        return fmi2Error;
    }
    fmi2Status status;
    WITH_GIL({
        PyObject *result = PyObject_CallMethod(in->slave, "do_step", "(dd)",
            currentCommunicationPoint, communicationStepSize);
        int accepted = result ? PyObject_IsTrue(result) : -1;
        Py_XDECREF(result);
        if (accepted < 0) {
            status = fail(in, "fmi2DoStep");
        } else {
            flush_log(in);
            status = accepted ? fmi2OK : fmi2Discard;
        }
    });
    if (status == fmi2OK) in->last_successful_time = currentCommunicationPoint + communicationStepSize;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    INSTANCE(c);
    emitf(in, fmi2Error, "fmi2CancelStep: steps are synchronous, there is nothing to cancel");
    return fmi2Error;
}

/* Status kinds that do not apply: steps are synchronous, so there is no pending status. */
static fmi2Status status_not_applicable(fmi2Component c, const char *call)
{
    LIVE(c, call);
    (void)in;
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s, (void)value;
    return status_not_applicable(c, __func__);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c);
    if (s != fmi2LastSuccessfulTime) return fmi2Discard;
    if (null_status(in, "fmi2GetRealStatus", value)) return fmi2Error;
    *value = in->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    return status_not_applicable(c, __func__);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c);
    if (s != fmi2Terminated) return fmi2Discard;
    if (null_status(in, "fmi2GetBooleanStatus", value)) return fmi2Error;
    *value = fmi2False; /* the slave never asks to end the simulation */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s, (void)value;
    return status_not_applicable(c, __func__);
}

/* ----- capabilities the model description does not declare ---------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *what)
{
    LIVE(c, what);
    emitf(in, fmi2Error, "%s is not supported by this FMU (see its modelDescription.xml)", what);
    return fmi2Error;
}

#include "fmi2_unsupported.h"
