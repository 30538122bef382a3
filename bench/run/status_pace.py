"""How often a status line is printed where it cannot be rewritten in place (``--auto``, a pipe, a log file).

There each status is a line of its own, so printing every update (a capture
reports four times a second) floods the log: one line every few seconds is
enough to show that the run is alive and where it is.
"""

from __future__ import annotations

import time
from collections.abc import Callable

PLAIN_STATUS_INTERVAL_S = 5.0  # wall-clock seconds between two plain status lines


class StatusPace:
    """``due()`` is true for the first status, then at most once per ``interval_s`` of ``clock``."""

    def __init__(self, interval_s: float = PLAIN_STATUS_INTERVAL_S, clock: Callable[[], float] = time.monotonic):
        self.interval_s = interval_s
        self._clock = clock
        self._last_s: float | None = None

    def due(self) -> bool:
        now_s = self._clock()
        if self._last_s is not None and now_s - self._last_s < self.interval_s:
            return False
        self._last_s = now_s
        return True
