"""The process pool: leaving it by Ctrl-C leaves no worker behind, even one busy in a long
call that never looks at the interrupt flag (as Exudyn's solver did, or any C code)."""

from __future__ import annotations

import os
import signal
import time
from concurrent.futures.process import BrokenProcessPool

import pytest
from helpers import alive

from harness.runs import interrupts
from harness.runs import worker_pool as pool_module
from harness.runs.worker_pool import worker_pool


def _deaf_to_signals(seconds: float) -> int:
    """Sleep on through SIGINT and SIGTERM (the worker's handler only sets a flag)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.05)
    return os.getpid()


def test_a_worker_that_ignores_the_interrupt_is_killed_not_orphaned(monkeypatch):
    monkeypatch.setattr(pool_module, "WORKER_GRACE_S", 0.5)
    with pytest.raises(KeyboardInterrupt), worker_pool(1) as pool:
        assert pool.submit(os.getpid).result(timeout=60)  # the worker is up
        pool.submit(_deaf_to_signals, 60.0)
        [pid] = [p.pid for p in pool._processes.values()]
        time.sleep(0.3)
        started = time.monotonic()
        raise KeyboardInterrupt  # what Ctrl-C raises in the parent
    assert time.monotonic() - started < 0.5 + 3.0
    assert not alive(pid), "the worker outlived its pool"


def _running_a_simulation(seconds: float) -> None:
    """What FmuRunner.run does: steps in a deferred section, asking pending() between them."""
    with interrupts.deferred():
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if interrupts.pending():
                raise interrupts.Interrupted
            time.sleep(0.01)


@pytest.mark.parametrize("busy", [False, True], ids=["idle", "running"])
def test_sigterm_ends_a_worker_idle_at_once_and_running_at_its_next_step(busy):
    """SIGTERM (what the kernel sends a worker whose parent died) ends it; it used to only set
    the interrupt flag, so a worker whose parent was killed ran on."""
    with worker_pool(1) as pool:
        pid = pool.submit(os.getpid).result(timeout=60)
        running = pool.submit(_running_a_simulation, 60.0) if busy else None
        time.sleep(0.3)
        os.kill(pid, signal.SIGTERM)
        started = time.monotonic()
        while alive(pid) and time.monotonic() < started + 5.0:
            time.sleep(0.02)
        assert not alive(pid)
        assert time.monotonic() - started < 1.0
        if running is not None:
            with pytest.raises(BrokenProcessPool):
                running.result(timeout=10)
