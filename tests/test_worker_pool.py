"""The process pool: leaving it by Ctrl-C leaves no worker behind, even one busy in a long
call that never looks at the interrupt flag (as Exudyn's solver did, or any C code)."""

from __future__ import annotations

import os
import time

import pytest
from helpers import alive

from harness import worker_pool as pool_module
from harness.worker_pool import worker_pool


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
