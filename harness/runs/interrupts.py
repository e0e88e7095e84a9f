"""Ctrl-C (SIGINT) and SIGTERM that never land inside an FMU call or a library's loading.

A pythonfmu FMU runs its Python code in the harness's own interpreter, so a KeyboardInterrupt
raised at an arbitrary moment may surface inside the FMU: the FMI call then fails half-done
(pythonfmu's binary even segfaults on it), and a getReal that fails leaves the previous step's
numbers in the output buffer. A KeyboardInterrupt raised while a C extension initialises can
abort the interpreter ("Fatal Python error: ... GIL is released"). Inside `deferred()` (and
`loading()`) a signal only sets a flag; the driving loop asks `pending()` between FMI calls and
raises `Interrupted` once the instance is freed. Outside, the first signal raises
KeyboardInterrupt as usual; later ones only set the flag, so that they cannot cut short the
clean-up the first one started.

Pool workers (`install_in_worker`) never raise: SIGINT only sets the flag (the parent decides
when they stop), and SIGTERM ends the worker at once, or at the end of the deferred section it
arrives in, so that a worker the parent left behind (`worker_pool`) does not run on.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A run stopped at a step boundary because the user interrupted the harness."""


class BatchInterrupted(KeyboardInterrupt):
    """The user stopped batch work; `stored` of `total` items (runs, cases) are kept on disk."""

    def __init__(self, stored: int, total: int, unit: str = "runs") -> None:
        super().__init__(f"{stored} of {total} {unit} stored")
        self.stored, self.total, self.unit = stored, total, unit


class _State:
    pending = False  # a signal arrived and has not been acted on
    signal_number = 0  # the last one, for the exit code (128 + n)
    depth = 0  # nesting of deferred() sections
    raised = False  # the KeyboardInterrupt of the first signal has been raised
    in_worker = False  # a pool worker: never raise; SIGTERM ends the process
    terminate = False  # a worker got SIGTERM inside a deferred section
    installed = False


def _handler(signal_number: int, _frame) -> None:
    _State.pending = True
    _State.signal_number = signal_number
    if _State.in_worker:
        if signal_number == signal.SIGTERM:
            _State.terminate = True
            if _State.depth == 0:
                _end_worker()
        return
    if _State.depth == 0 and not _State.raised:
        _State.raised = True
        raise KeyboardInterrupt


def _end_worker() -> None:
    """Exit now, with the clean-up of a normal exit (the FMUs' unpacked copies go)."""
    atexit._run_exitfuncs()
    os._exit(128 + signal.SIGTERM)


def install() -> None:
    """Take over SIGINT and SIGTERM in this process (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for number in SIGNALS:
        signal.signal(number, _handler)
    _State.installed = True


def install_in_worker() -> None:
    """install() for a pool worker: SIGINT sets the flag only, SIGTERM ends the worker."""
    _State.in_worker = True
    install()


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A section in which a signal only sets the flag that `pending()` reports."""
    if not _State.installed:
        install()
    _State.depth += 1
    try:
        yield
    finally:
        _State.depth -= 1
        if _State.depth == 0 and _State.terminate:
            _end_worker()


@contextlib.contextmanager
def loading() -> Iterator[None]:
    """A section that imports libraries or starts a worker: a signal in it is acted on when it
    ends."""
    with deferred():
        yield
    if _State.pending and not (_State.in_worker or _State.raised) and _State.depth == 0:
        _State.raised = True
        raise KeyboardInterrupt


def pending() -> bool:
    """True once a signal has arrived (cheap: the driving loop asks every step)."""
    return _State.pending


def exit_code() -> int:
    """Shell convention: 128 + the signal's number (130 for Ctrl-C)."""
    return 128 + (_State.signal_number or signal.SIGINT)


def reset() -> None:
    """Forget a handled signal (tests that interrupt and then go on in one process)."""
    _State.pending = False
    _State.signal_number = 0
    _State.raised = False
