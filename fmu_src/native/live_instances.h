#ifndef LIVE_INSTANCES_H
#define LIVE_INSTANCES_H
/* ----- live instances ------------------------------------------------------------------------
 * Any call on an instance already freed is undefined in FMI 2.0 and 3.0, and used to crash the
 * host: a second FreeInstance (a double free), and DoStep, a getter or Terminate after it (a
 * read of freed memory). The library keeps the addresses of its live instances, and every entry
 * point asks them first (live_check; FreeInstance: live_remove): a call whose address is not
 * among them is reported on stderr, naming the call (the instance's logger went with it), and
 * refused without reading the memory it points to. Hosts call from several threads, hence the
 * spin lock (no pthread: the Windows DLL needs only the C runtime). Used by fmi2_common.h (the
 * native FMUs, both faces) and fmu_src/bridge/fmi2_python_bridge.c. */
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>

static void **live_instances;
static size_t live_count, live_capacity;
static atomic_flag live_lock = ATOMIC_FLAG_INIT;

static void live_lock_take(void)
{
    while (atomic_flag_test_and_set_explicit(&live_lock, memory_order_acquire)) continue;
}

static void live_lock_give(void) { atomic_flag_clear_explicit(&live_lock, memory_order_release); }

/* Record a new instance; 0, or -1 out of memory. */
static int live_add(void *instance)
{
    live_lock_take();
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
    live_lock_give();
    return status;
}

/* The place of instance among the live ones, or live_count. Lock held. */
static size_t live_index(const void *instance)
{
    size_t i = 0;
    while (i < live_count && live_instances[i] != instance) i++;
    return i;
}

/* The line on stderr of a call on an instance that is not live. */
static void live_refused(const void *instance, const char *call, const char *outcome)
{
    fprintf(stderr, "%s: %p is not a live instance of this FMU (freed already?); the call is %s\n", call, instance,
        outcome);
}

/* 1 if instance is live; else 0 and, unless it is NULL (a failed instantiation's, refused
 * silently as ever), the line on stderr naming `call`. */
static int live_check(const void *instance, const char *call)
{
    if (instance == NULL) return 0;
    live_lock_take();
    int found = live_index(instance) < live_count;
    live_lock_give();
    if (!found) live_refused(instance, call, "refused");
    return found;
}

/* Forget an instance about to be freed by `call` (fmi2FreeInstance, fmi3FreeInstance); 1 if it
 * was live, else 0 (and a line on stderr). */
static int live_remove(void *instance, const char *call)
{
    live_lock_take();
    size_t i = live_index(instance);
    int found = i < live_count;
    if (found) live_instances[i] = live_instances[--live_count];
    if (live_count == 0) { /* nothing left behind once the host has freed everything */
        free(live_instances);
        live_instances = NULL;
        live_capacity = 0;
    }
    live_lock_give();
    if (!found) live_refused(instance, call, "ignored");
    return found;
}

#endif
