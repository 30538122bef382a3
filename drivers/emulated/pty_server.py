"""Serve emulated devices on pseudo-terminals, so real serial code can open them like USB adapters.

Each :class:`PtyEndpoint` owns a pty pair: clients open its ``path`` (the
slave side) with pyserial; the server reads the master side, hands the bytes
to the device and writes its replies back. The server keeps its own handle on
the slave side so that a client closing the port does not hang up the pty.
Reply bytes can be dropped or corrupted for fault injection (by a
:class:`~drivers.emulated.faults.ReplyGarbler`), and an endpoint can be
closed mid-session to emulate an unplugged adapter.
"""

from __future__ import annotations

import os
import tty
from collections.abc import Callable

from drivers.emulated.faults import ReplyGarbler
from drivers.emulated.lines import LineSplitter


class PtyEndpoint:
    def __init__(self, name: str, handle: Callable[[bytes], bytes], drop_rate: float = 0.0,
                 corrupt_rate: float = 0.0, seed: int = 0):
        self.name = name
        self.handle = handle
        self.garble = ReplyGarbler(drop_rate, corrupt_rate, seed)
        self.master, self._slave = os.openpty()
        tty.setraw(self._slave)
        tty.setraw(self.master)
        self.path = os.ttyname(self._slave)
        self.open = True

    def fileno(self) -> int:
        return self.master

    def service(self) -> None:
        """Read what the client sent and answer it."""
        try:
            data = os.read(self.master, 65536)
        except OSError:
            return
        reply = self.garble(self.handle(data))
        if reply:
            try:
                os.write(self.master, reply)
            except OSError:
                pass

    def close(self) -> None:
        """Unplug: both sides closed, a client sees its port fail."""
        if self.open:
            self.open = False
            for fd in (self.master, self._slave):
                try:
                    os.close(fd)
                except OSError:
                    pass


class LineDevice:
    """Adapts a line-at-a-time handler (str -> str) to a byte stream."""

    def __init__(self, handle_line: Callable[[str], str]):
        self.handle_line = handle_line
        self._lines = LineSplitter(b"\n")

    def feed(self, data: bytes) -> bytes:
        out = b""
        for line in self._lines.lines(data):
            text = line.strip()
            if text:
                out += (self.handle_line(text) + "\n").encode("ascii")
        return out
