"""A process pool that Ctrl-C stops at once and that leaves no worker behind.

Workers are spawned (each loads the FMU itself; no FMI library state crosses a fork) and never
raise on SIGINT: a simulation they run stops at its next step (`interrupts`), and idle ones
wait for the parent. On an interruption the parent cancels what has not started, signals the
running workers, gives them WORKER_GRACE_S to stop and kills any that has not.

A worker must not outlive its parent, even one killed with SIGKILL that can clean up nothing:
on Linux the kernel sends each worker SIGTERM when the parent dies (PR_SET_PDEATHSIG), and
SIGTERM ends a worker (`interrupts.install_in_worker`); elsewhere a thread in the worker
watches the parent's pid. Workers are started with SIGINT and SIGTERM blocked, and unblock
them once their handlers are in place: a Ctrl-C while a worker's interpreter starts (the
terminal sends it to the whole process group) is not a traceback from inside its imports. In
the parent, a Ctrl-C while it starts a worker is acted on once the worker has its spawn data
and is in the pool's table (`_Pool.submit`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context

from . import interrupts

#: Seconds interrupted workers get to stop at a step boundary before they are terminated.
WORKER_GRACE_S = 5.0
#: How often a worker without PR_SET_PDEATHSIG looks whether its parent is still there [s].
PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _worker_started(parent_pid: int) -> None:
    interrupts.install_in_worker()
    _end_with_parent(parent_pid)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, interrupts.SIGNALS)


def _end_with_parent(parent_pid: int) -> None:
    """SIGTERM to this worker when its parent dies (and now, if it already has)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    else:
        threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    if os.getppid() != parent_pid:  # it died before the line above
        os.kill(os.getpid(), signal.SIGTERM)


def _watch_parent(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGTERM)


class _Pool(ProcessPoolExecutor):
    """Spawns its workers (in submit) with SIGINT and SIGTERM blocked; they inherit the mask.

    A signal that comes meanwhile is raised when submit is done. The mask alone did not hold
    it off: another thread of the parent (numpy's OpenBLAS ones) takes it, and Python then
    runs the handler in this one at once. Raised between the fork and the write of the spawn
    data, the KeyboardInterrupt left a worker that read an empty pipe ("EOFError: Ran out of
    input" on stderr); raised after the start, one the pool did not know (`_stop` missed it).
    """

    def submit(self, fn, /, *args, **kwargs) -> Future:
        with interrupts.loading():
            blocked = signal.pthread_sigmask(signal.SIG_BLOCK, interrupts.SIGNALS)
            try:
                return super().submit(fn, *args, **kwargs)
            finally:  # a signal this thread kept off comes now: it only sets the flag
                signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


@contextlib.contextmanager
def worker_pool(workers: int | None) -> Iterator[ProcessPoolExecutor]:
    """The pool for the with-block; leaving it by an exception stops the workers at once."""
    pool = _Pool(
        max_workers=workers,
        mp_context=get_context("spawn"),
        initializer=_worker_started,
        initargs=(os.getpid(),),
    )
    try:
        yield pool
    except BaseException:
        with interrupts.deferred():  # a second Ctrl-C must not cut this short, leaving orphans
            _stop(pool)
        raise
    pool.shutdown(wait=True)


def _stop(pool: ProcessPoolExecutor) -> None:
    processes = list((pool._processes or {}).values())  # the executor's only handle on them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive() and process.pid:
            with contextlib.suppress(ProcessLookupError):
                os.kill(process.pid, signal.SIGINT)
    deadline = time.monotonic() + WORKER_GRACE_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
    for process in processes:
        if process.is_alive():  # busy in a call that never asks pending() and deaf to SIGINT
            process.kill()
            process.join(1.0)
