"""Ctrl-C and SIGTERM at a step boundary, never inside an FMU.

The FMUs run Python in the master's interpreter (pythonfmu): a
KeyboardInterrupt raised inside a slave's call makes pythonfmu return
fmi2Fatal or even crash the process.  While :func:`held` is active, SIGINT
and SIGTERM are only recorded; :func:`check` raises them where the master
may stop: between communication steps, between FMU calls of instantiation
and initialization, between pieces of a CSV (the atomic writers then leave
the output path as it was).  When the block ends with a signal recorded and
no other exception, it is raised there.

* SIGINT raises :class:`KeyboardInterrupt` (exit status 130);
* SIGTERM raises :class:`Terminated`, a KeyboardInterrupt (so every
  ``except KeyboardInterrupt`` cleans up alike) whose exit status is 143.

Signals can only be handled in the main thread: elsewhere (a Dask worker
thread, a test's thread) :func:`held` changes nothing.  Standard library only.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

#: Exit statuses of the command line: 128 + the signal number, as a shell reports.
EXIT_SIGINT, EXIT_SIGTERM = 130, 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived during a run (exit status 143)."""

    exit_status = EXIT_SIGTERM


#: The signal recorded and not yet raised ([None]: none); a list, so that a loop can
#: hold it in a local name and test ``pending[0]`` at each step.
pending: list = [None]
_depth = 0


def _record(signum, frame) -> None:
    if pending[0] is None or signum == signal.SIGTERM:
        pending[0] = signum


def exit_status(exc: BaseException) -> int:
    """The exit status of an interruption ``exc`` (130, or 143 for SIGTERM)."""
    return getattr(exc, "exit_status", EXIT_SIGINT)


def raise_signal(signum: int, t: float | None = None):
    """Raise the exception of ``signum`` (``t`` [s]: the run's time, kept as ``time``)."""
    exc = Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
    exc.time = t
    raise exc


def check(t: float | None = None) -> None:
    """Raise the recorded signal, if any (a step boundary; ``t`` [s] the run's time,
    kept as the exception's ``time`` for the message)."""
    signum = pending[0]
    if signum is not None:
        pending[0] = None
        raise_signal(signum, t)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def deferred():
    """Record SIGINT and SIGTERM in the list yielded (signal numbers) and raise nothing:
    for a block that must finish (a batch of runs whose rows are handed over after)."""
    signals: list = []
    if not _main_thread():
        yield signals
        return
    record = lambda signum, frame: signals.append(signum)  # noqa: E731
    previous = (signal.signal(signal.SIGINT, record), signal.signal(signal.SIGTERM, record))
    try:
        yield signals
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])


@contextmanager
def immediate():
    """Raise SIGINT and SIGTERM at once during the block: for a process that runs no
    FMU itself (the master of a Dask sweep waits on its workers); a recorded one first."""
    if not _main_thread():
        yield
        return
    check()

    def raise_now(signum, frame):
        raise_signal(signum)

    previous = (signal.signal(signal.SIGINT, raise_now), signal.signal(signal.SIGTERM, raise_now))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])


def install() -> None:
    """Record SIGINT and SIGTERM from now on (the command line, for its whole life)."""
    global _depth
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _record)
        signal.signal(signal.SIGTERM, _record)
        _depth += 1


@contextmanager
def held():
    """Record SIGINT and SIGTERM during the block; raise them at :func:`check` or its end."""
    global _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _depth:
        _depth += 1
        try:
            yield
        finally:
            _depth -= 1
        return
    previous = (signal.signal(signal.SIGINT, _record), signal.signal(signal.SIGTERM, _record))
    _depth = 1
    try:
        yield
        check()
    finally:
        _depth = 0
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
        pending[0] = None


@contextmanager
def sigint_ignored():
    """SIGINT ignored during the block: child processes started in it inherit that
    (CPython keeps an ignored SIGINT ignored), so a terminal's Ctrl-C, sent to the
    whole process group, reaches the master only."""
    if not _main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


__all__ = [
    "EXIT_SIGINT",
    "EXIT_SIGTERM",
    "Terminated",
    "check",
    "deferred",
    "exit_status",
    "held",
    "immediate",
    "install",
    "pending",
    "raise_signal",
    "sigint_ignored",
]
