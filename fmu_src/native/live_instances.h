#ifndef LIVE_INSTANCES_H
#define LIVE_INSTANCES_H
/* ----- live instances ------------------------------------------------------------------------
 * A second fmi2FreeInstance of one instance is undefined in FMI 2.0, and used to crash the host
 * (a double free). The library keeps the addresses of its live instances: a free whose address
 * is not among them is reported on stderr (the instance's logger went with it) and ignored,
 * without reading the memory it points to. Hosts call from several threads, hence the spin lock
 * (no pthread: the Windows DLL needs only the C runtime). Used by
 * fmi2_common.h (the native FMUs) and fmu_src/bridge/fmi2_python_bridge.c. */
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>

static void **live_instances;
static size_t live_count, live_capacity;
static atomic_flag live_lock = ATOMIC_FLAG_INIT;

/* Record a new instance; 0, or -1 out of memory. */
static int live_add(void *instance)
{
    while (atomic_flag_test_and_set_explicit(&live_lock, memory_order_acquire)) continue;
    int status = 0;
    if (live_count == live_capacity) {
        size_t grown = live_capacity ? 2 * live_capacity : 16;
        void **more = realloc(live_instances, grown * sizeof *more);
        if (more != NULL) {
            live_instances = more;
            live_capacity = grown;
        } else {
            status = -1;
        }
    }
    if (status == 0) live_instances[live_count++] = instance;
    atomic_flag_clear_explicit(&live_lock, memory_order_release);
    return status;
}

/* Forget an instance about to be freed; 1 if it was live, else 0 (and a line on stderr). */
static int live_remove(void *instance)
{
    while (atomic_flag_test_and_set_explicit(&live_lock, memory_order_acquire)) continue;
    size_t i = 0;
    while (i < live_count && live_instances[i] != instance) i++;
    int found = i < live_count;
    if (found) live_instances[i] = live_instances[--live_count];
    if (live_count == 0) { /* nothing left behind once the host has freed everything */
        free(live_instances);
        live_instances = NULL;
        live_capacity = 0;
    }
    atomic_flag_clear_explicit(&live_lock, memory_order_release);
    if (!found)
        fprintf(stderr, "fmi2FreeInstance: %p is not a live instance of this FMU (freed already?);"
            " the call is ignored\n", instance);
    return found;
}

#endif
