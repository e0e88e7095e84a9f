"""A process pool that Ctrl-C stops at once and that leaves no worker behind.

Workers are spawned (each loads the FMU itself; no FMI library state crosses a fork) and never
raise on SIGINT: a simulation they run stops at its next step (`interrupts`), and idle ones
wait for the parent. On an interruption the parent cancels what has not started, signals the
running workers, gives them WORKER_GRACE_S to stop and kills any that has not.
"""

from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from . import interrupts

#: Seconds interrupted workers get to stop at a step boundary before they are terminated.
WORKER_GRACE_S = 5.0


def _worker_started() -> None:
    interrupts.install(raise_outside=False)


@contextlib.contextmanager
def worker_pool(workers: int | None) -> Iterator[ProcessPoolExecutor]:
    """The pool for the with-block; leaving it by an exception stops the workers at once."""
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_started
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
        if process.is_alive():  # busy in a call that never asks pending(): SIGTERM only sets
            process.kill()  # the flag there too (interrupts), so only SIGKILL stops it
            process.join(1.0)
