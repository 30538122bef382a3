"""Waiting on a child's stdout for a prompt, shared by the tests that signal a bench while it asks the technician.

The wait reads the raw bytes itself (no buffering on our side) so a prompt without a newline is seen, and it
fails the test, killing the child, rather than hang when the words never come.
"""

from __future__ import annotations

import os
import select
import subprocess
import time

import pytest


def read_until(proc: subprocess.Popen, words: str, timeout_s: float) -> str:
    """The child's stdout until ``words`` appear; fail (and kill it) after ``timeout_s`` or at end of output."""
    seen, deadline = b"", time.monotonic() + timeout_s
    while words.encode() not in seen:
        ready, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
        chunk = os.read(proc.stdout.fileno(), 65536) if ready else b""
        if not chunk:
            proc.kill()
            pytest.fail(f"'{words}' never came on stdout (got {seen[-300:]!r})")
        seen += chunk
    return seen.decode(errors="replace")
