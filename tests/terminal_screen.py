"""A bench command on a pseudo-terminal of a given width, and the screen a technician would see.

The command gets the pty as its controlling terminal (so Ctrl-C typed there is the tty driver's SIGINT, echoed
as ``^C``, as at a real terminal). :func:`screen` replays what it wrote the way a terminal draws it: carriage
return, cursor up, erase to the end of the line or of the screen, automatic wrap at the width, colours ignored.
"""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import sys
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CSI = re.compile(r"\x1b\[([0-9;?]*)([A-Za-z])")


class Terminal:
    """``bench ARGS`` on a pty ``columns`` wide; ``closed_stdin`` starts it with standard input closed."""

    def __init__(self, args: list[str], cwd: Path, columns: int = 80, closed_stdin: bool = False):
        self.columns = columns
        self.output = b""
        env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": str(columns), "LINES": "40", "TERM": "xterm"}
        env.pop("NO_COLOR", None)
        pid, fd = pty.fork()
        if pid == 0:  # the child: the pty is its controlling terminal
            os.chdir(cwd)
            if closed_stdin:
                os.close(0)
            os.execve(sys.executable, [sys.executable, "-m", "bench", *args], env)
        self.pid, self.fd = pid, fd
        fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 40, columns, 0, 0))
        self.returncode: int | None = None

    def _read(self, timeout_s: float) -> bool:
        ready, _, _ = select.select([self.fd], [], [], timeout_s)
        if not ready:
            return True
        try:
            chunk = os.read(self.fd, 65536)
        except OSError:  # EIO: the child has gone and the pty with it
            return False
        self.output += chunk
        return bool(chunk)

    def wait_for(self, text: str, count: int = 1, timeout_s: float = 60.0) -> None:
        """Read until ``text`` has appeared ``count`` times in all the output so far."""
        deadline = time.monotonic() + timeout_s
        while self.text().count(text) < count:
            if time.monotonic() > deadline or not self._read(0.2):
                if self.text().count(text) >= count:
                    return
                raise AssertionError(f"{text!r} did not appear {count} times; the screen:\n"
                                     + "\n".join(self.screen()))

    def type(self, keys: str) -> None:
        os.write(self.fd, keys.encode())

    def finish(self, timeout_s: float = 60.0) -> int:
        """The command's exit code, once it has exited and its output is read; a command still running after
        ``timeout_s`` is killed and fails the test (a hung bench must not hang the suite)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and self._read(0.2):
            pass
        try:
            return self._exit_code(deadline + 5, f"{timeout_s:g} s on")  # its output closed, it may be finishing
        finally:
            os.close(self.fd)

    def hang_up(self, timeout_s: float = 60.0) -> int:
        """Close the terminal, as a closed window or a dropped SSH session does (the kernel hangs up the bench's
        side: SIGHUP, then EIO on every write), and return the bench's exit code."""
        os.close(self.fd)
        return self._exit_code(time.monotonic() + timeout_s, f"{timeout_s:g} s after its terminal hung up")

    def _exit_code(self, deadline: float, when: str) -> int:
        """The bench's exit code once it has exited, by ``deadline`` (monotonic s); still running then, it is
        killed and the test fails, saying ``when`` and showing the screen."""
        pid, status = os.waitpid(self.pid, os.WNOHANG)
        while pid == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
            pid, status = os.waitpid(self.pid, os.WNOHANG)
        if pid == 0:
            os.kill(self.pid, 9)
            os.waitpid(self.pid, 0)
            raise AssertionError(f"the bench was still running {when}; the screen:\n" + "\n".join(self.screen()))
        self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def text(self) -> str:
        return self.output.decode("utf-8", "replace")

    def screen(self) -> list[str]:
        return screen(self.text(), self.columns)


def screen(text: str, columns: int) -> list[str]:
    """The lines a terminal ``columns`` wide shows after drawing ``text`` (no scrolling limit)."""
    lines: list[list[str]] = [[]]
    row = col = 0
    i = 0
    while i < len(text):
        match = CSI.match(text, i)
        if match:
            if match.group(2) == "K":  # erase from the cursor to the end of the line
                del lines[row][col:]
            elif match.group(2) == "J":  # erase from the cursor to the end of the screen
                del lines[row][col:]
                for below in lines[row + 1:]:
                    below.clear()
            elif match.group(2) == "A":  # cursor up, in its column
                row = max(0, row - int(match.group(1) or 1))
            i = match.end()
            continue
        ch = text[i]
        i += 1
        if ch == "\r":
            col = 0
        elif ch == "\n":
            row += 1
            col = 0
            if row == len(lines):
                lines.append([])
        elif ch == "\b":
            col = max(0, col - 1)
        elif ch >= " ":
            if col == columns:  # automatic wrap
                row, col = row + 1, 0
                if row == len(lines):
                    lines.append([])
            line = lines[row]
            line.extend(" " * (col - len(line)))
            if col < len(line):
                line[col] = ch
            else:
                line.append(ch)
            col += 1
    return ["".join(line).rstrip() for line in lines]
