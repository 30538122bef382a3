"""One signal policy for the whole command: Ctrl-C, SIGTERM and SIGHUP all stop it the same way.

A CI timeout sends SIGTERM, a closed SSH session SIGHUP, a technician presses
Ctrl-C: each becomes a :class:`KeyboardInterrupt` (SIGTERM and SIGHUP as its
subclass :class:`Stopped`, which names the signal) raised in the main thread,
so every place that already stops cleanly on Ctrl-C stops cleanly on them too.

Where being interrupted would leave something half done (opening the run
folder and log, writing a log record, finishing the log and the reports) the
signals are *blocked* at the operating-system level: one that arrives waits,
pending, until the code reaches a place that takes it (:func:`signals_live`,
around each step of a run), or is collected with :func:`take_pending` once
the verdict exists. Threads inherit the mask of the thread that starts them,
so the entry module blocks the signals before anything heavy is imported.

The handler also checks the mask: a signal the interpreter had already taken
in just before a block began is put back as pending instead of being raised
inside the blocked region.

Only the main thread may call these (Python runs signal handlers there).
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM, signal.SIGHUP})
NAMED_FIRST = (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)  # when several wait, the cause named is the first

_CAUSES = {
    signal.SIGINT: "Ctrl-C pressed",
    signal.SIGTERM: "stopped by SIGTERM (a CI timeout or `kill`)",
    signal.SIGHUP: "stopped by SIGHUP (the terminal or SSH session was closed)",
}


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP: handled wherever Ctrl-C is, with the signal named in the message."""

    def __init__(self, signum: int):
        super().__init__(_CAUSES.get(signum, f"stopped by signal {signum}"))
        self.signum = signum


def cause_of(exc: BaseException) -> str:
    """The words for what stopped the command (``Ctrl-C pressed`` for a plain KeyboardInterrupt)."""
    return str(exc) if isinstance(exc, Stopped) else _CAUSES[signal.SIGINT]


def cause_of_signal(signum: int) -> str:
    return _CAUSES.get(signum, f"stopped by signal {signum}")


_MAIN = threading.main_thread()  # constant: the thread Python runs signal handlers in


def _main_thread() -> bool:
    return threading.current_thread() is _MAIN


def _on_stop_signal(signum: int, frame) -> None:
    """Raise the interruption, unless the main thread is in a blocked region: then keep it pending."""
    if signum in signal.pthread_sigmask(signal.SIG_BLOCK, ()):
        signal.pthread_kill(threading.get_ident(), signum)
        return
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Stopped(signum)


def install_policy() -> None:
    """Make SIGINT, SIGTERM and SIGHUP raise in the main thread (the entry module calls this first)."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, _on_stop_signal)


def ignore_stop_signals() -> None:
    """For the last moments of the process: a signal now must not turn a finished command into 130 or SIGABRT.

    A signal the C-level handler has already noted (on any thread that does not block it) is run by the
    interpreter later, at a bytecode boundary; if the Python-level handler is SIG_IGN by then, CPython
    prints "Signal 15 ignored due to race condition" with a traceback. So the handlers first become a
    Python no-op, which takes every signal already noted; then SIG_IGN, which also discards any still
    pending in the kernel. The one instant left (a signal noted inside ``signal.signal`` itself) is
    answered by :func:`_quiet_ignored_signal_reports`.
    """
    for signum in STOP_SIGNALS:
        signal.signal(signum, _ignored_at_exit)
    _quiet_ignored_signal_reports()
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)


def _ignored_at_exit(signum: int, frame) -> None:
    """The command has finished: a stop signal now changes nothing."""


_IGNORED_SIGNAL_REPORTS = frozenset(f"Signal {signum} ignored due to race condition" for signum in STOP_SIGNALS)


def _quiet_ignored_signal_reports() -> None:
    """Drop CPython's report of a stop signal it ignored at exit (we ignore them on purpose); pass on the rest."""
    passed_on = sys.unraisablehook
    if getattr(passed_on, "quiet_for_stop_signals", False):
        return

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, OSError) and str(unraisable.exc_value) in _IGNORED_SIGNAL_REPORTS:
            return
        passed_on(unraisable)

    hook.quiet_for_stop_signals = True
    sys.unraisablehook = hook


def block() -> set[int]:
    """Block the stop signals; return the previous mask for :func:`restore`."""
    return signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)


def restore(previous: set[int]) -> None:
    signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class signals_blocked:  # noqa: N801 (used like the context-manager functions beside it)
    """A region that must not be cut short: a stop signal waits until it ends (then, if live, it is raised).

    A class rather than a generator: the run log enters one for every record it writes (hundreds a second).
    """

    __slots__ = ("_previous",)

    def __enter__(self) -> None:
        self._previous = block() if threading.current_thread() is _MAIN else None

    def __exit__(self, *exc_info) -> None:
        if self._previous is not None:
            restore(self._previous)


@contextmanager
def signals_live() -> Iterator[None]:
    """A region that may be interrupted: a pending stop signal is raised at once, a new one when it comes."""
    if not _main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, ())  # the mask as it is
    try:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a pending signal is raised right here
        yield
    finally:
        restore(previous)


def take_pending() -> str | None:
    """Collect the stop signals waiting in a blocked region; return the cause of one of them (None if none)."""
    if not _main_thread():
        return None
    waiting = signal.sigpending() & STOP_SIGNALS
    cause = None
    for signum in (s for s in NAMED_FIRST if s in waiting):
        while signal.sigtimedwait([signum], 0) is not None:  # it may wait for the process and the thread both
            cause = cause or cause_of_signal(signum)
    return cause
