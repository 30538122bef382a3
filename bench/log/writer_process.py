"""The run log's MCAP writer in a process of its own, beside the bench's: the second core encodes and writes.

A streaming capture spends about half of its CPU time on its log (the JSON of every bus transaction and
sample, the MCAP records, the compression), work that need not hold up the next transaction. With a
separate writer the run process only queues each message's time and its raw fields (an encoder, and the
plain values it encodes: numbers, text, bytes) and ships the queue, pickled, down a pipe about twice a
second; the writer process turns them into the same JSON with the same encoders
(:mod:`bench.log.payloads`), and into the same MCAP records with the same :class:`McapWriter`. The file is the
one an inline writer makes, message for message.

Why it is safe to lean on:

- The run process opens the file (so a folder that cannot take it fails as before) and hands the writer
  its descriptor. The writer runs in a session of its own with the stop signals ignored: Ctrl-C, SIGTERM
  and SIGHUP reach the run process, which finishes the log as it always does.
- If the run process dies (a crash, SIGKILL), the writer reads the end of its pipe and finishes the file
  with everything shipped to it: summary, index and footer, where an inline writer leaves the last second
  unwritten.
- A full disk or an I/O error in the writer comes back as the same OSError (its errno and words) at the
  run process's next shipment or flush, and becomes the same one sentence; a writer that dies is one too.
- A flush (once a second of wall time) is asked of the writer, which finishes its chunk and flushes the file
  as soon as it has written what came before; the run process does not wait for it. The close waits until
  the file is finished.

Wire format, both ways: frames of a 4-byte little-endian length and a pickle. Requests ``(op, *args)``;
replies ``("ok", value)`` or ``("error", errno, words)``.
"""

from __future__ import annotations

import errno
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path
from typing import Any, BinaryIO

try:
    import fcntl
except ImportError:  # not a POSIX system: pipes keep their size
    fcntl = None

from bench.log.mcap_writer import McapWriter

_LENGTH = struct.Struct("<I")
_ROOT = Path(__file__).resolve().parents[2]  # the folder holding the bench's packages (bench, drivers, ...)
WRITER_EXITED = "the run log's writer process stopped"  # the words of the OSError when it is gone
WRITER_STUCK = "the run log's writer process stopped answering"  # ... when it does not take or answer a request


def usable_cores() -> int:
    """The cores this process may run on (its affinity, where the system has one)."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity is not None else os.cpu_count() or 1


PIPE_BYTES = 1 << 20  # the pipe to the writer: several shipments (60-80 kB each), so neither waits on the other


def _widen(fd: int) -> None:
    """Make the pipe of descriptor ``fd`` hold PIPE_BYTES where the system lets it (Linux: up to its pipe-max-size);
    a 64 kB pipe holds less than one shipment, and the run process would wait for the writer at every one."""
    set_size = getattr(fcntl, "F_SETPIPE_SZ", None) if fcntl is not None else None
    if set_size is None:
        return
    try:
        fcntl.fcntl(fd, set_size, PIPE_BYTES)
    except OSError:  # above the system's limit: as large as it allows is still its default
        pass


def _send(stream: BinaryIO, message: tuple) -> None:  # the writer process's, on its buffered standard streams
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_LENGTH.pack(len(data)) + data)
    stream.flush()


def _receive(stream: BinaryIO) -> tuple | None:
    """The next frame, or None at the end of the stream (also a frame cut short: its writer is gone)."""
    head = stream.read(_LENGTH.size)
    if len(head) < _LENGTH.size:
        return None
    (length,) = _LENGTH.unpack(head)
    data = stream.read(length)
    return pickle.loads(data) if len(data) == length else None


class _Pipes:
    """The run process's ends of the two pipes, read and written straight on their descriptors: nothing read
    ahead waits in a buffer where ``select`` cannot see it (an error frame the writer sent unasked), and no
    wait lasts longer than ``patience_s`` (a writer stopped, or stuck on a dead disk, must not hang the run
    with its stop signals blocked: see bench.signals)."""

    def __init__(self, process: subprocess.Popen, patience_s: float):
        self._streams = (process.stdin, process.stdout)
        self._to, self._from = process.stdin.fileno(), process.stdout.fileno()
        os.set_blocking(self._to, False)
        self.patience_s = patience_s

    def _stuck(self) -> OSError:
        return OSError(errno.ETIMEDOUT, f"{WRITER_STUCK} for {self.patience_s:g} s")

    def send(self, message: tuple) -> None:
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        view = memoryview(_LENGTH.pack(len(data)) + data)
        while view:
            try:
                view = view[os.write(self._to, view):]
            except BlockingIOError:  # the pipe is full: the writer is behind
                if not select.select([], [self._to], [], self.patience_s)[1]:
                    raise self._stuck() from None

    def said_something(self) -> bool:
        """Has the writer sent a frame that nobody asked for (it does only to say it failed)?"""
        return bool(select.select([self._from], [], [], 0)[0])

    def receive(self) -> tuple | None:
        """The writer's next frame, or None once its end of the pipe is closed (it is gone)."""
        head = self._read(_LENGTH.size)
        if len(head) < _LENGTH.size:
            return None
        (length,) = _LENGTH.unpack(head)
        data = self._read(length)
        return pickle.loads(data) if len(data) == length else None

    def _read(self, n: int) -> bytes:
        parts, left = [], n
        while left:
            if not select.select([self._from], [], [], self.patience_s)[0]:
                raise self._stuck()
            part = os.read(self._from, left)
            if not part:
                break
            parts.append(part)
            left -= len(part)
        return b"".join(parts)

    def close(self) -> None:
        for stream in self._streams:
            try:
                stream.close()
            except OSError:
                pass


