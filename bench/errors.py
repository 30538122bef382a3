"""Errors a user can cause, each carrying the exit code the CLI ends with.

Their message is one sentence that names the problem and what to do; the CLI
prints it as it is, with no traceback.
"""

from __future__ import annotations

EXIT_PASS = 0
EXIT_FAIL = 1
EXIT_USAGE = 2
EXIT_ERROR = 3
EXIT_ABORTED = 4


class BenchError(Exception):
    exit_code = EXIT_ERROR


class ConfigError(BenchError):
    """A bad profile, station file, limit file or command-line value."""

    exit_code = EXIT_USAGE


class LogError(BenchError):
    """A log file that cannot be read as asked: missing, unreadable, damaged or holding values the bench never
    writes (exit 3)."""


class HardwareError(BenchError):
    """The unit or the bench hardware did not behave (no answer, wrong chip, bus fault)."""

    exit_code = EXIT_ERROR


class OperatorAbort(BenchError):
    """The technician stopped the run."""

    exit_code = EXIT_ABORTED
