"""Helpers for tests that run the bench and the emulator as two processes joined by pseudo-terminals."""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "250"}


class LineReader:
    """Collects a process's output lines on a thread, so a test can wait for one with a timeout."""

    def __init__(self, stream):
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream) -> None:
        for line in iter(stream.readline, ""):
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def drain(self, timeout_s: float = 5.0) -> None:
        """After the process ended: take every line still queued."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            if line is None:
                return
            self.seen.append(line)

    def wait_for(self, text: str, timeout_s: float = 60.0) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                break
            if line is None:
                raise AssertionError(f"the process ended before printing {text!r}; it printed:\n"
                                     + "\n".join(self.seen[-30:]))
            self.seen.append(line)
            if text in line:
                return line
        raise AssertionError(f"no {text!r} within {timeout_s} s; last lines:\n" + "\n".join(self.seen[-30:]))


class Emulator:
    def __init__(self, tmp: Path, profile: Path | None = None, extra: list[str] = (),
                 serve=("buspirate", "light-panel")):
        self.station = tmp / "station.toml"
        args = [sys.executable, "-m", "bench", "emulate", "--seed", "1", "--station-out", str(self.station)]
        for name in serve:
            args += ["--serve", name]
        if profile is not None:
            args += ["--profile", str(profile)]
        self.proc = subprocess.Popen(args + list(extra), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=ENV, cwd=tmp)
        self.out = LineReader(self.proc.stdout)
        self.out.wait_for("ready", 30)
        self.paths = {line.split(": ")[0]: line.split(": ")[1] for line in self.out.seen if ": /dev/" in line}

    def command(self, line: str) -> str:
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self.out.wait_for("ok" if not line.startswith("status") else "attitude", 10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(10)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()


class Bench:
    def __init__(self, tmp: Path, args: list[str]):
        self.proc = subprocess.Popen([sys.executable, "-m", "bench"] + args, stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ENV, cwd=tmp)
        self.out = LineReader(self.proc.stdout)

    def answer(self, text: str = "") -> None:
        self.proc.stdin.write(text + "\n")
        self.proc.stdin.flush()

    def finish(self, timeout_s: float = 120.0) -> int:
        """Wait for the bench to end; its whole output is then in ``out.seen``."""
        try:
            code = self.proc.wait(timeout_s)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
        self.out.drain()
        return code