class RemoteWriter:
    """The run process's side: what :class:`bench.log.mcap_writer.McapWriter` offers a RunLog (start, schemas,
    channels, batches of messages, metadata, flush, finish), done by the writer process on ``handle``'s file,
    and :meth:`add_encoder` for the messages that are encoded there. Every failure is an OSError."""

    # the longest the run process waits for the writer to take a shipment or answer (s): far beyond its
    # catching up at a close (a second or two of work), or a busy disk's pause
    patience_s = 60.0

    def __init__(self, handle: BinaryIO, chunk_size: int):
        self._errors = tempfile.TemporaryFile()  # the writer's stderr: its last words, if it dies
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(_ROOT), env.get("PYTHONPATH", "")) if p)
        # -P: the working folder is not on its path (a folder named like one of the packages cannot stand in)
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-P", "-m", "bench.log.writer_process", str(handle.fileno()), str(chunk_size)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._errors, pass_fds=(handle.fileno(),),
                cwd=_ROOT, env=env, start_new_session=True)
        except OSError as exc:
            self._errors.close()
            raise OSError(exc.errno, f"the run log's writer process could not start ({exc.strerror})") from None
        _widen(self._process.stdin.fileno())
        self._pipes = _Pipes(self._process, self.patience_s)
        self._encoders = 0
        self._stuck = False  # a wait ran out of patience: the writer is killed at the close, not waited for
        self.cpu_s: float | None = None  # the writer's CPU time, once it has finished

    def _gone(self) -> OSError:
        """The OSError for a writer that stopped answering: its exit status and last words in it."""
        try:
            code = self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        self._errors.seek(0)
        lines = self._errors.read().decode(errors="replace").strip().splitlines()
        words = f"{WRITER_EXITED} (exit status {code}{': ' + lines[-1][:200] if lines else ''})"
        return OSError(errno.EPIPE, words)

    def _call(self, *message) -> Any:
        """Send a request and wait for its reply."""
        self._post(*message)
        reply = self._patiently(self._pipes.receive)
        if reply is None:
            raise self._gone()
        return self._value(reply)

    def _patiently(self, act, *args):
        try:
            return act(*args)
        except OSError as exc:
            if exc.errno == errno.ETIMEDOUT:
                self._stuck = True
            raise

    @staticmethod
    def _value(reply: tuple) -> Any:
        if reply[0] == "error":
            raise OSError(reply[1], reply[2])
        return reply[1]

    def _post(self, *message) -> None:
        """Send a request without waiting; a failure the writer has already reported is raised first."""
        if self._pipes.said_something():
            reply = self._patiently(self._pipes.receive)
            if reply is None:
                raise self._gone()
            self._value(reply)
        try:
            self._patiently(self._pipes.send, message)
        except (BrokenPipeError, ValueError):  # ValueError: the pipe was closed on this side already
            raise self._gone() from None

    def start(self, profile: str, library: str) -> None:
        self._post("start", profile, library)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        return self._call("schema", name, encoding, data)

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        return self._call("channel", topic, message_encoding, schema_id)

    def add_encoder(self, encoder) -> int:
        """The number the writer knows ``encoder`` by (it gets a copy, with none of its caches)."""
        self._encoders += 1
        self._post("encoder", self._encoders, encoder)
        return self._encoders

    def add_batches(self, batches: list[tuple], sequences: dict[int, int]) -> None:
        """As McapWriter's; an entry may also be ``(channel, log ns, publish ns, encoder number, args)``, a
        message the writer encodes. The writer numbers each channel's messages itself (``sequences`` unused)."""
        self._post("batches", batches)

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        self._post("metadata", name, metadata)

    def cpu_time_s(self) -> float:
        """The writer's CPU time so far (s), once it has written what it was sent."""
        return self._call("cpu")

    def flush(self) -> None:
        """Asked, not waited for: the writer finishes its chunk and flushes the file once it has written what
        came before (the run process need not wait for the disk, nor for the writer to catch up)."""
        self._post("flush")

    def finish(self) -> None:
        """The file finished by the writer, which then exits (its CPU time kept in ``cpu_s``)."""
        self.cpu_s = self._call("finish")
        self.close()

    def close(self) -> None:
        """Let the writer go: the end of its pipe (it finishes the file unless it has, or has failed); a writer
        that stopped answering is killed (what it wrote stays for ``bench log recover``)."""
        self._pipes.close()
        try:
            if self._stuck:
                raise subprocess.TimeoutExpired(self._process.args, 0)
            self._process.wait(timeout=self.patience_s)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        self._errors.close()


