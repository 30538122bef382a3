"""Cutting a device's byte stream into the command lines its protocol sends (serial links deliver bytes in any
pieces: a command may arrive split over several reads, or several in one)."""

from __future__ import annotations

from collections.abc import Iterator


class LineSplitter:
    """Keeps what has arrived so far and yields each complete line (without its terminator) as ASCII text."""

    def __init__(self, terminator: bytes):
        self.terminator = terminator
        self._pending = b""

    def lines(self, data: bytes) -> Iterator[str]:
        self._pending += data
        while self.terminator in self._pending:
            line, self._pending = self._pending.split(self.terminator, 1)
            yield line.decode("ascii", errors="replace")
