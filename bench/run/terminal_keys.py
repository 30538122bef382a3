"""The technician's keyboard while a run waits for the jig: keys typed ahead are never answers.

A key pressed during a capture sits in the terminal's input until the next
read, which would take it as the answer to a prompt not yet shown (a stray
Enter confirming the next position). So pending input is discarded before
each prompt (POSIX tcflush, TCIFLUSH), and while a step runs the terminal does
not echo keys, so they cannot break the status line. Echo comes back at every
prompt, when the run ends, and at interpreter exit (a stop signal ends the
bench through the normal exit path): the terminal is never left without echo.
"""

from __future__ import annotations

import atexit
import errno
import os
import select
import stat
import termios
from typing import TextIO


def hung_up(exc: BaseException, stream) -> bool:
    """Is ``exc`` a write to ``stream`` that failed because its terminal hung up (the pseudo-terminal of a closed
    terminal window or SSH session: EIO on a character device)? There is nobody left to show anything to, and
    the run's verdict stands; a disk behind the stream (ENOSPC, or EIO on a file) is an error, said as such."""
    if not isinstance(exc, OSError) or exc.errno != errno.EIO:
        return False
    try:
        return stat.S_ISCHR(os.fstat(stream.fileno()).st_mode)
    except (OSError, ValueError, AttributeError):  # no descriptor (closed, or not a file): not a terminal's
        return False


class Keys:
    """Standard input's terminal settings; every method does nothing when standard input is no terminal."""

    def __init__(self, stdin: TextIO | None):
        self._fd: int | None = None
        self._saved: list | None = None
        self._quiet = False
        try:
            if stdin is not None and stdin.isatty():
                self._fd = stdin.fileno()
                self._saved = termios.tcgetattr(self._fd)
        except (OSError, ValueError, AttributeError, termios.error):  # a closed or unusual stream: leave it be
            self._fd = None
        if self._fd is not None:
            atexit.register(self.restore)

    @property
    def is_terminal(self) -> bool:
        return self._fd is not None

    def forget_typeahead(self) -> None:
        """Discard what was typed before the question was shown."""
        self._call(lambda fd: termios.tcflush(fd, termios.TCIFLUSH))

    def line_typed(self) -> bool:
        """True once the technician pressed Enter since the last look (the line is consumed)."""
        return self.typed_line() is not None

    def typed_line(self) -> str | None:
        """The line the technician typed and ended with Enter since the last look (consumed; "" for Enter
        alone), or None: a step that a key may end early (a capture the technician stops) asks this. In
        canonical mode the terminal offers input only once a line is complete, so a key without Enter is not
        taken; lines typed together count as their last."""
        if self._fd is None:
            return None
        try:
            if not select.select([self._fd], [], [], 0)[0]:
                return None
            lines = os.read(self._fd, 4096).decode("utf-8", "replace").splitlines()
            return lines[-1] if lines else ""
        except (OSError, ValueError):  # the terminal hung up: nobody can press Enter
            return None

    def quiet(self) -> None:
        """Stop echoing keys (a step runs; the status line is being rewritten)."""
        if self._quiet or self._saved is None:
            return
        attrs = termios.tcgetattr(self._fd)
        attrs[3] &= ~termios.ECHO  # lflag: ECHO off; ICANON and ISIG stay, so Ctrl-C still stops the run
        self._call(lambda fd: termios.tcsetattr(fd, termios.TCSANOW, attrs))
        self._quiet = True

    def restore(self) -> None:
        """Echo as it was when the bench started."""
        if self._quiet and self._saved is not None:
            saved = self._saved
            self._call(lambda fd: termios.tcsetattr(fd, termios.TCSANOW, saved))
        self._quiet = False

    def _call(self, action) -> None:
        if self._fd is None:
            return
        try:
            action(self._fd)
        except (OSError, termios.error):  # the terminal hung up: there is no keyboard left to protect
            self._fd = None