_ANSWERED = frozenset({"schema", "channel", "cpu", "finish"})  # the requests whose reply the run process waits for


def _serve(requests: BinaryIO, replies: BinaryIO, handle: BinaryIO, chunk_size: int) -> None:
    """The writer process's loop, until the run process says finish or its pipe ends."""
    writer = McapWriter(handle, chunk_size=chunk_size)
    encoders: dict[int, Any] = {}
    sequences: dict[int, int] = {}
    failure: OSError | None = None
    finished = False

    def answer(value=None) -> None:
        if failure is not None:
            _send(replies, ("error", failure.errno, failure.strerror or str(failure)))
        else:
            _send(replies, ("ok", value))

    while True:
        request = _receive(requests)
        if request is None:  # the run process is gone: finish what it shipped
            if failure is None and not finished:
                try:
                    writer.finish()
                except OSError:
                    pass
            return
        op, *args = request
        if failure is not None:
            if op in _ANSWERED:
                answer()
            continue
        try:
            value = None
            if op == "batches":
                writer.add_batches([e if len(e) == 4 else (e[0], e[1], e[2], encoders[e[3]].encode(*e[4]))
                                    for e in args[0]], sequences)
            elif op == "encoder":
                encoders[args[0]] = args[1]
            elif op == "schema":
                value = writer.register_schema(*args)
            elif op == "channel":
                value = writer.register_channel(*args)
                sequences[value] = 0
            elif op == "start":
                writer.start(*args)
            elif op == "metadata":
                writer.add_metadata(*args)
            elif op == "flush":
                writer.flush()
            elif op == "cpu":
                value = time.process_time()
            elif op == "finish":
                writer.finish()
                handle.close()
                finished = True
                value = time.process_time()
        except OSError as exc:
            failure = exc
            _send(replies, ("error", exc.errno, exc.strerror or str(exc)))  # said at once, unasked
            continue
        except Exception as exc:  # a message it cannot encode (a bug): what came before stays readable
            traceback.print_exc()  # into the run process's temporary file for the writer's last words
            failure = OSError(errno.EIO, f"the run log's writer could not encode a message "
                                         f"({type(exc).__name__}: {exc})")
            _send(replies, ("error", failure.errno, failure.strerror))
            try:
                writer.finish()
            except OSError:
                pass
            continue
        if op in _ANSWERED:
            answer(value)


def main(argv: list[str]) -> int:
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)  # the run process takes them, and finishes the log
    fd, chunk_size = int(argv[0]), int(argv[1])
    with os.fdopen(fd, "wb") as handle:
        _serve(sys.stdin.buffer, sys.stdout.buffer, handle, chunk_size)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
