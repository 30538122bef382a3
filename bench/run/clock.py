"""The one clock of a run: real on a bench, virtual on the emulator.

Everything that waits or timestamps goes through a clock, so an emulated run
costs no wall time waiting and a replay can take its times from the log.
Times are seconds since the Unix epoch (float).
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds since the Unix epoch."""

    def sleep(self, seconds: float) -> None: ...

    @property
    def is_virtual(self) -> bool: ...


class RealClock:
    is_virtual = False

    def now(self) -> float:
        return time.time()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)

    def advance(self, seconds: float) -> None:
        """Time spent on a wire passes by itself on a real clock."""


class VirtualClock:
    """A clock that moves only when something waits or spends time on it.

    It starts at ``start`` (by default the wall time when it was made) so that
    log timestamps are real dates, then advances by exactly what is slept or
    spent: waiting costs no wall time.
    """

    is_virtual = True

    def __init__(self, start: float | None = None):
        self._now = time.time() if start is None else float(start)

    def now(self) -> float:
        return self._now

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            self._now += seconds

    def advance(self, seconds: float) -> None:
        """Time spent by an emulated device or bus (a transaction's bit time): as :meth:`sleep` (written out: every
        emulated transaction comes this way)."""
        if seconds > 0:
            self._now += seconds


def iso_time(t: float | None) -> str | None:
    """A clock's time as ISO 8601 UTC to the millisecond ("2026-01-02T03:04:05.678Z"), None for None: the one
    way the log's metadata and result.json write a run's times."""
    if t is None:
        return None
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(t)) + f".{int((t % 1) * 1000):03d}Z"
