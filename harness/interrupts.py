"""Ctrl-C (SIGINT) and SIGTERM that never land inside an FMU call.

A pythonfmu FMU runs its Python code in the harness's own interpreter, so a KeyboardInterrupt
raised at an arbitrary moment may surface inside the FMU: the FMI call then fails half-done
(pythonfmu's binary even segfaults on it), and a getReal that fails leaves the previous step's
numbers in the output buffer. Inside `deferred()` a signal only sets a flag; the driving loop
asks `pending()` between FMI calls and raises `Interrupted` once the instance is freed.
Outside it, the signal raises KeyboardInterrupt as usual (or, in pool workers, nothing: the
parent decides when they stop).
"""

from __future__ import annotations

import contextlib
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
    raise_outside = True  # KeyboardInterrupt outside deferred sections (False in workers)
    installed = False


def _handler(signal_number: int, _frame) -> None:
    _State.pending = True
    _State.signal_number = signal_number
    if _State.depth == 0 and _State.raise_outside:
        raise KeyboardInterrupt


def install(raise_outside: bool = True) -> None:
    """Take over SIGINT and SIGTERM in this process (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    _State.raise_outside = raise_outside
    for number in SIGNALS:
        signal.signal(number, _handler)
    _State.installed = True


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
